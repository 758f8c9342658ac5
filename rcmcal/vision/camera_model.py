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

from dataclasses import dataclass, field, replace

import numpy as np

from rcmcal.vision.camera import (
    Camera,
    CameraModelError,
    camera_file_error,
    distort_normalized,
    undistort_points,
)

#: The distortion vector lengths OpenCV knows.
DIST_SIZES = (4, 5, 8, 12, 14)
#: Distortion is refused when undistorting and distorting again misses by more than this (px).
DISTORTION_ROUND_TRIP_PX = 0.5
#: ... or when it moves a pixel of the frame by more than this fraction of the image diagonal.
MAX_DISTORTION_SHIFT = 0.5
#: The plane must be seen at less than about 84 degrees from its normal.
MIN_VIEW_COSINE = 0.1
#: Undistortion may scale a frame corner's distance from the centre by at most this (or 1/it).
MAX_DISTORTION_SCALE = 4.0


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
        intrinsics_std: one standard deviation of ``fx``, ``fy``, ``cx``, ``cy`` (px) and of
            each distortion coefficient (``k1`` ...; unitless), from the calibration's
            covariance; None: unknown.
        rig_rvec, rig_tvec: the board's pose in the rig's common frame (board -> rig,
            Rodrigues vector and metres), or None. Cameras whose files share one rig frame
            can measure the needle together (:mod:`rcmcal.vision.needle_offset`).
        quality: ``"weak"`` when its calibration left the focal length uncertain by over 1 %
            (``camera-calibrate`` writes it), ``"good"``, or None (unknown).
        lens_model: the lens model its calibration chose (``k1k2`` ...), or None.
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
    intrinsics_std: dict[str, float] | None = field(default=None, compare=False)
    rig_rvec: np.ndarray | None = None
    rig_tvec: np.ndarray | None = None
    quality: str | None = field(default=None, compare=False)
    lens_model: str | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "K", np.asarray(self.K, float).reshape(3, 3))
        object.__setattr__(self, "dist", np.asarray(self.dist, float).ravel())
        for name in ("plane_rvec", "plane_tvec", "rig_rvec", "rig_tvec"):
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, np.asarray(value, float).reshape(3))
        validate_model(self)

    # ---- construction ------------------------------------------------------------------------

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
            raise CameraModelError(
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

    # ---- the rig frame shared with other cameras ----------------------------------------------

    @property
    def has_rig_pose(self) -> bool:
        return self.has_plane and self.rig_rvec is not None and self.rig_tvec is not None

    def _need_rig(self) -> None:
        if not self.has_rig_pose:
            raise CameraModelError(
                f"{self.source}: no rig pose (rig_rvec, rig_tvec: the board in the rig's frame)"
            )

    @property
    def R_rig(self) -> np.ndarray:
        """Rotation board -> rig."""
        import cv2

        self._need_rig()
        return cv2.Rodrigues(self.rig_rvec)[0]

    def centre_rig_m(self) -> np.ndarray:
        """The camera's centre in the rig frame (metres)."""
        return self.R_rig @ (-self.R.T @ self.plane_tvec) + self.rig_tvec

    def rays_rig(self, ideal_px: np.ndarray) -> np.ndarray:
        """Unit directions (N, 3, rig frame) of the rays through ideal pixels (N, 2)."""
        p = np.atleast_2d(np.asarray(ideal_px, float))
        rays_cam = np.linalg.solve(self.K, np.vstack([p.T, np.ones(len(p))]))
        rays = (self.R_rig @ self.R.T @ rays_cam).T
        return rays / np.linalg.norm(rays, axis=1, keepdims=True)

    def towards_camera_rig(self) -> np.ndarray:
        """The board's unit normal pointing towards the camera, rig frame."""
        return self.R_rig @ np.array([0.0, 0.0, self._flip])

    def depth_off_board_m(self, points_rig: np.ndarray) -> np.ndarray:
        """Distances (N,) of rig-frame points (N, 3, m) off the board plane, towards the
        camera positive (metres)."""
        return (np.atleast_2d(points_rig) - self.rig_tvec) @ self.towards_camera_rig()

    def with_plane_offset(self, offset_m: float) -> CameraModel:
        """The same camera measuring on the plane ``offset_m`` metres in front of its board
        (towards the camera: +), same in-plane axes; a rig pose moves with it."""
        shift_board = np.array([0.0, 0.0, self._flip * float(offset_m)])
        changes: dict = {"plane_tvec": self.plane_tvec + self.R @ shift_board}
        if self.has_rig_pose:
            changes["rig_tvec"] = self.rig_tvec + self.R_rig @ shift_board
        return replace(self, **changes)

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


# ---- checks on the whole model ---------------------------------------------------------------


def validate_model(m: CameraModel) -> None:
    """Raise :class:`CameraModelError` (naming the file and key) unless ``m`` is usable."""
    src = m.source
    K = m.K
    if not np.all(np.isfinite(K)):
        raise camera_file_error(src, "camera_matrix", K.ravel().tolist(), "not finite")
    if abs(K[1, 0]) > 1e-12 or abs(K[2, 0]) > 1e-12 or abs(K[2, 1]) > 1e-12 or K[2, 2] != 1.0:
        raise camera_file_error(
            src, "camera_matrix", K.ravel().tolist(), "must be [[fx,s,cx],[0,fy,cy],[0,0,1]]"
        )
    if not (K[0, 0] > 0 and K[1, 1] > 0):
        raise camera_file_error(
            src, "camera_matrix", K.ravel().tolist(), "focal lengths must be positive"
        )
    diag = float(np.hypot(m.width, m.height))
    if max(K[0, 0], K[1, 1]) > 1e3 * diag or min(K[0, 0], K[1, 1]) < 1e-3 * diag:
        raise camera_file_error(
            src, "camera_matrix", [K[0, 0], K[1, 1]], "focal length absurd for the image"
        )
    if not (-m.width <= K[0, 2] <= 2 * m.width and -m.height <= K[1, 2] <= 2 * m.height):
        raise camera_file_error(
            src, "camera_matrix", [K[0, 2], K[1, 2]], "principal point far off the image"
        )
    if m.dist.size not in DIST_SIZES or not np.all(np.isfinite(m.dist)):
        raise camera_file_error(
            src, "distortion_coefficients", m.dist.tolist(), "needs 4, 5, 8, 12 or 14 finite values"
        )
    if m.has_distortion:
        _check_distortion(m)
    if m.plane_tvec is not None:
        t = m.plane_tvec
        if not 0 < t[2] < 1e3 or np.linalg.norm(t) > 1e3:
            raise camera_file_error(
                src, "plane_tvec", t.tolist(), "the plane must lie in front of the camera (metres)"
            )
        if np.linalg.norm(m.plane_rvec) > 4 * np.pi:
            raise camera_file_error(
                src, "plane_rvec", m.plane_rvec.tolist(), "not a rotation vector"
            )
        normal = m.R[:, 2]
        if abs(normal @ t) / np.linalg.norm(t) < MIN_VIEW_COSINE:
            raise camera_file_error(
                src, "plane_rvec", m.plane_rvec.tolist(), "the plane is seen edge-on"
            )
    _check_rig_pose(m)


def _check_rig_pose(m: CameraModel) -> None:
    """``rig_rvec`` and ``rig_tvec`` go together, with a plane pose, and are sane."""
    if (m.rig_rvec is None) != (m.rig_tvec is None):
        raise CameraModelError(f"camera file {m.source}: rig_rvec and rig_tvec go together")
    if m.rig_rvec is None:
        return
    if not m.has_plane:
        raise CameraModelError(
            f"camera file {m.source}: a rig pose (rig_rvec, rig_tvec) needs a plane pose"
        )
    if np.linalg.norm(m.rig_rvec) > 4 * np.pi:
        raise camera_file_error(m.source, "rig_rvec", m.rig_rvec.tolist(), "not a rotation vector")
    if np.linalg.norm(m.rig_tvec) > 1e3:
        raise camera_file_error(
            m.source, "rig_tvec", m.rig_tvec.tolist(), "more than 1 km from the rig's origin"
        )


def _check_distortion(m: CameraModel) -> None:
    """The distortion must be invertible over the frame, and move no pixel absurdly far."""
    u = np.linspace(0, m.width - 1, 9)
    v = np.linspace(0, m.height - 1, 7)
    grid = np.stack(np.meshgrid(u, v), axis=-1).reshape(-1, 2)
    with np.errstate(all="ignore"):
        try:
            ideal = m.undistort_pixels(grid)
            back = m.distort_pixels(ideal)
        except Exception:  # noqa: BLE001 - OpenCV refuses the coefficients: same message
            ideal = back = np.full_like(grid, np.nan)
    diag = float(np.hypot(m.width, m.height))
    miss = np.linalg.norm(back - grid, axis=1)
    shift = np.linalg.norm(ideal - grid, axis=1)
    ok = np.all(np.isfinite(miss)) and np.all(np.isfinite(shift))
    if ok:
        c = m.K[:2, 2]
        far = np.linalg.norm(grid - c, axis=1) > 0.25 * diag
        ratio = np.linalg.norm(ideal[far] - c, axis=1) / np.linalg.norm(grid[far] - c, axis=1)
        ok = bool(np.all(ratio < MAX_DISTORTION_SCALE) and np.all(ratio > 1 / MAX_DISTORTION_SCALE))
    if not ok or miss.max() > DISTORTION_ROUND_TRIP_PX or shift.max() > MAX_DISTORTION_SHIFT * diag:
        raise camera_file_error(
            m.source,
            "distortion_coefficients",
            m.dist.tolist(),
            "absurd for this image (not invertible over the frame)",
        )
