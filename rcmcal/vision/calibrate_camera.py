"""Camera calibration from checkerboard images (Zhang's method through OpenCV).

The paper's board: 9 x 7 inner corners (OpenCV's pattern convention: corners, not squares) of
1 mm squares. The resulting camera's extrinsics are the board pose of the first image
(world = that board's frame), and its pixel size is the one at that board: put the board in the
needle's plane for the first image (NOTES.md section 5: a board 1 mm off the needle's plane at
150 mm gives a 0.67 % scale error).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from rcmcal.errors import RcmcalError
from rcmcal.vision.camera import Camera, Plane

#: Fewest usable board views Zhang's method gets a full intrinsic matrix from.
MIN_VIEWS = 3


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
        }


def parse_pattern(text: str) -> tuple[int, int]:
    """``"9x7"`` -> (9, 7) inner corners (columns, rows)."""
    try:
        cols, rows = (int(v) for v in str(text).lower().replace("*", "x").split("x"))
    except ValueError:
        raise CalibrationError(
            f"pattern must look like 9x7 (inner corners per row x per column), got {text!r}"
        ) from None
    if cols < 2 or rows < 2:
        raise CalibrationError(f"a pattern needs at least 2x2 inner corners, got {text!r}")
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


def calibrate_camera(
    images: Sequence[np.ndarray | str | os.PathLike],
    pattern: tuple[int, int] = (9, 7),
    square_mm: float = 1.0,
    names: Sequence[str] | None = None,
) -> CameraCalibration:
    """Zhang calibration from board images (arrays or files); pixel size at the first board.

    Raises :class:`CalibrationError` when the first image shows no board, when fewer than
    :data:`MIN_VIEWS` images do, or when the images differ in size.
    """
    import cv2

    from rcmcal.vision.evaluate import read_frame

    if not images:
        raise CalibrationError("no images given")
    if not (square_mm > 0 and np.isfinite(square_mm)):
        raise CalibrationError(f"--square-mm must be positive, got {square_mm}")
    square_m = square_mm * 1e-3
    labels = (
        list(names)
        if names is not None
        else [
            str(im) if isinstance(im, (str, os.PathLike)) else f"image {i}"
            for i, im in enumerate(images)
        ]
    )
    cols, rows = pattern
    obj = np.zeros((cols * rows, 3), np.float32)
    obj[:, :2] = np.mgrid[0:cols, 0:rows].T.reshape(-1, 2) * square_m
    object_points, image_points, used, rejected = [], [], [], []
    size = None
    for i, item in enumerate(images):
        if isinstance(item, (str, os.PathLike)):
            image = read_frame(item)
            if image is None:
                if not Path(item).exists():
                    raise CalibrationError(f"{item}: no such file")
                rejected.append(f"{labels[i]}: unreadable image")
                if i == 0:
                    raise CalibrationError(
                        f"{labels[i]} cannot be decoded (it sets the pixel size)"
                    )
                continue
        else:
            image = np.asarray(item)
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
                    "sets the pixel size); check --pattern (inner corners) and the image"
                )
            rejected.append(f"{labels[i]}: no {cols}x{rows} board found")
            continue
        object_points.append(obj)
        image_points.append(corners.astype(np.float32).reshape(-1, 1, 2))
        used.append(i)
    if len(used) < MIN_VIEWS:
        raise CalibrationError(
            f"only {len(used)} image(s) with a {cols}x{rows} board; at least {MIN_VIEWS} views "
            "at different tilts are needed"
        )
    flags = 0
    crit = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_MAX_ITER, 100, 1e-12)
    rms, K, dist, rvecs, tvecs = cv2.calibrateCamera(
        object_points, image_points, size, None, None, flags=flags, criteria=crit
    )
    if not np.isfinite(rms) or K[0, 0] <= 0:
        raise CalibrationError("the calibration did not converge: add views at different tilts")
    per_view = []
    for op, ip, rv, tv in zip(object_points, image_points, rvecs, tvecs):
        proj, _ = cv2.projectPoints(op, rv, tv, K, dist)
        per_view.append(float(np.sqrt(np.mean(np.sum((proj - ip) ** 2, axis=2)))))
    pixel = pixel_size_at_board(K, rvecs[0], tvecs[0], pattern, square_m)
    R0 = cv2.Rodrigues(rvecs[0])[0]
    camera = Camera(
        width=int(size[0]),
        height=int(size[1]),
        K=K,
        dist=np.asarray(dist, float).ravel(),
        R=R0,
        t=np.asarray(tvecs[0], float).ravel(),
        pixel_size_m=pixel,
    )
    return CameraCalibration(
        camera=camera,
        rms_px=float(rms),
        images_used=len(used),
        images_total=len(images),
        pixel_size_mm=pixel * 1e3,
        rejected=rejected,
        per_view_rms_px=per_view,
    )


def calibration_yaml_extra(
    cal: CameraCalibration, pattern: tuple[int, int], square_mm: float
) -> dict:
    """Extra keys written beside the camera in the YAML file (for people; ignored on load)."""
    return {
        "rms_px": cal.rms_px,
        "images_used": cal.images_used,
        "pattern": f"{pattern[0]}x{pattern[1]}",
        "square_mm": float(square_mm),
        "pixel_size_note": "at the board of the first image (world frame = that board)",
    }
