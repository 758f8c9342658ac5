"""The uncertainty budget of a camera measurement of the RCM (``uncertainty`` of ``evaluate``).

Components (each one standard uncertainty of the RCM-to-tip distance, mm, and of the
deviation, degrees; combined in :mod:`rcmcal.uncertainty.budget`, ``U = 2 u``):

- ``line_fit``: the bootstrap over frames (``rcm_to_tip_std_mm``, ``deviation_std_deg``):
  segmentation noise and everything else that differs from frame to frame;
- ``segmentation``: biases of the needle's image common to all frames, which no bootstrap
  sees (type B): the shoulder along the needle (:data:`SHOULDER_BIAS_PX` px) moves the RCM
  distance one to one and the deviation not at all (it slides each shoulder along its own
  centre line); the centre line across the needle (:data:`SHOULDER_ACROSS_BIAS_PX` px, the
  two edges' biases mostly cancel there) turns the deviation (see :func:`_segmentation`);
- ``camera_intrinsics`` (a camera file with a plane pose and ``intrinsics_std``): the sigmas of
  ``fx fy cx cy`` propagated **linearised** (central differences, one sigma each) through the
  plane mapping and the estimator, the plane pose **re-fitted** (``solvePnP``) to where the
  file puts a 5 x 5 grid over the maneuver's square: the plane image fixed the plane's
  homography, and the calibration's pose takes up most of a focal error (in the coverage
  benchmark, focal errors of 0.1-0.2 % left the plane's scale within 2e-4). The fx, fy
  sigmas are taken as independent (the file holds no correlation); the distortion
  coefficients' sigmas are not propagated (they act through the undistortion of the raw
  pixels, which happened before);
- ``plane_pose`` (a camera file with ``rms_px``): the plane pose's own error, the plane
  image's corners each off by ``rms_px``: the pose covariance ``rms^2 (J^T J)^-1`` over the
  paper's 9 x 7 board spread over the maneuver's square, each principal direction linearised
  as above;
- ``needle_depth``: the needle off the plane the scale holds for scales every length by
  ``dz / Z``: with a depth correction through the other camera, its ``std_mm / Z``; through a
  camera model without one, the depth the apparent diameter gives and its sigma
  (``sqrt(dz^2 + s^2) / Z``, uncorrected) when it lies more than
  :data:`~rcmcal.vision.needle_depth.WARN_SIGMAS` sigma off the plane; within them it says
  nothing of the depth (at 10 px across the needle ``s`` is about 3 mm) and the plane image's
  board is taken to lie in the needle's plane, as camera-calibrate requires (a note says so:
  the board's placement is not counted); an unknown depth (a specular profile) with its
  stated bound ``bound_mm``, taken as rectangular (``bound / sqrt(3) / Z``); with a pixel size only, none (a pixel size holds at
  the needle's plane by definition: its depth is part of the pixel size's own sigma) unless
  the apparent diameter is off by more than :data:`~rcmcal.vision.needle_depth.WARN_SCALE`:
  then the bound ``|scale - 1|`` plus :data:`~rcmcal.vision.needle_depth.DIAMETER_BIAS_PX`
  over the width in px, taken as rectangular (``bound / sqrt(3)``);
- ``pixel_size`` (a pixel size given by hand): its relative sigma,
  :data:`~rcmcal.uncertainty.budget.DEFAULT_PIXEL_SIZE_REL_STD` (0.5 %) unless stated; a
  camera driver's own pixel size (the simulator's, exact) has none.

A uniform scale error changes no angle, so the two scale components carry 0 degrees.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping, Sequence

import numpy as np

from rcmcal.geometry.estimate import EstimationError, RcmEstimate, estimate_rcm
from rcmcal.uncertainty.budget import (
    WEAK_FOCAL_REL_STD,
    Budget,
    Component,
)
from rcmcal.uncertainty.face_size import (
    SHOULDER_ACROSS_BIAS_PX,
    SHOULDER_BIAS_PX,
    near_face_bias_px,
)
from rcmcal.uncertainty.propagate import linearised, rectangular, root_sum_square, scale_mm
from rcmcal.vision.needle_depth import DIAMETER_BIAS_PX, WARN_SIGMAS, NeedleDepth
from rcmcal.vision.observation import FrameObservation
from rcmcal.vision.plane_map import PlaneMap, PlaneMetric, directions_mm, shoulders_mm

_INTRINSICS = {"fx": (0, 0), "fy": (1, 1), "cx": (0, 2), "cy": (1, 2)}
_GRID = 5  # board points a side where the plane pose is re-fitted
_BOARD = (9, 7)  # the plane image's board corners, for the plane pose's own error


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
    pose = _plane_pose(used, plane_map, needle_length_mm, notes)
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
    return Budget.of((line, seg, intrinsics, pose, depth_c, pixel), notes)


def _segmentation(
    plane_map: PlaneMap, used: Sequence[FrameObservation], est: RcmEstimate
) -> Component:
    """A bias of the shoulder point along the needle common to every frame (the hub's edge
    read a little off, by :data:`SHOULDER_BIAS_PX` as one sigma): the bootstrap cannot see it,
    as it does not vary from frame to frame. It slides every shoulder along its own centre
    line, so the lines, hence the RCM point, stay where they are and the RCM distance moves one
    to one; the shoulders' arc about the RCM only changes its radius, so its tangent stays
    perpendicular to the shoulder-to-RCM line: the deviation does not change (0 degrees).
    A common offset of the centre line across the needle turns the deviation by its ratio to
    the shoulder-to-RCM distance; the centre line is the middle of the silhouette's two edges,
    whose blur and shading biases mostly cancel there: on the renderer's looks 0.008 to 0.027
    px across against -0.17 to +0.03 px along at 0.064 mm/px (``benchmarks/shoulder_bias.py``;
    a small hub face: :func:`_along_bias_px`), so the deviation carries
    :data:`SHOULDER_ACROSS_BIAS_PX` (the largest measured, rounded up) as one sigma."""
    mid = np.median(np.array([o.shoulder_px for o in used]), axis=0)
    mm_per_px = plane_map.mm_per_px(mid)
    across_mm = SHOULDER_ACROSS_BIAS_PX * mm_per_px
    along_px, basis = _along_bias_px(used)
    return Component(
        "segmentation",
        along_px * mm_per_px,
        math.degrees(math.atan2(across_mm, max(abs(est.shoulder_to_rcm), 1e-9))),
        f"shoulder bias {basis} along the needle and "
        f"{SHOULDER_ACROSS_BIAS_PX:g} px across it, common to all frames",
    )


def _along_bias_px(used: Sequence[FrameObservation]) -> tuple[float, str]:
    """One sigma of the shoulder's common bias along the needle, px, and how it was set:
    :data:`~rcmcal.uncertainty.face_size.SHOULDER_BIAS_PX`, or, where most frames read a face too
    small for rows clear of the shaft's blur, what their median blur gives
    (:func:`~rcmcal.uncertainty.face_size.near_face_bias_px`)."""
    near = [o for o in used if o.face_near_shaft]
    if 2 * len(near) <= len(used):
        return SHOULDER_BIAS_PX, f"{SHOULDER_BIAS_PX:g} px"
    blur = float(np.median([o.blur_px for o in near]))  # always measured on a used frame
    along = near_face_bias_px(blur)
    return along, f"{along:.2g} px (a small hub face, read beside the shaft: {blur:.2g} px blur)"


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
    try:
        board_m, ideal_px = _plane_image_points(model, plane_map, used, needle_length_mm)
    except (EstimationError, ValueError) as exc:
        notes.append(f"the camera intrinsics could not be propagated ({exc})")
        return None

    def measured(deltas: Mapping[str, float]) -> np.ndarray:
        K = model.K.copy()
        for name, delta in deltas.items():
            K[_INTRINSICS[name]] += delta
        changed = PlaneMetric(_refitted(model, K, board_m, ideal_px), plane_map.hub_diameter_mm)
        s = shoulders_mm(changed, list(used))
        d = directions_mm(changed, shoulders_px, dirs_px)
        est = estimate_rcm(s, d, needle_length_mm)
        return np.array([est.rcm_to_tip, np.degrees(est.deviation_rad)])

    return _propagated(
        "camera_intrinsics",
        measured,
        sigmas,
        notes,
        "linearised through the plane mapping, the plane pose re-fitted to the plane image, "
        + ", ".join(f"{k} +-{v:.3g} px" for k, v in sigmas.items()),
    )


def _plane_image_points(
    model,
    plane_map: PlaneMap,
    used: Sequence[FrameObservation],
    needle_length_mm: float,
    grid_shape: tuple[int, int] = (_GRID, _GRID),
) -> tuple[np.ndarray, np.ndarray]:
    """Where the plane image's board stood: a grid of ``grid_shape`` points over the square
    that holds the maneuver's shoulders and its RCM (plane mm, at least 2 mm a side), as board
    points (m, z = 0) and the ideal pixels the camera file puts them at."""
    shoulders = shoulders_mm(plane_map, list(used))
    dirs = directions_mm(
        plane_map,
        np.array([o.shoulder_px for o in used]),
        np.array([o.direction_px for o in used]),
    )
    est = estimate_rcm(shoulders, dirs, needle_length_mm)
    pts = np.vstack([shoulders, est.rcm_point[None, :]])
    centre = 0.5 * (pts.min(axis=0) + pts.max(axis=0))
    half = max(float(np.max(pts.max(axis=0) - pts.min(axis=0))) / 2.0, 1.0)
    xs, ys = (np.linspace(-half, half, n) for n in grid_shape)
    grid = np.array([[centre[0] + a, centre[1] + b] for a in xs for b in ys])
    h = model.homography() @ np.vstack([grid.T, np.ones(len(grid))])
    ideal = (h[:2] / h[2]).T
    flip = model._flip
    board = np.column_stack([grid[:, 0] * 1e-3, flip * grid[:, 1] * 1e-3, np.zeros(len(grid))])
    return board, ideal


def _plane_pose(
    used: Sequence[FrameObservation], plane_map: PlaneMap, needle_length_mm: float, notes: list[str]
) -> Component | None:
    """The plane pose's own uncertainty: the plane image's corners, each off by the file's
    ``rms_px``, fix the pose to ``rms^2 (J^T J)^-1`` (``J``: the corners' pixels against the
    six pose parameters; the board taken as the paper's 9 x 7 corners over the square that
    holds the maneuver); each principal direction of that covariance, one sigma, linearised
    through the plane mapping and the estimator as the intrinsics are."""
    import cv2

    if not isinstance(plane_map, PlaneMetric):
        return None
    model = plane_map.model
    rms = model.rms_px
    if rms is None or not np.isfinite(rms) or rms <= 0:
        notes.append(f"{model.source} gives no rms_px: the plane pose's own error is not counted")
        return None
    shoulders_px = np.array([o.shoulder_px for o in used])
    dirs_px = np.array([o.direction_px for o in used])
    try:
        board_m, _ = _plane_image_points(model, plane_map, used, needle_length_mm, _BOARD)
    except (EstimationError, ValueError) as exc:
        notes.append(f"the plane pose could not be propagated ({exc})")
        return None
    rvec0 = np.asarray(model.plane_rvec, float).ravel()
    tvec0 = np.asarray(model.plane_tvec, float).ravel()
    _, jac = cv2.projectPoints(board_m, rvec0, tvec0, model.K, None)
    J = jac[:, :6]
    w, V = np.linalg.eigh(float(rms) ** 2 * np.linalg.inv(J.T @ J))
    sigmas = {f"p{i}": float(np.sqrt(max(w[i], 0.0))) for i in range(6)}

    def measured(deltas: Mapping[str, float]) -> np.ndarray:
        pose = np.concatenate([rvec0, tvec0])
        for name, delta in deltas.items():
            pose = pose + delta * V[:, int(name[1:])]
        changed = dataclasses.replace(model, plane_rvec=pose[:3], plane_tvec=pose[3:])
        pm = PlaneMetric(changed, plane_map.hub_diameter_mm)
        est = estimate_rcm(
            shoulders_mm(pm, list(used)), directions_mm(pm, shoulders_px, dirs_px), needle_length_mm
        )
        return np.array([est.rcm_to_tip, np.degrees(est.deviation_rad)])

    return _propagated(
        "plane_pose",
        measured,
        sigmas,
        notes,
        f"the plane image's {_BOARD[0]} x {_BOARD[1]} corners at rms {rms:.3g} px, linearised",
    )


def _propagated(
    name: str,
    measured: Callable[[Mapping[str, float]], np.ndarray],
    sigmas: Mapping[str, float],
    notes: list[str],
    basis: str,
) -> Component | None:
    """The component ``name``: ``measured`` (deltas -> [mm, deg]) linearised over ``sigmas``
    and combined in quadrature; None, with a note, when it cannot be propagated."""
    try:
        total = root_sum_square(linearised(measured, sigmas))
    except (EstimationError, ValueError) as exc:
        notes.append(f"the {name.replace('_', ' ')} could not be propagated ({exc})")
        return None
    return Component(name, float(total[0]), float(total[1]), basis)


def _refitted(model, K: np.ndarray, board_m: np.ndarray, ideal_px: np.ndarray):
    """The camera file with intrinsics ``K`` and its plane pose fitted anew (``solvePnP``) to
    the plane image's board points where the file saw them: the plane image fixed the plane's
    homography, so a focal error is largely taken up by the pose, as in the calibration."""
    import cv2

    ok, rvec, tvec = cv2.solvePnP(
        board_m.astype(np.float64),
        ideal_px.astype(np.float64),
        K,
        None,
        np.asarray(model.plane_rvec, float).reshape(3, 1).copy(),
        np.asarray(model.plane_tvec, float).reshape(3, 1).copy(),
        useExtrinsicGuess=True,
        flags=cv2.SOLVEPNP_ITERATIVE,
    )
    if not ok:
        raise ValueError("the plane pose could not be re-fitted")
    return dataclasses.replace(model, K=K, plane_rvec=rvec.ravel(), plane_tvec=tvec.ravel())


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
    elif depth.depth_mm is not None and z and not _off_plane(depth):
        notes.append(
            f"the needle's apparent diameter puts it {depth.depth_mm:+.2f} +- "
            f"{depth.depth_std_mm or 0:.2f} mm off the camera file's plane, within "
            f"{WARN_SIGMAS:g} sigma of it: the plane image's board is taken to lie in the "
            "needle's plane (camera-calibrate's rule), its placement not counted"
        )
        return None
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


def _off_plane(depth: NeedleDepth) -> bool:
    """The apparent diameter puts the needle off the camera file's plane by more than
    :data:`~rcmcal.vision.needle_depth.WARN_SIGMAS` of its own sigma (a depth within its noise
    and the diameter's bias says nothing of where the needle lies)."""
    std = depth.depth_std_mm or 0.0
    return std > 0 and abs(depth.depth_mm) > WARN_SIGMAS * std
