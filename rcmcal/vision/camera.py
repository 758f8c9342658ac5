"""Pinhole cameras with OpenCV's conventions, and the simulated rig (files: :mod:`.camera_files`).

Conventions (OpenCV): pixel (u, v) with u to the right and v downwards, the centre of the
top-left pixel at (0, 0); camera frame x right, y down, z forward (viewing direction);
``x_cam = R @ X_world + t``; intrinsics ``K = [[fx, 0, cx], [0, fy, cy], [0, 0, 1]]``;
distortion ``(k1, k2, p1, p2[, k3[, k4, k5, k6]])``. Lengths in metres inside the code.

A plane (:class:`rcmcal.geometry.plane.Plane`) is ``(origin P, in-plane basis e1, e2)`` with
unit normal ``n = e1 x e2`` (world frame). Plane coordinates of a world point X are ``((X - P) . e1, (X - P) . e2)``.
The simulated camera of a plane sits on its +n side looking along -n, with image u along e1
and image v along -e2, so plane coordinates are proportional to ``(u - cx, -(v - cy))``:
right-handed, as :mod:`rcmcal.geometry.estimate` expects.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from rcmcal.documents import quote
from rcmcal.errors import RcmcalError
from rcmcal.geometry.plane import Plane

#: Format version of camera YAML files written by rcmcal.
CAMERA_FORMAT_VERSION = 1
#: The paper's camera (Basler acA4024-29u): image size in pixels.
PAPER_WIDTH_PX = 4024
PAPER_HEIGHT_PX = 3036
#: The paper's pixel size at the working plane (XZ camera), metres per pixel.
PAPER_PIXEL_SIZE_M = 0.016e-3
#: Default working distance of the simulated camera from its plane, metres.
DEFAULT_WORKING_DISTANCE_M = 0.15


class CameraModelError(RcmcalError):
    """A camera file or camera parameters (intrinsics, distortion, pose) cannot be used."""


def camera_file_error(source: str, key: str, value: object, why: str) -> CameraModelError:
    """The one-line error naming a camera file's ``source``, ``key`` and (shortened) ``value``
    (a ``source`` that is no file, "the calibration", is named as it is)."""
    where = source if source.startswith("the ") else f"camera file {source}"
    return CameraModelError(f"{where}: {key} = {quote(value)}: {why}")


@dataclass(frozen=True)
class Camera:
    """A pinhole camera with OpenCV's conventions.

    Attributes:
        width, height: image size in pixels.
        K: (3, 3) intrinsic matrix.
        dist: distortion coefficients (OpenCV order), zeros for none.
        R: (3, 3) rotation world -> camera.
        t: (3,) translation world -> camera, metres.
        pixel_size_m: metres per pixel at the measurement plane, when known.
    """

    width: int
    height: int
    K: np.ndarray
    dist: np.ndarray = field(default_factory=lambda: np.zeros(5))
    R: np.ndarray = field(default_factory=lambda: np.eye(3))
    t: np.ndarray = field(default_factory=lambda: np.zeros(3))
    pixel_size_m: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "K", np.asarray(self.K, float).reshape(3, 3))
        object.__setattr__(self, "dist", np.asarray(self.dist, float).ravel())
        object.__setattr__(self, "R", np.asarray(self.R, float).reshape(3, 3))
        object.__setattr__(self, "t", np.asarray(self.t, float).ravel())
        validate_camera(self)

    @property
    def size(self) -> tuple[int, int]:
        """(width, height), OpenCV's size order."""
        return (self.width, self.height)

    @property
    def has_distortion(self) -> bool:
        return bool(np.any(self.dist != 0.0))

    @property
    def center_world(self) -> np.ndarray:
        """Camera centre in world coordinates."""
        return -self.R.T @ self.t

    def project(self, points: np.ndarray, distort: bool = True) -> np.ndarray:
        """Pixel coordinates (N, 2) of world points (N, 3)."""
        x = np.atleast_2d(np.asarray(points, float)) @ self.R.T + self.t[None, :]
        if np.any(x[:, 2] <= 0):
            raise CameraModelError("a point lies behind the camera")
        xn = x[:, 0] / x[:, 2]
        yn = x[:, 1] / x[:, 2]
        if distort and self.has_distortion:
            xn, yn = distort_normalized(xn, yn, self.dist)
        fx, fy, cx, cy = self.K[0, 0], self.K[1, 1], self.K[0, 2], self.K[1, 2]
        skew = self.K[0, 1]
        return np.stack([fx * xn + skew * yn + cx, fy * yn + cy], axis=1)

    def undistort_pixels(self, pixels: np.ndarray) -> np.ndarray:
        """Ideal (distortion-free) pixel coordinates of measured pixels, same K."""
        pts = np.asarray(pixels, float).reshape(-1, 1, 2)
        if not self.has_distortion or len(pts) == 0:
            return pts.reshape(-1, 2).copy()

        return undistort_points(pts, self.K, self.dist, P=self.K)

    def plane_homography(self, plane: Plane) -> np.ndarray:
        """3x3 homography from plane coordinates (m) to ideal pixels (no distortion)."""
        cols = np.stack([self.R @ plane.e1, self.R @ plane.e2, self.R @ plane.origin + self.t], 1)
        return self.K @ cols

    def pixel_size_at(
        self, plane: Plane, coords: Sequence[float] | np.ndarray = (0.0, 0.0)
    ) -> float:
        """Metres per pixel at plane coordinates ``coords`` (square root of the area ratio)."""
        H = self.plane_homography(plane)
        a, b = float(coords[0]), float(coords[1])
        p = H @ np.array([a, b, 1.0])
        w = p[2]
        jac = (H[:2, :2] * w - np.outer(p[:2], H[2, :2])) / w**2
        return float(1.0 / np.sqrt(abs(np.linalg.det(jac))))

    def with_pixel_size(self, pixel_size_m: float | None) -> Camera:
        return replace(self, pixel_size_m=pixel_size_m)

    # ---- YAML -------------------------------------------------------------------------------

    def to_dict(self) -> dict:
        doc: dict = {
            "format_version": CAMERA_FORMAT_VERSION,
            "image_width": int(self.width),
            "image_height": int(self.height),
            "camera_matrix": self.K.tolist(),
            "dist_coeffs": self.dist.tolist(),
            "rotation": self.R.tolist(),
            "translation_m": self.t.tolist(),
        }
        if self.pixel_size_m is not None:
            doc["pixel_size_mm"] = float(self.pixel_size_m * 1e3)
        return doc


def validate_camera(camera: Camera) -> None:
    """Raise :class:`CameraModelError` unless the camera parameters are usable."""
    if camera.width <= 0 or camera.height <= 0:
        raise CameraModelError(f"image size must be positive, got {camera.width}x{camera.height}")
    K = camera.K
    if not np.all(np.isfinite(K)) or K[0, 0] <= 0 or K[1, 1] <= 0:
        raise CameraModelError("camera_matrix must be finite with positive focal lengths")
    if abs(K[1, 0]) > 1e-12 or abs(K[2, 0]) > 1e-12 or abs(K[2, 1]) > 1e-12 or K[2, 2] != 1.0:
        raise CameraModelError("camera_matrix must be upper triangular with K[2][2] = 1")
    if camera.dist.size not in (4, 5, 8, 12, 14):
        raise CameraModelError(
            f"dist_coeffs must have 4, 5, 8, 12 or 14 values, got {camera.dist.size}"
        )
    if not np.all(np.isfinite(camera.dist)):
        raise CameraModelError("dist_coeffs must be finite")
    R = camera.R
    if not np.allclose(R @ R.T, np.eye(3), atol=1e-6) or np.linalg.det(R) < 0:
        raise CameraModelError("rotation must be a proper rotation matrix")
    if camera.t.shape != (3,) or not np.all(np.isfinite(camera.t)):
        raise CameraModelError("translation_m must have 3 finite values")
    if camera.pixel_size_m is not None and not (camera.pixel_size_m > 0):
        raise CameraModelError("pixel_size_mm must be positive")


def distort_normalized(x: np.ndarray, y: np.ndarray, dist: np.ndarray) -> tuple:
    """Apply OpenCV's radial-tangential (rational) distortion to normalized coordinates."""
    d = np.zeros(8)
    d[: min(8, dist.size)] = dist[:8]
    k1, k2, p1, p2, k3, k4, k5, k6 = d
    r2 = x * x + y * y
    radial = (1 + k1 * r2 + k2 * r2**2 + k3 * r2**3) / (1 + k4 * r2 + k5 * r2**2 + k6 * r2**3)
    xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
    yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
    return xd, yd


def undistort_points(
    points: np.ndarray, K: np.ndarray, dist: np.ndarray, P: np.ndarray | None = None
) -> np.ndarray:
    """Ideal coordinates (N, 2) of distorted pixels, iterated to convergence.

    With ``P`` the result is in pixels of camera matrix ``P``; without, normalized coordinates.
    """
    import cv2

    pts = np.ascontiguousarray(np.asarray(points, np.float64).reshape(-1, 1, 2))
    crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 40, 1e-10)
    try:
        out = cv2.undistortPoints(pts, K, dist, R=None, P=P, criteria=crit)
    except (TypeError, cv2.error):  # OpenCV 4: the iterating variant has its own name
        out = cv2.undistortPointsIter(pts, K, dist, None, P, crit)
    return np.asarray(out).reshape(-1, 2)


def plane_camera(
    plane: Plane,
    pixel_size_m: float = PAPER_PIXEL_SIZE_M,
    width: int = PAPER_WIDTH_PX,
    height: int = PAPER_HEIGHT_PX,
    working_distance_m: float = DEFAULT_WORKING_DISTANCE_M,
    center: tuple[float, float] = (0.0, 0.0),
    tilt_deg: tuple[float, float] = (0.0, 0.0),
    dist: np.ndarray | None = None,
) -> Camera:
    """The simulated (pinhole) camera of a working plane.

    Untilted, it looks along ``-normal`` from ``working_distance_m`` on the plane's +normal
    side, with image u along e1 and v along -e2, and a focal length giving ``pixel_size_m`` at
    the plane. The plane point ``center`` (plane coordinates, m) maps to the principal point,
    the image centre ``((width - 1) / 2, (height - 1) / 2)``.

    Args:
        tilt_deg: the camera orbits ``center`` by these angles about its own x and y axes
            (degrees), still at ``working_distance_m`` and looking at it: a perspective view.
        dist: lens distortion (OpenCV order ``k1, k2, p1, p2[, k3]``); none by default.
    """
    if not (pixel_size_m > 0 and working_distance_m > 0):
        raise CameraModelError("pixel size and working distance must be positive")
    n = plane.normal
    rot = np.stack([plane.e1, -plane.e2, -n])  # rows: camera x, y, z in world
    ax, ay = np.deg2rad(np.asarray(tilt_deg, float))
    rx = np.array([[1, 0, 0], [0, np.cos(ax), -np.sin(ax)], [0, np.sin(ax), np.cos(ax)]])
    ry = np.array([[np.cos(ay), 0, np.sin(ay)], [0, 1, 0], [-np.sin(ay), 0, np.cos(ay)]])
    rot = rx @ ry @ rot
    c_world = plane.to_world(np.asarray(center, float))[0] - working_distance_m * rot[2]
    f = working_distance_m / pixel_size_m
    K = np.array([[f, 0.0, (width - 1) / 2.0], [0.0, f, (height - 1) / 2.0], [0.0, 0.0, 1.0]])
    return Camera(
        width=int(width),
        height=int(height),
        K=K,
        dist=np.zeros(5) if dist is None else np.asarray(dist, float),
        R=rot,
        t=-rot @ c_world,
        pixel_size_m=pixel_size_m,
    )


def radial_k1_for_corner_shift(camera: Camera, fraction: float) -> float:
    """k1 that moves the image corner radially by ``fraction`` of its distance from the centre."""
    corner = np.array([camera.width - 1.0, camera.height - 1.0]) - camera.K[:2, 2]
    r2 = float(np.sum((corner / np.diag(camera.K)[:2]) ** 2))
    return fraction / r2


def plane_to_pixels(camera: Camera, plane: Plane, coords: np.ndarray) -> np.ndarray:
    """Ideal pixel coordinates (N, 2) of plane coordinates (N, 2), metres."""
    c = np.atleast_2d(np.asarray(coords, float))
    h = camera.plane_homography(plane) @ np.vstack([c.T, np.ones(len(c))])
    return (h[:2] / h[2]).T


def image_to_plane_mm(pixels: np.ndarray, pixel_size_mm: float) -> np.ndarray:
    """Right-handed plane coordinates (mm) of pixels for a fronto-parallel camera: (u, -v) * s."""
    p = np.atleast_2d(np.asarray(pixels, float))
    return np.stack([p[:, 0], -p[:, 1]], axis=1) * pixel_size_mm


def plane_mm_to_image(coords_mm: np.ndarray, pixel_size_mm: float) -> np.ndarray:
    """Inverse of :func:`image_to_plane_mm`."""
    c = np.atleast_2d(np.asarray(coords_mm, float)) / pixel_size_mm
    return np.stack([c[:, 0], -c[:, 1]], axis=1)
