"""The uncertainty budget of a camera measurement of the RCM (``uncertainty`` of ``evaluate``).

Components (each one standard uncertainty of the RCM-to-tip distance, mm, and of the
deviation, degrees; combined in :mod:`rcmcal.uncertainty.budget`, ``U = 2 u``):

- ``line_fit``: the bootstrap over frames (``rcm_to_tip_std_mm``, ``deviation_std_deg``):
  segmentation noise and everything else that differs from frame to frame;
- ``segmentation``: a shoulder bias common to all frames, which no bootstrap sees
  (:data:`SHOULDER_BIAS_PX` px, type B);
- ``camera_intrinsics`` (a camera file with a plane pose and ``intrinsics_std``): the sigmas of
  ``fx fy cx cy`` propagated **linearised** (central differences, one sigma each) through the
  plane mapping and the estimator, the plane pose held as the file gives it. Holding the pose
  fixed does not let the board's own scale absorb a focal error, so for lengths in the board's
  plane this errs on the large side; the distortion coefficients' sigmas are not propagated
  (they act through the undistortion of the raw pixels, which happened before);
- ``needle_depth``: the needle off the plane the scale holds for scales every length by
  ``dz / Z``: with a depth correction through the other camera, its ``std_mm / Z``; through a
  camera model without one, the measured depth and its sigma (``sqrt(dz^2 + s^2) / Z``,
  uncorrected); an unknown depth (a specular profile) with its stated bound ``bound_mm``,
  taken as rectangular (``bound / sqrt(3) / Z``); with a pixel size only, none (a pixel size holds at the needle's plane by
  definition: its depth is part of the pixel size's own sigma) unless the apparent diameter
  is off by more than :data:`~rcmcal.vision.needle_depth.WARN_SCALE`: then the bound
  ``|scale - 1|`` plus :data:`~rcmcal.vision.needle_depth.DIAMETER_BIAS_PX` over the width in
  px, taken as rectangular (``bound / sqrt(3)``);
- ``pixel_size`` (a pixel size given by hand): its relative sigma,
  :data:`~rcmcal.uncertainty.budget.DEFAULT_PIXEL_SIZE_REL_STD` (0.5 %) unless stated; a
  camera driver's own pixel size (the simulator's, exact) has none.

A uniform scale error changes no angle, so the two scale components carry 0 degrees.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence

import numpy as np

from rcmcal.geometry.estimate import EstimationError, RcmEstimate, estimate_rcm
from rcmcal.uncertainty.budget import (
    WEAK_FOCAL_REL_STD,
    Budget,
    Component,
)
from rcmcal.uncertainty.propagate import linearised, rectangular, root_sum_square, scale_mm
from rcmcal.vision.needle_depth import DIAMETER_BIAS_PX, NeedleDepth
from rcmcal.vision.observation import FrameObservation
from rcmcal.vision.plane_map import PlaneMap, PlaneMetric, directions_mm, shoulders_mm

#: One sigma of a shoulder-point bias common to all frames (px; type B, see the benchmark
#: ``benchmarks/uncertainty_coverage.py`` for the coverage it gives).
SHOULDER_BIAS_PX = 0.1
_INTRINSICS = {"fx": (0, 0), "fy": (1, 1), "cx": (0, 2), "cy": (1, 2)}


def camera_budget(
    used: Sequence[FrameObservation],
    plane_map: PlaneMap,
    est: RcmEstimate,
    line_fit_std: tuple[float, float],
    needle_length_mm: float,
    depth: NeedleDepth,
    pixel_size_rel_std: float | None = None,
    depth_correction_std_mm: float | None = None,
) -> Budget:
    """The budget of one maneuver measured from camera frames (see the module docstring).

    ``line_fit_std``: the bootstrap's (mm, rad); ``pixel_size_rel_std``: the relative sigma of
    a hand-given pixel size (None: the pixel size is exact, or there is none).
    """
    notes: list[str] = []
    std_mm, std_rad = line_fit_std
    line = Component(
        "line_fit",
        _finite(std_mm),
        _finite(float(np.degrees(std_rad))),
        f"bootstrap over {len(used)} frames",
    )
    intrinsics = _intrinsics(used, plane_map, needle_length_mm, notes)
    depth_c = _depth(plane_map, est, depth, depth_correction_std_mm, notes)
    pixel = None
    if plane_map.kind == "pixel_size" and pixel_size_rel_std:
        pixel = Component(
            "pixel_size",
            scale_mm(est.shoulder_to_rcm, pixel_size_rel_std),
            0.0,
            f"hand-given pixel size, {100 * pixel_size_rel_std:g} % (1 sigma)",
        )
    seg = _segmentation(plane_map, used, est)
    return Budget.of((line, seg, intrinsics, depth_c, pixel), notes)


def _segmentation(
    plane_map: PlaneMap, used: Sequence[FrameObservation], est: RcmEstimate
) -> Component:
    """A bias of the shoulder point common to every frame (the hub's edge read a little off,
    by :data:`SHOULDER_BIAS_PX` as one sigma): the bootstrap cannot see it, as it does not vary
    from frame to frame. Along the needle it moves the RCM distance one to one; across it, it
    turns the shoulder-to-RCM line by its ratio to that distance."""
    mid = np.median(np.array([o.shoulder_px for o in used]), axis=0)
    bias_mm = SHOULDER_BIAS_PX * plane_map.mm_per_px(mid)
    deg = float(np.degrees(bias_mm / max(abs(est.shoulder_to_rcm), 1e-9)))
    return Component(
        "segmentation", bias_mm, deg, f"shoulder bias {SHOULDER_BIAS_PX:g} px common to all frames"
    )


def weak_camera(plane_map: PlaneMap) -> list[str]:
    """Why the plane map's camera calibration is too weak to sign (focal sigma over 1 %)."""
    if not isinstance(plane_map, PlaneMetric):
        return []
    model = plane_map.model
    std = model.intrinsics_std or {}
    reasons = []
    for name in ("fx", "fy"):
        sigma = std.get(name)
        i, j = _INTRINSICS[name]
        if sigma is not None and sigma / model.K[i, j] > WEAK_FOCAL_REL_STD:
            reasons.append(
                f"{model.source}: focal sigma {name} {100 * sigma / model.K[i, j]:.1f} % exceeds "
                f"{100 * WEAK_FOCAL_REL_STD:g} % (a weak camera calibration)"
            )
    return reasons


def _finite(value: float) -> float:
    return float(value) if np.isfinite(value) else 0.0


def _intrinsics(
    used: Sequence[FrameObservation], plane_map: PlaneMap, needle_length_mm: float, notes: list[str]
) -> Component | None:
    if not isinstance(plane_map, PlaneMetric):
        return None
    model = plane_map.model
    std = model.intrinsics_std or {}
    sigmas = {name: float(std[name]) for name in _INTRINSICS if name in std}
    if not sigmas:
        notes.append(
            f"{model.source} gives no intrinsics_std: the camera intrinsics are not counted"
        )
        return None
    shoulders_px = np.array([o.shoulder_px for o in used])
    dirs_px = np.array([o.direction_px for o in used])

    def measured(deltas: Mapping[str, float]) -> np.ndarray:
        K = model.K.copy()
        for name, delta in deltas.items():
            K[_INTRINSICS[name]] += delta
        changed = PlaneMetric(dataclasses.replace(model, K=K), plane_map.hub_diameter_mm)
        s = shoulders_mm(changed, list(used))
        d = directions_mm(changed, shoulders_px, dirs_px)
        est = estimate_rcm(s, d, needle_length_mm)
        return np.array([est.rcm_to_tip, np.degrees(est.deviation_rad)])

    try:
        total = root_sum_square(linearised(measured, sigmas))
    except (EstimationError, ValueError) as exc:
        notes.append(f"the camera intrinsics could not be propagated ({exc})")
        return None
    return Component(
        "camera_intrinsics",
        float(total[0]),
        float(total[1]),
        "linearised through the plane mapping, "
        + ", ".join(f"{k} +-{v:.3g} px" for k, v in sigmas.items()),
    )


def _depth(
    plane_map: PlaneMap,
    est: RcmEstimate,
    depth: NeedleDepth,
    correction_std_mm: float | None,
    notes: list[str],
) -> Component | None:
    z = plane_map.working_distance_mm()
    if correction_std_mm is not None and z:
        rel = correction_std_mm / z
        basis = (
            f"depth corrected through the other camera, +-{correction_std_mm:.3g} mm at {z:.0f} mm"
        )
    elif depth.depth_mm is not None and z:
        sigma = float(np.hypot(depth.depth_mm, depth.depth_std_mm or 0.0))
        rel = sigma / z
        basis = (
            f"needle {depth.depth_mm:+.2f} +- {depth.depth_std_mm or 0:.2f} mm off the plane "
            f"(its apparent diameter), uncorrected, at {z:.0f} mm"
        )
    elif depth.status == "unknown" and z:
        bound = max(abs(v) for v in depth.range_mm)
        rel = rectangular(bound) / z
        basis = (
            f"needle's depth unknown (specular profile): within +-{bound:.3g} mm of the plane "
            f"(rectangular), uncorrected, at {z:.0f} mm"
        )
    elif depth.significant() and depth.measured_diameter_mm:
        width_px = depth.measured_diameter_mm / plane_map.pixel_size_mm
        bound = abs(depth.scale - 1.0) + DIAMETER_BIAS_PX / width_px
        rel = rectangular(bound)
        basis = f"bound +-{100 * bound:.2f} % from the apparent needle diameter (rectangular)"
    else:
        notes.append(
            "a pixel size holds at the needle's plane by definition: the needle's depth is "
            "part of the pixel size's own uncertainty"
        )
        return None
    return Component("needle_depth", scale_mm(est.shoulder_to_rcm, rel), 0.0, basis)
