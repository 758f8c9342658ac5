"""Camera calibration from checkerboard images (Zhang's method through OpenCV).

The paper's board: 9 x 7 inner corners (OpenCV's pattern convention: corners, not squares) of
1 mm squares. The resulting camera model's plane pose is the board pose of the first image, and its
pixel size is the one at that board: put the board in the needle's plane for the first image
(a board 1 mm off the needle's plane at 150 mm gives a 0.67 % scale error; see
docs/vision.md and :mod:`rcmcal.vision.camera_model`).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from rcmcal.errors import RcmcalError
from rcmcal.geometry.plane import Plane
from rcmcal.vision.camera import Camera, CameraModelError
from rcmcal.vision.camera_model import CameraModel
from rcmcal.vision.lens import _calibrate, choose_lens_model

#: Fewest usable board views Zhang's method gets a full intrinsic matrix from.
MIN_VIEWS = 3
#: The views' board normals must spread by at least this much (degrees).
MIN_TILT_SPREAD_DEG = 10.0


class CalibrationError(RcmcalError):
    """The images cannot calibrate a camera (no board found, too few views, ...)."""


@dataclass(frozen=True)
class CameraCalibration:
    """Result of :func:`calibrate_camera`."""

    camera: Camera
    rms_px: float
    images_used: int
    images_total: int
    pixel_size_mm: float
    rejected: list[str] = field(default_factory=list)
    per_view_rms_px: list[float] = field(default_factory=list)
    model: CameraModel | None = None
    distortion_model: str = ""
    holdout_rms_px: float = float("nan")

    def to_json(self) -> dict:
        return {
            "images_used": self.images_used,
            "images_total": self.images_total,
            "rms_px": self.rms_px,
            "camera_matrix": self.camera.K.tolist(),
            "dist_coeffs": self.camera.dist.tolist(),
            "pixel_size_mm": self.pixel_size_mm,
            "image_width": self.camera.width,
            "image_height": self.camera.height,
            "rejected": list(self.rejected),
            "distortion_model": self.distortion_model,
            "holdout_rms_px": self.holdout_rms_px,
            "plane_rvec": None if self.model is None else self.model.plane_rvec.tolist(),
            "plane_tvec_mm": None if self.model is None else (self.model.plane_tvec * 1e3).tolist(),
        }


#: Most inner corners per side a board pattern may have.
MAX_PATTERN_SIDE = 200


def parse_pattern(text: str) -> tuple[int, int]:
    """``"9x7"`` -> (9, 7) inner corners (columns, rows), each side 2 .. MAX_PATTERN_SIDE."""
    try:
        cols, rows = (int(v) for v in str(text).lower().replace("*", "x").split("x"))
    except ValueError:
        raise CalibrationError(
            f"pattern must look like 9x7 (inner corners per row x per column), got {text!r}"
        ) from None
    if cols < 2 or rows < 2:
        raise CalibrationError(f"a pattern needs at least 2x2 inner corners, got {text!r}")
    if cols > MAX_PATTERN_SIDE or rows > MAX_PATTERN_SIDE:
        raise CalibrationError(
            f"pattern {text!r} is too large (at most {MAX_PATTERN_SIDE} inner corners a side)"
        )
    return cols, rows


def find_corners(gray: np.ndarray, pattern: tuple[int, int]) -> np.ndarray | None:
    """Sub-pixel inner corners (N, 2) of the board in a grey image, OpenCV's order; or None.

    The board is found on a reduced copy (fast), then every corner is refined at full
    resolution (``cornerSubPix``, window sized from the corner spacing).
    """
    import cv2

    if gray.dtype != np.uint8:
        g = gray.astype(np.float64)
        g = (255 * (g - g.min()) / max(np.ptp(g), 1e-12)).astype(np.uint8)
    else:
        g = np.ascontiguousarray(gray)
    if min(g.shape) < 4 * (max(pattern) + 1) or g.ndim != 2:
        return None  # too small to hold the board
    scale = min(1.0, 1200.0 / max(g.shape))
    small = (
        g if scale == 1.0 else cv2.resize(g, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
    )
    flags = cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE
    ok, corners = cv2.findChessboardCorners(small, pattern, flags=flags)
    if not ok:
        try:
            ok, corners = cv2.findChessboardCornersSB(
                small, pattern, flags=cv2.CALIB_CB_NORMALIZE_IMAGE
            )
        except cv2.error:
            ok = False
    if not ok or corners is None:
        return None
    pts = corners.reshape(-1, 2).astype(np.float64)
    # pixel centres: (x + 0.5) / scale - 0.5 maps reduced to full-resolution coordinates
    pts = (pts + 0.5) / scale - 0.5
    grid = pts.reshape(pattern[1], pattern[0], 2)
    spacing = min(
        float(np.median(np.linalg.norm(np.diff(grid, axis=1), axis=2))),
        float(np.median(np.linalg.norm(np.diff(grid, axis=0), axis=2))),
    )
    half = int(max(3, min(0.3 * spacing, 40)))
    crit = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_MAX_ITER, 100, 1e-5)
    refined = cv2.cornerSubPix(
        g, pts.astype(np.float32).reshape(-1, 1, 2), (half, half), (-1, -1), crit
    )
    return refined.reshape(-1, 2).astype(np.float64)


def _to_gray(image: np.ndarray) -> np.ndarray:
    import cv2

    if image.ndim == 3 and image.shape[2] >= 3:
        return cv2.cvtColor(np.ascontiguousarray(image[:, :, :3]), cv2.COLOR_BGR2GRAY)
    if image.ndim == 3:
        return image[:, :, 0]
    return image


def pixel_size_at_board(
    K: np.ndarray, rvec: np.ndarray, tvec: np.ndarray, pattern: tuple[int, int], square_m: float
) -> float:
    """Metres per pixel at the centre of the board's corner grid (ideal pinhole, no distortion)."""
    import cv2

    R = cv2.Rodrigues(np.asarray(rvec, float).reshape(3))[0]
    cam = Camera(width=1, height=1, K=K)
    plane = Plane(np.asarray(tvec, float).reshape(3), R[:, 0], R[:, 1])
    center = ((pattern[0] - 1) * square_m / 2, (pattern[1] - 1) * square_m / 2)
    return cam.pixel_size_at(plane, center)


def _labels(images: Sequence, names: Sequence[str] | None) -> list[str]:
    if names is not None:
        return list(names)
    return [
        str(im) if isinstance(im, (str, os.PathLike)) else f"image {i}"
        for i, im in enumerate(images)
    ]


def _load_view(item: np.ndarray | str | os.PathLike, label: str, first: bool) -> np.ndarray | None:
    """The image of one view (None: unreadable, skipped); the first view must be readable."""
    from rcmcal.vision.frames import read_frame

    if not isinstance(item, (str, os.PathLike)):
        return np.asarray(item)
    image = read_frame(item)
    if image is None:
        if not Path(item).exists():
            raise CalibrationError(f"{item}: no such file")
        if first:
            raise CalibrationError(f"{label} cannot be decoded (it sets the plane pose)")
    return image


def _board_views(
    images: Sequence, pattern: tuple[int, int], labels: list[str]
) -> tuple[list[np.ndarray], list[int], list[str], tuple[int, int]]:
    """Corners of every view that shows the board: (corners, used indices, rejected, size)."""
    cols, rows = pattern
    corners_all, used, rejected = [], [], []
    size = None
    for i, item in enumerate(images):
        image = _load_view(item, labels[i], i == 0)
        if image is None:
            rejected.append(f"{labels[i]}: unreadable image")
            continue
        h, w = image.shape[:2]
        if size is None:
            size = (w, h)
        elif size != (w, h):
            raise CalibrationError(
                f"images of different sizes: {labels[i]} is {w}x{h}, the first is "
                f"{size[0]}x{size[1]}"
            )
        corners = find_corners(_to_gray(image), pattern)
        if corners is None:
            if i == 0:
                raise CalibrationError(
                    f"no {cols}x{rows} board found in {labels[0]}, the first image (its board "
                    "sets the plane pose); check the pattern (inner corners) and the image"
                )
            rejected.append(f"{labels[i]}: no {cols}x{rows} board found")
            continue
        corners_all.append(corners)
        used.append(i)
    assert size is not None
    return corners_all, used, rejected, size


def calibrate_camera(
    images: Sequence[np.ndarray | str | os.PathLike],
    pattern: tuple[int, int] = (9, 7),
    square_mm: float = 1.0,
    names: Sequence[str] | None = None,
) -> CameraCalibration:
    """Zhang calibration from board images (arrays or files); plane pose of the first board.

    Raises :class:`CalibrationError` when the first image shows no board, when fewer than
    :data:`MIN_VIEWS` images do, or when the images differ in size.
    """
    import cv2

    if not images:
        raise CalibrationError("no images given")
    if not (np.isfinite(square_mm) and square_mm > 0):
        raise CalibrationError(f"square_mm must be a positive number, got {square_mm}")
    square_m = square_mm * 1e-3
    labels = _labels(images, names)
    corners, used, rejected, size = _board_views(images, pattern, labels)
    cols, rows = pattern
    if len(used) < MIN_VIEWS:
        raise CalibrationError(
            f"only {len(used)} image(s) with a {cols}x{rows} board; at least {MIN_VIEWS} views "
            "at different tilts are needed"
        )
    obj = np.zeros((cols * rows, 3), np.float32)
    obj[:, :2] = np.mgrid[0:cols, 0:rows].T.reshape(-1, 2) * square_m
    object_points = [obj] * len(used)
    image_points = [c.astype(np.float32).reshape(-1, 1, 2) for c in corners]
    lens = choose_lens_model(object_points, image_points, size)
    fit = _calibrate(object_points, image_points, size, lens.flags)
    if fit is None:
        raise CalibrationError("the calibration did not converge: add views at different tilts")
    rms, K, dist, rvecs, tvecs = fit
    _check_tilts(rvecs)
    per_view = []
    for op, ip, rv, tv in zip(object_points, image_points, rvecs, tvecs):
        proj, _ = cv2.projectPoints(op, rv, tv, K, dist)
        per_view.append(float(np.sqrt(np.mean(np.sum((proj - ip) ** 2, axis=2)))))
    pixel = pixel_size_at_board(K, rvecs[0], tvecs[0], pattern, square_m)
    model = _model(size, K, dist, rvecs[0], tvecs[0], float(rms), pixel)
    return CameraCalibration(
        camera=model.to_camera(),
        rms_px=float(rms),
        images_used=len(used),
        images_total=len(images),
        pixel_size_mm=pixel * 1e3,
        rejected=rejected,
        per_view_rms_px=per_view,
        model=model,
        distortion_model=lens.name,
        holdout_rms_px=lens.holdout_rms_px,
    )


def _check_tilts(rvecs: Sequence[np.ndarray]) -> None:
    """Zhang's method needs boards at different orientations: refuse parallel views."""
    import cv2

    normals = np.array([cv2.Rodrigues(np.asarray(r, float))[0][:, 2] for r in rvecs])
    cosines = np.clip(np.abs(normals @ normals.T), 0.0, 1.0)
    spread_deg = float(np.rad2deg(np.arccos(cosines.min())))
    if spread_deg < MIN_TILT_SPREAD_DEG:
        raise CalibrationError(
            f"the board views are all parallel (within {spread_deg:.1f} deg): tilt the board "
            f"by at least {MIN_TILT_SPREAD_DEG:g} deg between views"
        )


def _model(
    size: tuple[int, int],
    K: np.ndarray,
    dist: np.ndarray,
    rvec: np.ndarray,
    tvec: np.ndarray,
    rms: float,
    pixel_m: float,
) -> CameraModel:
    """The calibrated model: image ``size`` (px), the first view's board pose (``rvec``,
    ``tvec`` m), ``rms`` (px) and ``pixel_m`` (m per pixel at the board)."""
    try:
        return CameraModel(
            width=int(size[0]),
            height=int(size[1]),
            K=K,
            dist=np.asarray(dist, float).ravel(),
            plane_rvec=np.asarray(rvec, float).ravel(),
            plane_tvec=np.asarray(tvec, float).ravel(),
            rms_px=rms,
            pixel_size_mm=pixel_m * 1e3,
            source="the calibration",
        )
    except CameraModelError as exc:
        raise CalibrationError(f"the calibration gave an unusable camera ({exc})") from None


def calibration_yaml_extra(
    cal: CameraCalibration, pattern: tuple[int, int], square_mm: float
) -> dict:
    """Extra keys written beside the camera in the file (for people; ignored on load)."""
    return {
        "images_used": cal.images_used,
        "pattern": f"{pattern[0]}x{pattern[1]}",
        "square_mm": float(square_mm),
        "pixel_size_mm": float(cal.pixel_size_mm),
        "plane_note": "plane pose = the board of the first image (board -> camera, metres)",
    }
