"""What a home pose is worth: where the needle and the RCM are, the needle's clearance, the
distance from singularities and each joint's travel during the planes' default maneuvers.

The singularity measure is the smallest singular value of the needle task Jacobian
(:func:`task_conditioning`, m per rad: the tip's velocity, and the needle's angular velocity
weighted by :data:`~rcmcal.robot.rcm.DIRECTION_WEIGHT_M`), with the condition number (largest
over smallest). The travel is measured on the planned maneuver itself (:class:`RcmController`,
one pivot of the default amplitude at the coarsest default sampling, ``simulate``'s 60
frames): each revolute joint's peak-to-peak travel over the pivot's peak-to-peak sweep, and
whether a joint jumps more than a driver accepts between two samples
(:data:`~rcmcal.robot.rcm.MAX_JOINT_STEP_RAD`). Units: SI inside; mm and degrees in
:meth:`HomeReport.as_dict` and :meth:`HomeReport.line`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from rcmcal.errors import ManeuverError
from rcmcal.robot.home_clearance import Clearance, needle_clearance
from rcmcal.robot.model import RobotModel
from rcmcal.robot.rcm import (
    DEFAULT_AMPLITUDE_RAD,
    MAX_JOINT_STEP_M,
    MAX_JOINT_STEP_RAD,
    Needle,
    RcmController,
    perpendicular_basis,
)

#: Samples per pivot cycle of the travel check: ``simulate``'s default 60 frames over its two
#: pivots (the coarsest default sampling, where a jump shows first).
TRAVEL_SAMPLES_PER_CYCLE = 30


def task_singular_values(needle: Needle, q: np.ndarray) -> np.ndarray:
    """Singular values, largest first, of the needle task Jacobian at ``q`` (m per unit joint):
    the 5-D task (tip, needle direction), or the 6-D one (roll held) for six or more joints."""
    state = needle.state(q)
    basis = np.eye(3) if needle.robot.dof >= 6 else perpendicular_basis(state.direction)
    return np.linalg.svd(needle.task_jacobian(q, basis), compute_uv=False)


def task_conditioning(needle: Needle, q: np.ndarray) -> float:
    """Smallest singular value of the needle task Jacobian at ``q`` (m per unit joint):
    the singularity measure of the home pose (0: singular)."""
    return float(task_singular_values(needle, q)[-1])


@dataclass(frozen=True)
class PlaneTravel:
    """One plane's default maneuver from a home: each revolute joint's peak-to-peak travel
    over the pivot's (``ratios``, by joint name), the worst joint, the largest step between two
    samples against a driver's limit (``step_ratio`` > 1: refused) and, when the maneuver
    cannot be planned, why (``problem``; the ratios are then empty)."""

    plane: str
    ratios: Mapping[str, float]
    worst_joint: str | None
    worst_ratio: float
    step_ratio: float
    problem: str | None = None

    @property
    def runs(self) -> bool:
        """The maneuver plans and no joint jumps more than a driver accepts."""
        return self.problem is None and self.step_ratio <= 1.0 + 1e-9


def plane_travel(
    controller: RcmController,
    plane: str,
    normal: np.ndarray,
    samples_per_cycle: int = TRAVEL_SAMPLES_PER_CYCLE,
) -> PlaneTravel:
    """The travel of one pivot about ``normal`` (:class:`PlaneTravel`)."""
    robot = controller.robot
    try:
        maneuver = controller.maneuver(
            plane,
            normal,
            amplitude_rad=DEFAULT_AMPLITUDE_RAD,
            repetitions=1,
            samples_per_cycle=samples_per_cycle,
        )
    except (ManeuverError, np.linalg.LinAlgError) as exc:
        return PlaneTravel(plane, {}, None, math.inf, math.inf, str(exc))
    sweep = float(np.ptp(maneuver.angles_rad))
    travel = np.ptp(maneuver.q, axis=0)
    steps = np.abs(np.diff(maneuver.q, axis=0)).max(axis=0)
    ratios, step_ratio = {}, 0.0
    for k, name in enumerate(robot.joint_names):
        prismatic = robot.movable_joint(name).type == "prismatic"
        limit = MAX_JOINT_STEP_M if prismatic else MAX_JOINT_STEP_RAD
        step_ratio = max(step_ratio, float(steps[k]) / limit)
        if not prismatic:
            ratios[name] = float(travel[k]) / sweep
    worst = max(ratios, key=ratios.get) if ratios else None
    return PlaneTravel(plane, ratios, worst, ratios[worst] if worst else 0.0, step_ratio)


def home_travel(
    needle: Needle,
    q: np.ndarray,
    rcm_distance_m: float,
    normals: Mapping[str, np.ndarray],
) -> dict[str, PlaneTravel]:
    """Each plane's :class:`PlaneTravel` from home ``q`` (``normals``: plane name -> normal)."""
    try:
        controller = RcmController(needle, q, rcm_distance_m)
    except ManeuverError as exc:
        return {p: PlaneTravel(p, {}, None, math.inf, math.inf, str(exc)) for p in normals}
    return {p: plane_travel(controller, p, np.asarray(n, float)) for p, n in normals.items()}


@dataclass(frozen=True)
class HomeReport:
    """A home pose's figures (SI): the needle tip, its direction and the RCM in the base
    frame, the clearance, the task Jacobian's smallest singular value and condition number,
    each plane's travel."""

    tip_m: np.ndarray
    direction: np.ndarray
    rcm_m: np.ndarray
    clearance: Clearance
    sigma_min_m: float
    condition_number: float
    travel: Mapping[str, PlaneTravel]

    @property
    def worst_travel(self) -> float:
        return max((t.worst_ratio for t in self.travel.values()), default=0.0)

    def as_dict(self) -> dict[str, object]:
        """The JSON form: mm, and travel ratios (deg of joint per deg of pivot)."""
        return {
            "frame": "base",
            "needle_tip_mm": [float(v) * 1e3 for v in self.tip_m],
            "needle_direction": [float(v) for v in self.direction],
            "rcm_mm": [float(v) * 1e3 for v in self.rcm_m],
            "clearance": self.clearance.as_dict(),
            "singularity": {
                "measure": "smallest singular value of the needle task Jacobian",
                "sigma_min_mm_per_rad": self.sigma_min_m * 1e3,
                "condition_number": (
                    self.condition_number if math.isfinite(self.condition_number) else None
                ),
            },
            "travel": {
                p: {
                    "max_ratio": None if math.isinf(t.worst_ratio) else t.worst_ratio,
                    "joint": t.worst_joint,
                    "ratios": dict(t.ratios),
                    "runs_at_default_frames": t.runs,
                    "problem": t.problem,
                }
                for p, t in self.travel.items()
            },
        }

    def line(self) -> str:
        """Two lines: ``home pose (base frame): needle tip (x, y, z) mm, RCM (...) mm``, then the
        clearance, the singularity measure and the largest joint travel per plane."""
        tip = ", ".join(f"{v * 1e3:.1f}" for v in self.tip_m)
        rcm = ", ".join(f"{v * 1e3:.1f}" for v in self.rcm_m)
        travel = ", ".join(_travel_words(p, t) for p, t in self.travel.items())
        return (
            f"home pose (base frame): needle tip ({tip}) mm, RCM ({rcm}) mm\n"
            f"  clearance {self.clearance.clearance_m * 1e3:.1f} mm (to {self.clearance.to}); "
            f"task Jacobian smallest singular value {self.sigma_min_m * 1e3:.1f} mm/rad "
            f"(condition number {self.condition_number:.3g}); largest joint travel / pivot "
            f"sweep: {travel}"
        )


def _travel_words(plane: str, travel: PlaneTravel) -> str:
    """``xz 1.31x (joint_5)``; ``, jumps`` when a driver would refuse it at the default
    frames; ``xz fails`` when it cannot be planned."""
    if travel.problem is not None:
        return f"{plane} fails"
    jumps = "" if travel.runs else ", jumps"
    return f"{plane} {travel.worst_ratio:.2f}x ({travel.worst_joint}{jumps})"


def home_report(
    model: RobotModel,
    needle: Needle,
    q: np.ndarray,
    rcm_distance_m: float,
    needle_length_m: float,
    normals: Mapping[str, np.ndarray],
) -> HomeReport:
    """The :class:`HomeReport` of home ``q`` with the planes ``normals`` (name -> normal)."""
    clearance = needle_clearance(model, needle, q, needle_length_m)
    state = needle.state(q)
    values = task_singular_values(needle, q)
    sigma_min = float(values[-1])
    condition = float(values[0] / sigma_min) if sigma_min > 0 else math.inf
    travel = home_travel(needle, q, rcm_distance_m, normals)
    rcm = state.point_at(rcm_distance_m)
    return HomeReport(state.tip, state.direction, rcm, clearance, sigma_min, condition, travel)
