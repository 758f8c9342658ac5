"""The update step: new software parameter values from RCM measurements in the working planes.

Two methods, selectable so they can be compared (:data:`METHODS`):

- ``gauss-newton``: a damped, bounded least-squares fit over all planes' measurements. The
  model is the analysis itself: the measured errors are what the software model would see if
  the physical instrument parameters were ``software + x``; ``x`` is found by Gauss-Newton,
  starting from the protocol's sensitivity matrix and re-linearised at each inner step. Only
  identifiable instrument parameters move.
- ``rules``: the paper's per-plane rules: the plane's position parameter changes by its gain
  times the position error, its deviation parameter by its gain times the deviation.

Every update is bounded: no parameter moves by more than :data:`MAX_STEP_MM` (translations) or
:data:`MAX_STEP_DEG` (rotations) in one update. Units: mm and degrees at the interface, SI
inside the models.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from rcmcal.analysis import AnalysisSettings, PlaneAnalyzer, user_scale
from rcmcal.errors import RcmcalError
from rcmcal.robot import RobotModel
from rcmcal.robot_setup import RobotSetup

METHODS = ("gauss-newton", "rules")
#: Largest change of one parameter in one update (a safety bound for a physical robot).
MAX_STEP_MM = 5.0
MAX_STEP_DEG = 5.0
#: Inner Gauss-Newton iterations and Levenberg-Marquardt damping (relative to J^T J's scale).
GN_ITERATIONS = 6
GN_DAMPING = 1e-6


@dataclass(frozen=True)
class PlaneError:
    """A plane's measured error: RCM distance from the tip minus target (mm), deviation (deg)."""

    position_error_mm: float
    deviation_deg: float


def within_tolerance(error: PlaneError, tolerance_mm: float, tolerance_deg: float) -> bool:
    return abs(error.position_error_mm) < tolerance_mm and abs(error.deviation_deg) < tolerance_deg


def analysis_settings(protocol: Mapping) -> AnalysisSettings:
    """The maneuver settings a protocol was made with."""
    return AnalysisSettings(
        amplitude_deg=float(protocol["amplitude_deg"]),
        repetitions=int(protocol.get("repetitions", 2)),
        samples_per_cycle=int(protocol.get("samples_per_cycle", 60)),
    )


def _names(setup: RobotSetup, protocol: Mapping, key: str) -> list[str]:
    return [setup.canonical(n) for n in protocol["identifiability"][key]]


def _bound(
    setup: RobotSetup, changes_user: Mapping[str, float], max_mm: float, max_deg: float
) -> dict[str, float]:
    bounded = {}
    for name, value in changes_user.items():
        limit = max_deg if setup.model.parameter(name).is_angular else max_mm
        bounded[name] = float(np.clip(value, -limit, limit))
    return bounded


def rules_update(
    setup: RobotSetup,
    protocol: Mapping,
    plane: str,
    error: PlaneError,
    max_step_mm: float = MAX_STEP_MM,
    max_step_deg: float = MAX_STEP_DEG,
) -> dict[str, float]:
    """The paper's rules for one plane: ``{URDF parameter: change (mm or deg)}``."""
    step = next((s for s in protocol["steps"] if s["plane"] == plane), None)
    if step is None:
        raise RcmcalError(f"the protocol has no step for plane {plane!r}")
    changes: dict[str, float] = {}
    for role, measured in (
        ("position", error.position_error_mm),
        ("deviation", error.deviation_deg),
    ):
        names = step[role]
        if not names:
            continue
        gains = step["gains"][role]
        # several candidates: the most sensitive one (smallest gain) corrects this error
        chosen = min(names, key=lambda n: abs(gains[n]))
        name = setup.canonical(chosen)
        changes[name] = changes.get(name, 0.0) + gains[chosen] * measured
    return _bound(setup, changes, max_step_mm, max_step_deg)


def gauss_newton_step(
    setup: RobotSetup,
    software: RobotModel,
    protocol: Mapping,
    errors: Mapping[str, PlaneError],
    max_step_mm: float = MAX_STEP_MM,
    max_step_deg: float = MAX_STEP_DEG,
) -> tuple[dict[str, float], float]:
    """The update and what it cannot explain: the largest predicted remaining error after the
    update, in units of the tolerance (above 1: the instrument parameters alone cannot bring
    the measurements within tolerance; some other parameter is off).

    Args:
        software: the software model the measured maneuvers were commanded with.
        errors: the latest measurement of each plane.
    """
    names = _names(setup, protocol, "identifiable")
    if not names:
        raise RcmcalError("the protocol has no identifiable instrument parameters to update")
    analyzer = PlaneAnalyzer(setup, analysis_settings(protocol), software=software)
    rows = [(p, q) for p, q in analyzer.sensitivity_rows() if p in errors]
    if not rows:
        raise RcmcalError("no measurement of a protocol plane to update from")
    tolerance = protocol["tolerance"]
    weight = np.array(
        [
            1.0 / (tolerance["position_mm"] if q == "position_mm" else tolerance["deviation_deg"])
            for _, q in rows
        ]
    )
    target = np.array(
        [
            errors[p].position_error_mm if q == "position_mm" else errors[p].deviation_deg
            for p, q in rows
        ]
    )
    scale = np.array([user_scale(software, n) for n in names])

    def predict(x_user: np.ndarray) -> np.ndarray:
        physical = software.with_deltas({n: v * s for n, v, s in zip(names, x_user, scale)})
        measured = analyzer.measure(physical)
        return np.array(
            [
                measured[p].position_mm if q == "position_mm" else measured[p].deviation_deg
                for p, q in rows
            ]
        )

    def jacobian(x_user: np.ndarray) -> np.ndarray:
        around = software.with_deltas({n: v * s for n, v, s in zip(names, x_user, scale)})
        full = analyzer.sensitivity(names, around=around)
        index = [analyzer.sensitivity_rows().index(r) for r in rows]
        return full[index]

    x = np.zeros(len(names))
    residual = weight * (predict(x) - target)
    for _ in range(GN_ITERATIONS):
        jac = weight[:, None] * jacobian(x)
        gram = jac.T @ jac
        damping = GN_DAMPING * max(float(np.trace(gram)), 1e-12)
        step = -np.linalg.solve(gram + damping * np.eye(len(names)), jac.T @ residual)
        x = x + step
        residual = weight * (predict(x) - target)
        if np.max(np.abs(step)) < 1e-7:
            break
    unexplained = float(np.max(np.abs(residual)))
    return _bound(setup, dict(zip(names, x.tolist())), max_step_mm, max_step_deg), unexplained


def apply_changes(software: RobotModel, changes_user: Mapping[str, float]) -> RobotModel:
    """The software model with ``{parameter: change (mm or deg)}`` applied."""
    return software.with_deltas({n: v * user_scale(software, n) for n, v in changes_user.items()})


def error_norm(error: PlaneError, tolerance_mm: float, tolerance_deg: float) -> float:
    """A plane's error in units of the tolerance (the larger of the two ratios)."""
    return max(
        abs(error.position_error_mm) / tolerance_mm, abs(error.deviation_deg) / tolerance_deg
    )
