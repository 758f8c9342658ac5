"""Needle depth from its apparent diameter: is the needle in the calibrated plane?

A needle that lies ``dz`` off the plane the camera was calibrated on (towards the camera:
positive) looks larger by ``Z / (Z - dz)`` at working distance ``Z``, and so does every length
measured on it: 0.67 % per millimetre at 150 mm. Its apparent diameter against the known gauge
(23G: 0.642 mm) shows it. The diameter is read between the silhouette's steepest points
(:func:`rcmcal.vision.needle_strips.silhouette_width`), which blur does not move; through a camera
model the needle is a cylinder seen through the pinhole (:func:`pinhole_depth`: its angular
width gives its distance, for any tilt of the view). What biases it is the needle's shading
near its edges: on the renderer's looks at the paper's resolution (pinhole at 150 mm, +-2 mm
and in the plane) it reads 0.03-0.16 px wide on 40 px needles (0.1-0.6 mm of depth), and
0.04-0.18 px on 13-20 px ones; :data:`DIAMETER_BIAS_PX` bounds it. That is too much to correct
the scale with (0.02 mm on the RCM distance needs the depth to about 0.1 mm), so the depth is
reported (``needle_depth_mm`` with ``needle_depth_std_mm``: the spread over frames and the
bias bound) and warned about when it matters; the correction comes from a second camera.

A polished needle's silhouette can carry light rims (:mod:`rcmcal.vision.needle_rims`): its
width between the steepest points then reads the dark core, not the silhouette; or a light
stripe, the other camera's backlight mirrored, beside Fresnel ramps that move the steepest
points by a tenth of a pixel. Such a profile gets no depth: ``status`` "unknown", with the range
of depths between the narrower of the core's width and the half-level width, and the
silhouette's foot (where it leaves the background: wider than the silhouette by the blur)
(``range_mm``, its largest magnitude ``bound_mm``, which
:mod:`rcmcal.vision.measurement_budget` takes as a rectangular bound), and no depth or scale
warning is printed from it. Every other profile (a matte needle always) is "measured".
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from rcmcal.units import NEEDLE_DIAMETER_MM as UNITS_NEEDLE_DIAMETER_MM
from rcmcal.vision.needle_rims import STRIPE_FRACTION, is_specular

if TYPE_CHECKING:
    from rcmcal.vision.camera_model import CameraModel
    from rcmcal.vision.observation import FrameObservation
    from rcmcal.vision.plane_map import PlaneMap

#: Outer diameter of the paper's 23G cannula, millimetres (nominal 23G: 0.642 mm): the one
#: needle default of ``mount``, ``simulate`` and ``evaluate``, kept in :mod:`rcmcal.units`.
NEEDLE_DIAMETER_MM = UNITS_NEEDLE_DIAMETER_MM
#: Without a working distance (pixel size only): warn when the apparent diameter differs from
#: the gauge by more than this fraction.
WARN_SCALE = 0.12
#: Warn when the needle lies farther than this off the calibrated plane (mm) ...
WARN_DEPTH_MM = 1.0
#: ... or farther than this many of its standard deviations.
WARN_SIGMAS = 3.0
#: Bound of the diameter's model bias, px (the largest measured on the renderer's looks,
#: always wide: shading within a blur width of the edge); one sigma of the reported depth.
DIAMETER_BIAS_PX = 0.2


@dataclass(frozen=True)
class NeedleDepth:
    """Apparent needle diameter (mm, in the plane), its ratio to the gauge, the depth (mm).

    ``depth_std_mm``: one sigma of ``depth_mm``, the spread over frames and
    :data:`DIAMETER_BIAS_PX` together; ``depth_mm`` needs the working distance (a camera
    model), else both are None.
    """

    measured_diameter_mm: float | None
    diameter_mm: float
    scale: float | None  # lengths read this many times too long (pixel size: measured / nominal)
    depth_mm: float | None  # off the plane towards the camera
    depth_std_mm: float | None = None
    rim_px: float | None = None  # light rims inside the silhouette, px per side (median)
    stripe_frac: float | None = None  # the interior's lit part (median; needle_rims)
    range_mm: tuple[float, float] | None = None  # a specular profile's depth range

    @property
    def status(self) -> str:
        """ "measured" (a depth with its sigma), "unknown" (a specular profile: only
        :attr:`range_mm`), or "none" (no working distance, or no usable frame)."""
        if self.range_mm is not None:
            return "unknown"
        return "measured" if self.depth_mm is not None else "none"

    def as_dict(self) -> dict:
        """The JSON ``needle_depth`` entry: what the single camera knows of the depth (mm)."""
        out: dict = {"status": self.status, "rim_px": self.rim_px, "stripe": self.stripe_frac}
        if self.status == "measured":
            out.update(depth_mm=self.depth_mm, std_mm=self.depth_std_mm)
        elif self.status == "unknown":
            lo, hi = self.range_mm
            out.update(
                reason=f"specular profile: {self._sign()} inside the silhouette",
                range_mm=[lo, hi],
                bound_mm=max(abs(lo), abs(hi)),
            )
        return out

    def _sign(self) -> str:
        """What marked the profile specular, in words."""
        if self.rim_px is not None and self.rim_px > 0 and not self._striped():
            return f"light rims {self.rim_px:.1f} px wide"
        return f"a mirrored light stripe over {100 * (self.stripe_frac or 0):.0f} % of its width"

    def _striped(self) -> bool:
        return self.stripe_frac is not None and self.stripe_frac > STRIPE_FRACTION

    def significant(self) -> bool:
        """The depth (or, without one, the scale) is far enough off to warn about."""
        if self.status == "unknown":
            return False
        if self.scale is None:
            return False
        if self.depth_mm is None:
            return abs(self.scale - 1.0) > WARN_SCALE
        far = abs(self.depth_mm) > WARN_DEPTH_MM
        std = self.depth_std_mm
        return far or (std is not None and std > 0 and abs(self.depth_mm) > WARN_SIGMAS * std)

    def warnings(self, shoulder_to_rcm_mm: float) -> list[str]:
        if self.status == "unknown":
            lo, hi = self.range_mm
            return [
                f"the needle's depth off the calibrated plane is unknown: its silhouette shows "
                f"{self._sign()} (polished metal mirroring the surround), "
                f"so its width cannot be read; from this camera alone the depth lies anywhere "
                f"in {lo:+.1f} .. {hi:+.1f} mm; measure it through the other plane's camera "
                "(evaluate --side), or put the board in the needle's plane"
            ]
        if self.measured_diameter_mm is None or self.scale is None or not self.significant():
            return []
        # lengths come out `scale` times too long: the RCM distance (length - shoulder-to-RCM)
        # by -(scale - 1) * shoulder-to-RCM
        cost_mm = -(self.scale - 1.0) * abs(shoulder_to_rcm_mm)
        seen = (
            f"the needle appears {self.measured_diameter_mm:.4f} mm wide, not "
            f"{self.diameter_mm:g} mm"
        )
        if self.depth_mm is None:
            return [
                f"{seen}: it lies off the plane of the pixel size, which scales lengths by "
                f"{100 * (self.scale - 1):+.1f} % (about {cost_mm:+.2f} mm on the RCM distance); "
                "calibrate with the board in the needle's plane, or check the needle diameter"
            ]
        return [
            f"{seen}: it lies {self.depth_mm:+.1f} +- {self.depth_std_mm:.1f} mm off the "
            f"calibrated plane (towards the camera: +), which scales lengths by "
            f"{100 * (self.scale - 1):+.2f} % (about {cost_mm:+.2f} mm on the RCM distance); "
            "put the board in the needle's plane for the camera's first image, or measure the "
            "depth through the other plane's camera (or check the needle diameter)"
        ]


def _ray(K_inv: np.ndarray, px: np.ndarray) -> np.ndarray:
    """Unit ray (camera frame) through the ideal pixel ``px``."""
    v = K_inv @ np.array([px[0], px[1], 1.0])
    return v / np.linalg.norm(v)


def pinhole_depth(
    model: CameraModel, mid_px: np.ndarray, dir_px: np.ndarray, width_px: float, radius_mm: float
) -> tuple[float, float]:
    """(depth off the plane towards the camera, mm; the length scale there) of a cylinder of
    ``radius_mm`` whose center line passes the ideal pixel ``mid_px`` along ``dir_px``, seen
    ``width_px`` wide across it.

    Its silhouette's edges are the image lines of the two planes through the camera centre
    tangent to it (both hold the axis' direction), which meet at the angle ``2 asin(r / D)``,
    ``D`` from the centre to the axis, whatever the view's tilt. The ray through ``mid_px``
    meets the axis at ``s`` (the axis is parallel to the plane, so along the center line's
    back-projection on it), and the plane at ``L``: the depth is ``(L - s) |n . ray|`` and
    lengths read ``L / s`` times too long.
    """
    K_inv = np.linalg.inv(model.K)
    mid = np.asarray(mid_px, float)
    d = np.asarray(dir_px, float) / np.linalg.norm(dir_px)
    R = _rotation(model.plane_rvec)
    normal, point = R[:, 2], 1e3 * np.asarray(model.plane_tvec, float)
    ray, ahead = _ray(K_inv, mid), _ray(K_inv, mid + 10.0 * d)
    on_plane = (normal @ point) / (normal @ ray)
    axis = ahead * (normal @ point) / (normal @ ahead) - on_plane * ray
    axis /= np.linalg.norm(axis)
    across = np.array([-d[1], d[0]])
    tangents = []
    for side in (-0.5, 0.5):  # the plane through each edge and the axis' direction
        n = np.cross(_ray(K_inv, mid + side * width_px * across), axis)
        tangents.append(n / np.linalg.norm(n))
    full = math.asin(min(float(np.linalg.norm(np.cross(*tangents))), 1.0))
    dist = radius_mm / math.sin(max(0.5 * full, 1e-12))  # camera centre to the axis
    along = dist / math.sqrt(max(1.0 - float(ray @ axis) ** 2, 1e-12))
    return float((on_plane - along) * abs(normal @ ray)), float(on_plane / along)


def _rotation(rvec: np.ndarray) -> np.ndarray:
    """The rotation matrix of a Rodrigues vector."""
    import cv2

    return cv2.Rodrigues(np.asarray(rvec, float).reshape(3, 1))[0]


def needle_depth(
    observations: Sequence[FrameObservation], plane_map: PlaneMap, diameter_mm: float
) -> NeedleDepth:
    """The depth estimate from the used frames' diameters (``plane_map``: pixels -> plane mm)
    and the gauge's ``diameter_mm``: through the pinhole of a camera model, else (pixel size
    only) just the apparent diameter against the gauge."""
    frames = [o for o in observations if o.tip_px is not None and np.isfinite(o.diameter_px)]
    if not frames or not (diameter_mm > 0):
        return NeedleDepth(None, diameter_mm, None, None)
    mids = [0.5 * (np.asarray(o.shoulder_px) + np.asarray(o.tip_px)) for o in frames]
    mm_px = np.array([plane_map.mm_per_px(m) for m in mids])
    measured = float(np.median(np.array([o.diameter_px for o in frames]) * mm_px))
    rims = np.array([o.rim_px for o in frames], float)
    blurs = np.array([o.blur_px for o in frames], float)
    rim, stripe = _median_of(rims), _median_of([o.stripe_frac for o in frames])
    specular = (rim is not None or stripe is not None) and is_specular(
        np.nan if rim is None else rim,
        float(np.nanmedian(blurs)),
        np.nan if stripe is None else stripe,
    )
    marks = {"rim_px": rim, "stripe_frac": stripe}
    model = getattr(plane_map, "model", None)
    if model is None or plane_map.working_distance_mm() is None:
        if specular:  # no depth without a working distance; no scale from this width either
            return NeedleDepth(None, diameter_mm, None, None, **marks)
        return NeedleDepth(measured, diameter_mm, measured / diameter_mm, None, **marks)
    if specular:
        foot = 2.0 * float(np.nanmedian([o.foot_px for o in frames]))
        ends = [
            float(
                np.median(
                    [
                        pinhole_depth(model, m, o.direction_px, width(o), 0.5 * diameter_mm)[0]
                        for m, o in zip(mids, frames)
                    ]
                )
            )
            for width in (
                lambda o: min(o.diameter_px, o.width_px),
                lambda o: o.diameter_px + foot,
            )
        ]
        return NeedleDepth(
            measured, diameter_mm, None, None, **marks, range_mm=(min(ends), max(ends))
        )
    per_frame = np.array(
        [
            [
                pinhole_depth(model, m, o.direction_px, o.diameter_px + bias, 0.5 * diameter_mm)
                for m, o in zip(mids, frames)
            ]
            for bias in (0.0, DIAMETER_BIAS_PX)
        ]
    )  # (bias, frame, (depth, scale))
    depths, scales = per_frame[0, :, 0], per_frame[0, :, 1]
    depth = float(np.median(depths))
    spread = float(np.std(depths, ddof=1)) if depths.size > 1 else 0.0
    sem = 1.2533 * spread / math.sqrt(depths.size)  # the median's standard error
    bias = float(np.median(np.abs(per_frame[1, :, 0] - depths)))
    return NeedleDepth(
        measured, diameter_mm, float(np.median(scales)), depth, math.hypot(sem, bias), **marks
    )


def _median_of(values) -> float | None:
    """The median of the finite ``values``; None when there is none."""
    v = np.asarray(list(values), float)
    v = v[np.isfinite(v)]
    return float(np.median(v)) if v.size else None
