"""A camera model per working plane: lens (K, distortion) and the pose of the plane it sees.

Measurements go through it, not through one pixel size: the observations of a frame (edge
points, center line, shoulder points, in pixels) are undistorted, then mapped through the
plane's homography ``H = K [r1 r2 t]`` into metric plane coordinates. The plane is the board of
the first calibration view (put it where the needle moves); its pose ``plane_rvec``,
``plane_tvec`` (board -> camera, OpenCV's Rodrigues vector and metres) is the one
``cv2.calibrateCamera`` returns for that view.

Plane coordinates are millimetres in the board's frame, seen from the camera: ``(x_b, -y_b)``
when the camera is on the board's -z side (OpenCV's usual board frame), so that they are
right-handed as :mod:`rcmcal.geometry.estimate` expects and agree in orientation with the pixel-size
fallback ``(u, -v) * s`` of :mod:`rcmcal.vision.camera`.

Files (docs/vision.md, "Camera files"): :mod:`rcmcal.vision.camera_files` reads OpenCV FileStorage
YAML, ROS ``camera_info`` YAML and rcmcal's earlier format, and writes FileStorage YAML.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np

from rcmcal.vision.camera import Camera, CameraError, distort_normalized, undistort_points


@dataclass(frozen=True)
class CameraModel:
    """Intrinsics, distortion and (optionally) the pose of the measurement plane.

    Attributes:
        width, height: image size, pixels.
        K: (3, 3) intrinsic matrix, pixels.
        dist: distortion coefficients, OpenCV's order ``(k1, k2, p1, p2[, k3[, k4, k5, k6]])``.
        plane_rvec: (3,) Rodrigues rotation board -> camera, or None (no plane pose).
        plane_tvec: (3,) translation board -> camera, metres, or None.
        rms_px: RMS reprojection error of the calibration, pixels (None: unknown).
        pixel_size_mm: millimetres per pixel at the plane, for the fallback path of files that
            carry no plane pose (rcmcal's earlier format); None otherwise.
        source: where it was read from (for messages).
    """

    width: int
    height: int
    K: np.ndarray
    dist: np.ndarray = field(default_factory=lambda: np.zeros(5))
    plane_rvec: np.ndarray | None = None
    plane_tvec: np.ndarray | None = None
    rms_px: float | None = None
    pixel_size_mm: float | None = None
    source: str = "camera"

    def __post_init__(self) -> None:
        object.__setattr__(self, "K", np.asarray(self.K, float).reshape(3, 3))
        object.__setattr__(self, "dist", np.asarray(self.dist, float).ravel())
        for name in ("plane_rvec", "plane_tvec"):
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, np.asarray(value, float).reshape(3))
        from rcmcal.vision.camera_files import validate_model

        validate_model(self)

    # ---- construction and files --------------------------------------------------------------

    @classmethod
    def load(cls, path: str | os.PathLike) -> CameraModel:
        """Read a camera file: OpenCV FileStorage YAML, ROS camera_info YAML, or rcmcal's own."""
        from rcmcal.vision.camera_files import load_camera_model

        return load_camera_model(path)

    def save(self, path: str | os.PathLike, extra: dict | None = None) -> os.PathLike:
        """Write OpenCV FileStorage YAML (``cv2.FileStorage`` reads it), atomically."""
        from rcmcal.vision.camera_files import save_camera_model

        return save_camera_model(path, self, extra)

    @classmethod
    def from_camera(cls, camera: Camera, rms_px: float | None = None) -> CameraModel:
        """The model of a :class:`~rcmcal.vision.camera.Camera` whose world z = 0 is the plane."""
        import cv2

        rvec = cv2.Rodrigues(np.asarray(camera.R, float))[0].ravel()
        return cls(camera.width, camera.height, camera.K, camera.dist, rvec, camera.t, rms_px)

    # ---- geometry ----------------------------------------------------------------------------

    @property
    def has_plane(self) -> bool:
        return self.plane_rvec is not None and self.plane_tvec is not None

    @property
    def has_distortion(self) -> bool:
        return bool(np.any(self.dist != 0.0))

    @property
    def R(self) -> np.ndarray:
        """Rotation board -> camera."""
        import cv2

        self._need_plane()
        return cv2.Rodrigues(self.plane_rvec)[0]

    def _need_plane(self) -> None:
        if not self.has_plane:
            raise CameraError(
                f"{self.source}: no plane pose (plane_rvec, plane_tvec): calibrate with "
                "`rcmcal camera-calibrate`, the board in the needle's plane in the first image"
            )

    @property
    def _flip(self) -> float:
        """-1 when the camera sits on the board's -z side (plane y axis flipped), else +1."""
        centre_b = -self.R.T @ self.plane_tvec
        return -1.0 if centre_b[2] < 0 else 1.0

    def homography(self) -> np.ndarray:
        """3x3 map from plane coordinates (mm, as documented above) to ideal pixels."""
        R = self.R
        scale = np.diag([1e-3, self._flip * 1e-3, 1.0])  # plane mm -> board metres
        return self.K @ np.stack([R[:, 0], R[:, 1], self.plane_tvec], axis=1) @ scale

    def undistort_pixels(self, pixels: np.ndarray) -> np.ndarray:
        """Ideal (distortion-free) pixel coordinates (N, 2) of measured pixels, same K."""
        pts = np.asarray(pixels, float).reshape(-1, 2)
        if not self.has_distortion or len(pts) == 0:
            return pts.copy()
        return undistort_points(pts, self.K, self.dist, P=self.K)

    def distort_pixels(self, ideal: np.ndarray) -> np.ndarray:
        """Measured pixel coordinates (N, 2) of ideal ones (the inverse of undistortion)."""
        p = np.asarray(ideal, float).reshape(-1, 2)
        if not self.has_distortion:
            return p.copy()
        Kinv = np.linalg.inv(self.K)
        xn = p @ Kinv[:2, :2].T + Kinv[:2, 2]
        xd, yd = distort_normalized(xn[:, 0], xn[:, 1], self.dist)
        K = self.K
        return np.stack([K[0, 0] * xd + K[0, 1] * yd + K[0, 2], K[1, 1] * yd + K[1, 2]], axis=1)

    def ideal_to_plane_mm(self, ideal_px: np.ndarray) -> np.ndarray:
        """Plane coordinates (N, 2, mm) of ideal pixel coordinates (N, 2)."""
        p = np.atleast_2d(np.asarray(ideal_px, float))
        h = np.linalg.solve(self.homography(), np.vstack([p.T, np.ones(len(p))]))
        return (h[:2] / h[2]).T

    def plane_mm_to_image(self, coords_mm: np.ndarray) -> np.ndarray:
        """Measured (distorted) pixel coordinates (N, 2) of plane coordinates (N, 2, mm)."""
        c = np.atleast_2d(np.asarray(coords_mm, float))
        h = self.homography() @ np.vstack([c.T, np.ones(len(c))])
        return self.distort_pixels((h[:2] / h[2]).T)

    def pixel_size_at_mm(self, coords_mm: np.ndarray) -> float:
        """Millimetres per ideal pixel at plane point ``coords_mm`` (square root of the area)."""
        H = self.homography()
        p = H @ np.array([float(coords_mm[0]), float(coords_mm[1]), 1.0])
        jac = (H[:2, :2] * p[2] - np.outer(p[:2], H[2, :2])) / p[2] ** 2
        return float(1.0 / np.sqrt(abs(np.linalg.det(jac))))

    def working_distance_mm(self) -> float:
        """Distance of the camera centre from the plane, millimetres."""
        centre_b = -self.R.T @ self.plane_tvec
        return float(abs(centre_b[2]) * 1e3)

    def nominal_pixel_size_mm(self) -> float:
        """Millimetres per pixel at the plane point seen at the image centre (or the fallback)."""
        if not self.has_plane:
            if self.pixel_size_mm is None:
                self._need_plane()
            return float(self.pixel_size_mm)
        centre = np.array([[(self.width - 1) / 2.0, (self.height - 1) / 2.0]])
        return self.pixel_size_at_mm(self.ideal_to_plane_mm(self.undistort_pixels(centre))[0])

    def to_camera(self) -> Camera:
        """The :class:`~rcmcal.vision.camera.Camera` with world = the board frame."""
        pixel = self.pixel_size_mm
        if pixel is None and self.has_plane:
            pixel = self.nominal_pixel_size_mm()
        return Camera(
            width=self.width,
            height=self.height,
            K=self.K,
            dist=self.dist,
            R=self.R if self.has_plane else np.eye(3),
            t=self.plane_tvec if self.has_plane else np.zeros(3),
            pixel_size_m=None if pixel is None else pixel * 1e-3,
        )
