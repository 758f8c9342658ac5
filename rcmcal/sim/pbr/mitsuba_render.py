"""Mitsuba 3 renders (``scalar_rgb``, CPU) of a :class:`~rcmcal.sim.pbr.rig.RigScene`.

The world holds, at once: the needle (a cylinder of the gauge's diameter with a hemispherical
tip; chrome, Mitsuba's measured ``Cr`` conductor, or matte grey), the hub (a rough blue plastic
cylinder with a flat front face at the shoulder), each camera's backlight (an emitting
rectangle 15 mm behind the needle, facing that camera) and a room-like surround (a constant
environment at :data:`ROOM` of the backlight's radiance). Polished metal mirrors the bright
surround at grazing angles (light rims along the silhouette) and the other camera's backlight
(a bright stripe inside it).

A frame is rendered through the pinhole with a box pixel filter (the sensor's pixel area), then
blurred by the optics (:data:`OPTICS_BLUR_PX`), then distorted by warping with OpenCV's remap
when the camera has a lens (each output pixel samples the pinhole render at its undistorted
position, so the pinhole window is rendered large enough to hold them), then given read and
shot noise and quantised to 8-bit grey (backlight: :data:`BACKLIGHT_DN`). ``mitsuba`` is
imported here only (``pip install 'rcmcal[pbr]'``).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from rcmcal.sim.pbr.rig import RigScene
    from rcmcal.vision.camera import Camera

#: The surround's radiance, a fraction of the backlight's.
ROOM = 0.7
#: The backlight's level in the 8-bit frames, DN.
BACKLIGHT_DN = 240.0
#: Optical blur (Gaussian sigma) applied to the pinhole render, pixels.
OPTICS_BLUR_PX = 0.6
#: Read noise (DN) and shot-noise gain (DN per electron) of the simulated sensor.
READ_NOISE_DN = 1.0
GAIN_DN = 0.03
#: Traced pixels around the box of the needle and hub (the optics' blur is well inside it).
CROP_MARGIN_PX = 12
#: Distance of each backlight behind the needle and its half-size, metres: a panel that fills
#: about 80 degrees about the view's axis behind the needle (what polished metal mirrors at
#: grazing angles: the light rims, about a quarter of the radius wide).
BACKLIGHT_BEHIND_M = 0.015
BACKLIGHT_HALF_M = 0.1


def _mitsuba():
    try:
        import mitsuba as mi
    except ImportError as exc:  # a test tool's extra
        raise ImportError(
            "the physically based renders need mitsuba: pip install 'rcmcal[pbr]'"
        ) from exc
    if mi.variant() != "scalar_rgb":
        mi.set_variant("scalar_rgb")
    return mi


def _frame_of(mi, origin: np.ndarray, axis: np.ndarray):
    """A transform whose local +z is ``axis`` at ``origin``."""
    up = np.array([0.0, 0.0, 1.0]) if abs(axis[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    return mi.ScalarTransform4f().look_at(
        origin=origin.tolist(), target=(origin + axis).tolist(), up=up.tolist()
    )


def _needle_bsdf(polished: bool) -> dict:
    if polished:
        return {"type": "conductor", "material": "Cr"}
    return {"type": "diffuse", "reflectance": {"type": "rgb", "value": 0.25}}


def _backlight(mi, centre: np.ndarray, facing: np.ndarray, half_m: float) -> dict:
    to_world = _frame_of(mi, centre, facing) @ mi.ScalarTransform4f().scale([half_m, half_m, 1.0])
    return {
        "type": "rectangle",
        "to_world": to_world,
        "emitter": {"type": "area", "radiance": {"type": "rgb", "value": 1.0}},
    }


def scene_dict(rig: RigScene, i: int) -> dict:
    """The world of frame ``i`` (without a sensor): needle, hub, both backlights, the room."""
    mi = _mitsuba()
    s, d = rig.needle(i)
    r = 0.5e-3 * rig.diameter_mm
    tip = s + 1e-3 * rig.needle_length_mm * d
    hub_r = 0.5e-3 * rig.hub_diameter_mm
    back = s - 1e-3 * rig.hub_length_mm * d
    hub_bsdf = {
        "type": "roughplastic",
        "diffuse_reflectance": {"type": "rgb", "value": [0.15, 0.25, 0.55]},
        "alpha": 0.2,
    }
    face = _frame_of(mi, s, d) @ mi.ScalarTransform4f().scale([hub_r, hub_r, 1.0])
    back_face = _frame_of(mi, back, -d) @ mi.ScalarTransform4f().scale([hub_r, hub_r, 1.0])
    half, behind = BACKLIGHT_HALF_M, BACKLIGHT_BEHIND_M
    return {
        "type": "scene",
        "integrator": {"type": "path", "max_depth": 6},
        "room": {"type": "constant", "radiance": {"type": "rgb", "value": ROOM}},
        "needle": {
            "type": "cylinder",
            "p0": (s - 0.5 * 1e-3 * rig.hub_length_mm * d).tolist(),
            "p1": (tip - r * d).tolist(),
            "radius": r,
            "bsdf": _needle_bsdf(rig.polished),
        },
        "tip": {
            "type": "sphere",
            "center": (tip - r * d).tolist(),
            "radius": r,
            "bsdf": _needle_bsdf(rig.polished),
        },
        "hub": {
            "type": "cylinder",
            "p0": back.tolist(),
            "p1": s.tolist(),
            "radius": hub_r,
            "bsdf": hub_bsdf,
        },
        "hub_face": {"type": "disk", "to_world": face, "bsdf": hub_bsdf},
        "hub_back": {"type": "disk", "to_world": back_face, "bsdf": hub_bsdf},
        "backlight_A": _backlight(mi, np.array([0.0, 0.0, -behind]), np.array([0, 0, 1.0]), half),
        "backlight_B": _backlight(mi, np.array([0.0, -behind, 0.0]), np.array([0, 1.0, 0]), half),
    }


def _sensor(
    mi, camera: Camera, width: int, height: int, K: np.ndarray, spp: int, crop: tuple
) -> dict:
    """A Mitsuba perspective sensor for the pinhole ``K`` (pixels, OpenCV's convention) with
    ``camera``'s pose, rendering only ``crop`` (x0, y0, w, h) of its film: Mitsuba's principal
    point offset is in film widths, opposite in sign."""
    c = camera.center_world
    to_world = mi.ScalarTransform4f().look_at(
        origin=c.tolist(), target=(c + camera.R[2]).tolist(), up=(-camera.R[1]).tolist()
    )
    fov = math.degrees(2.0 * math.atan(width / (2.0 * K[0, 0])))
    return {
        "type": "perspective",
        "fov": fov,
        "fov_axis": "x",
        "principal_point_offset_x": -(K[0, 2] - 0.5 * (width - 1)) / width,
        "principal_point_offset_y": -(K[1, 2] - 0.5 * (height - 1)) / height,
        "to_world": to_world,
        "near_clip": 1e-3,
        "far_clip": 10.0,
        "film": {
            "type": "hdrfilm",
            "width": width,
            "height": height,
            "crop_offset_x": crop[0],
            "crop_offset_y": crop[1],
            "crop_width": crop[2],
            "crop_height": crop[3],
            "rfilter": {"type": "box"},
            "pixel_format": "rgb",
        },
        "sampler": {"type": "stratified", "sample_count": spp},
    }


def _pinhole_window(camera: Camera) -> tuple[np.ndarray, int, int, np.ndarray]:
    """The pinhole render that a distorted ``camera``'s frame is warped from: (its K, width,
    height, the (H, W, 2) map of each output pixel's position in it)."""
    import cv2

    h, w = camera.height, camera.width
    v, u = np.mgrid[0:h, 0:w].astype(np.float64)
    pts = np.stack([u.ravel(), v.ravel()], axis=1).reshape(-1, 1, 2)
    ideal = cv2.undistortPoints(pts, camera.K, camera.dist, P=camera.K).reshape(h, w, 2)
    lo = np.floor(ideal.reshape(-1, 2).min(axis=0)) - 2
    hi = np.ceil(ideal.reshape(-1, 2).max(axis=0)) + 2
    K = camera.K.copy()
    K[0, 2] -= lo[0]
    K[1, 2] -= lo[1]
    return K, int(hi[0] - lo[0]) + 1, int(hi[1] - lo[1]) + 1, (ideal - lo).astype(np.float32)


def render_linear(rig: RigScene, name: str, i: int, spp: int = 16) -> np.ndarray:
    """Camera ``name``'s frame ``i``: linear grey radiance, the backlight at 1, (H, W) float."""
    import cv2

    mi = _mitsuba()
    camera = rig.camera(name)
    if camera.has_distortion:
        K, w, h, warp = _pinhole_window(camera)
    else:
        K, w, h, warp = camera.K, camera.width, camera.height, None
    # only the needle's and hub's box is traced: around it every pixel sees the backlight
    # alone, whose radiance is exactly 1
    uv = (rig.extent_world() @ camera.R.T + camera.t) @ K.T
    uv = uv[:, :2] / uv[:, 2:]
    x0, y0 = np.clip(np.floor(uv.min(axis=0)).astype(int) - CROP_MARGIN_PX, 0, None)
    x1, y1 = np.minimum(np.ceil(uv.max(axis=0)).astype(int) + CROP_MARGIN_PX, [w, h])
    world = scene_dict(rig, i)
    world["sensor"] = _sensor(
        mi, camera, w, h, K, spp, (int(x0), int(y0), int(x1 - x0), int(y1 - y0))
    )
    rgb = np.array(mi.render(mi.load_dict(world), seed=i), dtype=np.float32)
    grey = np.ones((h, w), np.float32)
    grey[y0:y1, x0:x1] = rgb[..., 0] * 0.299 + rgb[..., 1] * 0.587 + rgb[..., 2] * 0.114
    grey = cv2.GaussianBlur(grey, (0, 0), OPTICS_BLUR_PX, borderType=cv2.BORDER_REPLICATE)
    if warp is not None:
        grey = cv2.remap(
            grey, warp[..., 0], warp[..., 1], cv2.INTER_CUBIC, borderMode=cv2.BORDER_REPLICATE
        )
    return grey


def expose(linear: np.ndarray, seed: int, noise: bool = True) -> np.ndarray:
    """8-bit grey frame of a linear render: scaled (backlight :data:`BACKLIGHT_DN`), with read
    and shot noise from ``seed`` (deterministic), quantised."""
    dn = np.asarray(linear, np.float64) * BACKLIGHT_DN
    if noise:
        rng = np.random.default_rng(seed)
        sigma = np.sqrt(READ_NOISE_DN**2 + GAIN_DN * np.clip(dn, 0, None))
        dn = dn + sigma * rng.standard_normal(dn.shape)
    return np.clip(np.round(dn), 0, 255).astype(np.uint8)
