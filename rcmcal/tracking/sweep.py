"""One maneuver measured by a tracker: tracked needle lines -> the sweep plane -> the shared RCM
estimator (:func:`rcmcal.geometry.estimate.estimate_rcm`, the one the cameras use).

1. Each pose's needle line: the tool's tip and axis through the marker pose (tracker frame).
2. The sweep plane, from the tracked rotations alone (no tracker-to-robot registration): its
   normal is the axis every rotation relative to the mean orientation turns about (the null
   vector of ``sum (Q_k - I)^T (Q_k - I)``). Its sign comes from the commanded angles when they
   are given (the loop's), else from the maneuver's first excursion, which rcmcal's maneuvers
   make towards positive angles: a positive commanded angle turns the needle
   counter-clockwise about the normal, as in the commanded plane, so the deviation's sign is
   the cameras'.
3. The lines are projected into that plane (right-handed about the normal; the first axis
   along the mean needle) and handed, with the shoulders (the tip moved back along the axis by
   the needle length), to the estimator.

Beyond what a camera sees, the 3-D RCM point (least squares over the 3-D lines, tracker
frame) with its scatter, and the out-of-plane deviation: the needle's mean tilt out of the
sweep plane and the shoulder's range across it. Units: mm and degrees.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from rcmcal.geometry.estimate import bootstrap_std, estimate_rcm, least_squares_point
from rcmcal.tracking.pivot import mean_rotation
from rcmcal.tracking.poses import PoseSeries, TrackingError
from rcmcal.tracking.tool import ToolDefinition

BOOTSTRAP_SAMPLES = 200
#: Poses in one bootstrap resample (more: m-out-of-n, see
#: :func:`~rcmcal.geometry.estimate.bootstrap_std`): 10^6 poses' spread in well under a second.
BOOTSTRAP_MAX_RESAMPLE = 5_000
#: Ratio of the second-smallest to the smallest rotation-axis eigenvalue below which the
#: poses turn about more than one axis (not one plane's sweep): a warning.
ONE_AXIS_RATIO = 20.0


def sweep_normal(rotations: np.ndarray) -> tuple[np.ndarray, float]:
    """The unit axis (tracker frame, sign arbitrary) the rotations turn about, and how much
    more the second-best axis is violated than it (large: one clean axis)."""
    total = rotations.sum(axis=0)
    mean = mean_rotation(rotations)
    # sum of (Q_k - I)^T (Q_k - I) over Q_k = R_k M^T: 2 I - M R_k^T - R_k M^T each, so the
    # sum needs only sum R_k (no (N, 3, 3) temporaries for 10^6 poses)
    scatter = 2.0 * len(rotations) * np.eye(3) - mean @ total.T - total @ mean.T
    values, vectors = np.linalg.eigh(scatter)
    ratio = values[1] / max(values[0], 1e-300)
    return vectors[:, 0], float(ratio)


def turn_angles(rotations: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """Angle (rad) of each rotation about ``normal``, relative to the first pose."""
    relative = rotations @ rotations[0].T
    sines = (
        0.5
        * np.stack(
            [
                relative[:, 2, 1] - relative[:, 1, 2],
                relative[:, 0, 2] - relative[:, 2, 0],
                relative[:, 1, 0] - relative[:, 0, 1],
            ],
            axis=1,
        )
        @ normal
    )
    cosines = 0.5 * (np.trace(relative, axis1=1, axis2=2) - 1.0)
    return np.arctan2(sines, np.clip(cosines, -1.0, 1.0))


def orient_normal(
    normal: np.ndarray, rotations: np.ndarray, commanded_rad: np.ndarray | None = None
) -> np.ndarray:
    """``normal`` signed so that the commanded angles (per pose) turn positively about it, or
    (without them) so that the first excursion is positive."""
    angles = turn_angles(rotations, normal)
    if commanded_rad is not None:
        c = np.asarray(commanded_rad, float)
        sign = np.sign(float((angles - angles.mean()) @ (c - c.mean()))) or 1.0
        return sign * normal
    largest = float(np.max(np.abs(angles)))
    if largest == 0.0:
        return normal
    first = angles[np.argmax(np.abs(angles) > 0.5 * largest)]
    return normal if first > 0 else -normal


def plane_frame(normal: np.ndarray, directions: np.ndarray) -> np.ndarray:
    """(2, 3) rows e1 (the mean needle, projected), e2 = normal x e1."""
    mean = directions.mean(axis=0)
    e1 = mean - (mean @ normal) * normal
    norm = float(np.linalg.norm(e1))
    if norm < 1e-9:
        raise TrackingError("the needle points along the sweep axis: no sweep plane")
    e1 = e1 / norm
    return np.vstack([e1, np.cross(normal, e1)])


def evaluate_poses(
    poses: PoseSeries,
    tool: ToolDefinition,
    plane: str = "",
    commanded_rad: np.ndarray | None = None,
    bootstrap_samples: int = BOOTSTRAP_SAMPLES,
    include_observations: bool = False,
    tip_std_along_mm: float | None = None,
) -> dict[str, Any]:
    """The RCM of one maneuver's tracked poses (``rcmcal evaluate --poses``'s JSON; see the
    module docstring). ``commanded_rad``: the commanded pivot angle at each pose;
    ``tip_std_along_mm``: the tool's tip sigma along the needle (from its pivot calibration,
    :func:`rcmcal.tracking.tool.tip_sigma_along_mm`), None when unknown."""
    tips, directions = tool.lines(poses.matrices)
    shoulders = tips - tool.needle_length_mm * directions
    normal, ratio = sweep_normal(poses.rotations)
    normal = orient_normal(normal, poses.rotations, commanded_rad)
    basis = plane_frame(normal, directions)
    origin = shoulders.mean(axis=0)
    shoulders_2d = (shoulders - origin) @ basis.T
    directions_2d = directions @ basis.T
    length = tool.needle_length_mm
    est = estimate_rcm(shoulders_2d, directions_2d, length)
    std_mm, std_rad = bootstrap_std(
        shoulders_2d, directions_2d, length, bootstrap_samples, max_resample=BOOTSTRAP_MAX_RESAMPLE
    )
    rcm_3d = least_squares_point(tips, directions)
    rel = rcm_3d - tips
    across = rel - np.einsum("ij,ij->i", rel, directions)[:, None] * directions
    tilt = np.degrees(np.arcsin(np.clip(directions @ normal, -1.0, 1.0)))
    offsets = shoulders @ normal
    warnings = []
    if ratio < ONE_AXIS_RATIO:
        warnings.append(
            "the poses do not turn about one axis (a pivot in one plane): "
            f"its second axis is only {ratio:.1f} x worse"
        )
    result = {
        "plane": plane,
        "frames": len(poses) + poses.skipped,
        "frames_used": len(poses),
        "frames_skipped": int(poses.skipped),
        "rcm_to_tip_mm": float(est.rcm_to_tip),
        "rcm_to_tip_std_mm": float(std_mm),
        "deviation_deg": math.degrees(est.deviation_rad),
        "deviation_std_deg": math.degrees(std_rad),
        "rcm_point_mm": rcm_3d.tolist(),
        "rcm_scatter_mm": float(np.sqrt(np.mean(np.sum(across**2, axis=1)))),
        "out_of_plane_deviation_deg": float(tilt.mean()),
        "out_of_plane_range_mm": float(offsets.max() - offsets.min()),
        "plane_normal_in_tracker": normal.tolist(),
        "shoulder_to_rcm_mm": float(est.shoulder_to_rcm),
        "angle_spread_deg": math.degrees(est.angle_spread_rad),
        "line_residual_rms_mm": float(est.line_residual_rms),
        "needle_length_mm": float(length),
        "scale": "tracker",
        "uncertainty": tracker_budget(std_mm, std_rad, len(poses), tip_std_along_mm),
        "warnings": warnings,
    }
    if include_observations:
        result["observations"] = {
            "shoulders_mm": shoulders_2d.tolist(),
            "directions": directions_2d.tolist(),
        }
    return result


def tracker_budget(
    std_mm: float, std_rad: float, poses: int, tip_std_along_mm: float | None = None
) -> dict[str, Any]:
    """The budget of a tracked sweep (:mod:`rcmcal.uncertainty`): the tracker's noise, which
    differs from pose to pose, is what the bootstrap over the poses measures (mm, degrees);
    the tool's tip sigma along the needle, common to every pose, moves the RCM-to-tip
    distance one to one and turns no line (``tool_tip``, 0 degrees)."""
    from rcmcal.uncertainty.budget import Budget, Component

    mm = std_mm if math.isfinite(std_mm) else 0.0
    deg = math.degrees(std_rad) if math.isfinite(std_rad) else 0.0
    components = [
        Component("tracker", mm, deg, f"bootstrap over {poses} poses: the tracker's noise")
    ]
    notes = []
    if tip_std_along_mm is None:
        notes.append(
            "the tool file carries no tip sigma: the pivot calibration's error is not counted"
        )
    else:
        components.append(
            Component(
                "tool_tip",
                tip_std_along_mm,
                0.0,
                "the tool's tip sigma along the needle (its pivot calibration)",
            )
        )
    budget = Budget.of(components, notes)
    return {**budget.as_dict(), "weak": []}
