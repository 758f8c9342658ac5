"""From a frame's observation (pixels) to the estimator's input (plane millimetres).

Two maps, one interface:

- :class:`PixelScale`, the simple fallback: an orthographic camera, plane coordinates
  ``(u, -v) * pixel_size_mm``; with a lens (a camera that knows its distortion) the observations
  are undistorted first, the scale stays one number.
- :class:`PlaneMetric`: through a :class:`~rcmcal.vision.camera_model.CameraModel` with a plane
  pose: undistorted observations mapped through the plane's homography, so perspective (a tilted
  or off-axis view) and the lens are both modelled.

Both are right-handed in the plane and agree for a fronto-parallel camera without distortion.
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np

from rcmcal.errors import RcmcalError
from rcmcal.vision.camera import image_to_plane_mm, plane_mm_to_image
from rcmcal.vision.camera_model import CameraModel

#: Pixels along the needle between the two points that carry its direction into the plane.
_DIRECTION_STEP_PX = 256.0


class PlaneMap(Protocol):
    """What :mod:`rcmcal.vision.evaluate` needs from a camera."""

    kind: str  # "pixel_size" or "camera"
    pixel_size_mm: float  # nominal mm per pixel at the plane (for messages and warnings)
    lens: Any  # object with undistort_pixels, or None

    def to_plane_mm(self, ideal_px: np.ndarray) -> np.ndarray: ...

    def to_image_px(self, coords_mm: np.ndarray) -> np.ndarray: ...

    def mm_per_px(self, ideal_px: np.ndarray) -> float: ...

    def working_distance_mm(self) -> float | None: ...

    def at_depth(self, depth_mm: float) -> PlaneMap: ...


class PixelScale:
    """Orthographic fallback: ``(u, -v) * pixel_size_mm`` of (undistorted) pixels."""

    kind = "pixel_size"

    def __init__(self, pixel_size_mm: float, lens: Any = None) -> None:
        self.pixel_size_mm = float(pixel_size_mm)
        self.lens = lens if (lens is not None and lens.has_distortion) else None

    def to_plane_mm(self, ideal_px: np.ndarray) -> np.ndarray:
        return image_to_plane_mm(ideal_px, self.pixel_size_mm)

    def to_image_px(self, coords_mm: np.ndarray) -> np.ndarray:
        return plane_mm_to_image(coords_mm, self.pixel_size_mm)

    def mm_per_px(self, ideal_px: np.ndarray) -> float:
        return self.pixel_size_mm

    def working_distance_mm(self) -> float | None:
        return None  # an orthographic scale knows no distance

    def at_depth(self, depth_mm: float) -> PlaneMap:
        raise RcmcalError(
            "a depth correction needs the camera model (a camera file with a plane pose), "
            "not a pixel size"
        )


class PlaneMetric:
    """Through the camera model: undistort, then the plane homography into millimetres."""

    kind = "camera"

    def __init__(self, model: CameraModel, hub_diameter_mm: float | None = None) -> None:
        if not model.has_plane:
            raise RcmcalError(f"{model.source}: the camera model has no plane pose")
        self.model = model
        self.hub_diameter_mm = hub_diameter_mm
        self.lens = model
        self.pixel_size_mm = model.nominal_pixel_size_mm()

    def to_plane_mm(self, ideal_px: np.ndarray) -> np.ndarray:
        return self.model.ideal_to_plane_mm(ideal_px)

    def to_image_px(self, coords_mm: np.ndarray) -> np.ndarray:
        return self.model.plane_mm_to_image(coords_mm)

    def mm_per_px(self, ideal_px: np.ndarray) -> float:
        return self.model.pixel_size_at_mm(self.to_plane_mm(np.asarray(ideal_px)[None, :])[0])

    def working_distance_mm(self) -> float | None:
        return self.model.working_distance_mm()

    def at_depth(self, depth_mm: float) -> PlaneMap:
        """The map onto the plane ``depth_mm`` in front of the board (towards the camera)."""
        return PlaneMetric(self.model.with_plane_offset(depth_mm * 1e-3), self.hub_diameter_mm)


def shoulders_mm(plane_map: PlaneMap, observations: list) -> np.ndarray:
    """Shoulder points (N, 2, plane mm) of observations; through the thick-part model when the
    map is a :class:`PlaneMetric` that knows the hub's diameter."""
    hub = getattr(plane_map, "hub_diameter_mm", None)
    if hub is None:
        return plane_map.to_plane_mm(np.array([o.shoulder_px for o in observations]))
    from rcmcal.vision.thick_parts import shoulder_mm

    return np.array(
        [
            shoulder_mm(plane_map.model, o.face_px, o.axis_px, o.direction_px, 0.5 * hub)
            for o in observations
        ]
    )


def directions_mm(
    plane_map: PlaneMap, points_px: np.ndarray, directions_px: np.ndarray
) -> np.ndarray:
    """Unit plane directions (N, 2) of image lines through ``points_px`` along ``directions_px``.

    A homography maps lines to lines, so a second point on each line carries its direction.
    """
    p = np.asarray(points_px, float)
    q = p + _DIRECTION_STEP_PX * np.asarray(directions_px, float)
    d = plane_map.to_plane_mm(q) - plane_map.to_plane_mm(p)
    return d / np.linalg.norm(d, axis=1, keepdims=True)
