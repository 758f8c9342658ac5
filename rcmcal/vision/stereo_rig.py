"""The shared rig frame of two cameras: ``rcmcal camera-calibrate --stereo``.

The side camera measures the needle's depth (:mod:`rcmcal.vision.needle_offset`) only when both
camera files carry their board's pose in one frame (``rig_rvec``, ``rig_tvec``). This module
makes that frame from views of one board that both cameras see at once:

1. each camera is calibrated on its own first (``rcmcal camera-calibrate``: its intrinsics and
   its plane pose, the first image's board in that camera's needle plane);
2. the stereo views: the same board, its printed face towards both cameras, seen by both cameras in the same instant (for two cameras
   at right angles: the board turned about 45 degrees to both), paired by order;
   ``cv2.stereoCalibrate`` with both cameras' intrinsics fixed gives the pose of camera B in
   camera A's frame (R, T). A chessboard's corners are numbered only up to a half turn, and
   two cameras can number them differently: each view's numbering in camera B is aligned
   with the first view's by the cameras' own board poses, and of that set and its opposite
   the one that fits better is kept;
3. the rig frame is camera A's frame: camera A's board -> rig is its plane pose, camera B's is
   ``R^T (R_B, t_B - T)``.

Lengths in metres (as the camera files), angles in radians.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from rcmcal.errors import RcmcalError
from rcmcal.vision.boards import BoardSpec, detect
from rcmcal.vision.camera_model import CameraModel

#: Fewest stereo views (both cameras found the board) a rig frame is made from.
MIN_STEREO_VIEWS = 3


class StereoError(RcmcalError):
    """The rig frame cannot be made (named reason)."""


@dataclass(frozen=True)
class StereoRig:
    """Camera B's pose in camera A's frame and both camera files in that rig frame.

    Attributes:
        R, T: rotation and translation (m) camera A -> camera B (``x_B = R x_A + T``).
        rms_px: stereoCalibrate's RMS reprojection error over both cameras, pixels.
        views_used: stereo views in which both cameras found the board.
        rejected: the other views, with the reason.
        camera_a, camera_b: the camera files with ``rig_rvec`` / ``rig_tvec``.
    """

    R: np.ndarray
    T: np.ndarray
    rms_px: float
    views_used: int
    rejected: list[str]
    camera_a: CameraModel
    camera_b: CameraModel

    def to_json(self) -> dict:
        import cv2

        return {
            "rig_frame": "camera A",
            "camera_b_rvec": cv2.Rodrigues(self.R)[0].ravel().tolist(),
            "camera_b_tvec_m": self.T.tolist(),
            "baseline_mm": float(np.linalg.norm(self.T) * 1e3),
            "rms_px": self.rms_px,
            "views_used": self.views_used,
            "rejected": self.rejected,
        }


def _gray(item: np.ndarray | str | os.PathLike) -> np.ndarray | None:
    from rcmcal.vision.frames import read_frame

    image = read_frame(item) if isinstance(item, (str, os.PathLike)) else np.asarray(item)
    if image is None:
        return None
    if image.ndim == 3:
        import cv2

        image = cv2.cvtColor(image[:, :, :3], cv2.COLOR_BGR2GRAY)
    if image.dtype != np.uint8:
        image = np.clip(image.astype(np.float64) * (255.0 / max(float(image.max()), 1.0)), 0, 255)
        image = image.astype(np.uint8)
    return image


def _size_check(gray: np.ndarray, model: CameraModel, label: str) -> None:
    h, w = gray.shape[:2]
    if (w, h) != (model.width, model.height):
        raise StereoError(
            f"{label} is {w}x{h}, its camera file is for {model.width}x{model.height}"
        )


def stereo_rig(
    camera_a: CameraModel,
    camera_b: CameraModel,
    images_a: Sequence,
    images_b: Sequence,
    board: BoardSpec,
    labels: tuple[Sequence[str], Sequence[str]] | None = None,
) -> StereoRig:
    """Both camera files in camera A's frame from stereo views of ``board`` (see the module
    docstring); ``images_a[i]`` and ``images_b[i]`` were taken at once.

    Raises:
        StereoError: unequal view counts, a camera file without a plane pose, a view of the
            wrong size, or fewer than :data:`MIN_STEREO_VIEWS` views in which both cameras
            found the board.
    """

    if len(images_a) != len(images_b):
        raise StereoError(
            f"--stereo pairs camera B's views with camera A's by order: got {len(images_a)} "
            f"of A and {len(images_b)} of B"
        )
    for model in (camera_a, camera_b):
        if not model.has_plane:
            raise StereoError(f"{model.source}: no plane pose (calibrate each camera first)")
    names_a, names_b = labels or (
        [f"A view {i}" for i in range(len(images_a))],
        [f"B view {i}" for i in range(len(images_b))],
    )
    obj, pts_a, pts_b, rejected = [], [], [], []
    for i, (a, b) in enumerate(zip(images_a, images_b)):
        ga, gb = _gray(a), _gray(b)
        if ga is None or gb is None:
            rejected.append(f"{names_a[i]} / {names_b[i]}: unreadable image")
            continue
        _size_check(ga, camera_a, str(names_a[i]))
        _size_check(gb, camera_b, str(names_b[i]))
        va, vb = detect(board, ga), detect(board, gb)
        if isinstance(va, str) or isinstance(vb, str):
            why = va if isinstance(va, str) else vb
            rejected.append(f"{names_a[i]} / {names_b[i]}: {why}")
            continue
        if va.object_points.shape != vb.object_points.shape or not np.allclose(
            va.object_points, vb.object_points
        ):
            rejected.append(f"{names_a[i]} / {names_b[i]}: not the same corners in both views")
            continue
        obj.append(va.object_points.astype(np.float32))
        pts_a.append(va.image_points.reshape(-1, 1, 2).astype(np.float32))
        pts_b.append(vb.image_points.reshape(-1, 1, 2).astype(np.float32))
    if len(obj) < MIN_STEREO_VIEWS:
        detail = f" ({rejected[0]})" if rejected else ""
        raise StereoError(
            f"a rig frame needs {MIN_STEREO_VIEWS} views in which both cameras see the board, "
            f"got {len(obj)}{detail}"
        )
    flips = [False] * len(obj)
    if board.kind == "chessboard":
        flips = _numbering(obj, pts_a, pts_b, camera_a, camera_b)
    best = None
    for choice in (flips, [not f for f in flips]) if board.kind == "chessboard" else (flips,):
        b_pts = [p[::-1].copy() if f else p for p, f in zip(pts_b, choice)]
        solved = _stereo(obj, pts_a, b_pts, camera_a, camera_b)
        if best is None or solved[0] < best[0]:
            best = solved
    rms, R, T = best
    R, T = np.asarray(R, float), np.asarray(T, float).ravel()
    a, b = with_rig_frame(camera_a, camera_b, R, T)
    return StereoRig(R, T, float(rms), len(obj), rejected, a, b)


def _stereo(obj: list, pts_a: list, pts_b: list, a: CameraModel, b: CameraModel) -> tuple:
    """(RMS px, R, T) of ``cv2.stereoCalibrate`` with both cameras' intrinsics fixed."""
    import cv2

    criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 200, 1e-12)
    rms, *_, R, T, _, _ = cv2.stereoCalibrate(
        obj,
        pts_a,
        pts_b,
        a.K,
        a.dist,
        b.K,
        b.dist,
        (a.width, a.height),
        flags=cv2.CALIB_FIX_INTRINSIC,
        criteria=criteria,
    )
    return float(rms), R, T


def _numbering(obj: list, pts_a: list, pts_b: list, a: CameraModel, b: CameraModel) -> list:
    """Per view, whether camera B numbered the chessboard's corners turned by 180 degrees
    relative to camera B's numbering in the first view: a chessboard's corner order is fixed
    only up to that turn, and two cameras seeing it from different sides can differ. Each
    view's B numbering is the one (as found, or reversed) whose relative pose B-to-A (from
    each camera's own pose of the board) lies nearer the first view's; the caller tries that
    set and its opposite and keeps the better fit."""
    import cv2

    def relative(i: int, reverse: bool) -> np.ndarray:
        pb = pts_b[i][::-1] if reverse else pts_b[i]
        _, ra, _ = cv2.solvePnP(obj[i], pts_a[i], a.K, a.dist)
        _, rb, _ = cv2.solvePnP(obj[i], pb, b.K, b.dist)
        return cv2.Rodrigues(rb)[0] @ cv2.Rodrigues(ra)[0].T

    def angle(r1: np.ndarray, r2: np.ndarray) -> float:
        return float(np.linalg.norm(cv2.Rodrigues(r1 @ r2.T)[0]))

    reference = relative(0, False)
    return [False] + [
        angle(relative(i, True), reference) < angle(relative(i, False), reference)
        for i in range(1, len(obj))
    ]


def with_rig_frame(
    camera_a: CameraModel, camera_b: CameraModel, R: np.ndarray, T: np.ndarray
) -> tuple[CameraModel, CameraModel]:
    """Both camera files with their board's pose in camera A's frame, given camera B's pose
    ``x_B = R x_A + T`` (m)."""
    import cv2

    Ra, Rb = camera_a.R, camera_b.R
    rig_a = (cv2.Rodrigues(Ra)[0].ravel(), np.asarray(camera_a.plane_tvec, float))
    rb_rig = R.T @ Rb
    tb_rig = R.T @ (np.asarray(camera_b.plane_tvec, float) - T)
    rig_b = (cv2.Rodrigues(rb_rig)[0].ravel(), tb_rig)
    return (
        replace(camera_a, rig_rvec=rig_a[0], rig_tvec=rig_a[1]),
        replace(camera_b, rig_rvec=rig_b[0], rig_tvec=rig_b[1]),
    )
