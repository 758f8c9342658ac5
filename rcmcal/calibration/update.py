"""The update step: new software parameter values from RCM measurements in the working planes.

Two methods, selectable so they can be compared (:data:`METHODS`):

- ``gauss-newton``: a damped, bounded least-squares fit over all planes' measurements. The
  model is the analysis itself: the measured errors are what the software model would see if
  the physical instrument parameters were ``software + x``; ``x`` is found by damped Gauss-Newton
  on the sensitivity at the software model (computed once per software model) with secant
  (Broyden) updates, re-linearised at the iterate only when the steps stop shrinking fast: the
  model is nearly linear over a step bound, so it reaches the same least-squares fit. Only
  identifiable instrument parameters move; rows are weighted by the protocol's tolerance.
- ``rules``: the paper's per-plane rules: the plane's position parameter changes by its gain
  times the position error, its deviation parameter by its gain times the deviation. With
  several planes measured at once (:func:`rules_updates`), a parameter is corrected by the first
  plane (protocol order) whose step names it, never once per plane.

Every change is clipped to the step bounds here, and verified by
:func:`rcmcal.calibration.safety.check_update` before it is applied. Units: mm and degrees at
the interface, SI inside the models.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np

from rcmcal.analysis.maneuver_cache import NO_CACHE, ManeuverCache
from rcmcal.analysis.protocol import ROLE_QUANTITY, Protocol
from rcmcal.calibration.safety import StepBounds
from rcmcal.errors import RcmcalError
from rcmcal.robot.model import RobotModel
from rcmcal.robot.setup import RobotSetup
from rcmcal.units import user_scale

METHODS = ("gauss-newton", "rules")
#: Inner Gauss-Newton iterations and Levenberg-Marquardt damping (relative to J^T J's scale).
GN_ITERATIONS = 12
GN_DAMPING = 1e-6
#: The inner iterations stop when a step is below this (mm or deg).
GN_STEP_TOLERANCE = 1e-6
#: The inner iterations update their Jacobian by secants while each step is at most this
#: fraction of the one before; a slower convergence re-evaluates it at the iterate.
JACOBIAN_REFRESH_RATIO = 0.25
#: The inner Gauss-Newton iterate stays within this many step bounds of the software model.
INNER_REACH = 4.0


@dataclass(frozen=True)
class PlaneResidual:
    """A plane's measured residual: RCM distance from the tip minus target (mm), deviation (deg).

    What the loop measures in a plane and the update drives to zero; a value, not an exception.
    """

    position_error_mm: float
    deviation_deg: float

    def of(self, quantity: str) -> float:
        """``position_mm`` -> the position error, ``deviation_deg`` -> the deviation."""
        return self.position_error_mm if quantity == "position_mm" else self.deviation_deg

    @property
    def finite(self) -> bool:
        return all(
            isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
            for v in (self.position_error_mm, self.deviation_deg)
        )


def within_tolerance(error: PlaneResidual, protocol: Protocol) -> bool:
    """Both the position error and the deviation strictly inside the protocol's tolerance."""
    return error_norm(error, protocol) < 1.0


def error_norm(error: PlaneResidual, protocol: Protocol) -> float:
    """A plane's error in units of the tolerance (the larger of the two ratios; inf when the
    measurement is not finite)."""
    if not error.finite:
        return math.inf
    t = protocol.tolerance
    return max(
        abs(error.position_error_mm) / t.position_mm, abs(error.deviation_deg) / t.deviation_deg
    )


def _check_errors(errors: Mapping[str, PlaneResidual]) -> None:
    for plane, error in errors.items():
        if not error.finite:
            raise RcmcalError(
                f"the measurement of plane {plane} is not a finite number "
                f"({error.position_error_mm!r} mm, {error.deviation_deg!r} deg)"
            )


def rules_update(
    protocol: Protocol,
    plane: str,
    error: PlaneResidual,
    bounds: StepBounds,
    model: RobotModel,
) -> dict[str, float]:
    """The paper's rules for one plane: ``{canonical parameter: change (mm or deg)}``, clipped
    to ``bounds``."""
    return rules_updates(protocol, {plane: error}, bounds, model)


def rules_updates(
    protocol: Protocol,
    errors: Mapping[str, PlaneResidual],
    bounds: StepBounds,
    model: RobotModel,
) -> dict[str, float]:
    """The rules over every measured plane in protocol order; a parameter already corrected
    by an earlier plane for the same role is not corrected again (both planes measured the
    same software, so both saw the same error of it)."""
    _check_errors(errors)
    changes: dict[str, float] = {}
    corrected: set[tuple[str, str]] = set()
    for plane in errors:
        if protocol.step(plane) is None:
            raise RcmcalError(f"the protocol has no step for plane {plane!r}")
    for step in (s for s in protocol.steps if s.plane in errors):
        error = errors[step.plane]
        for role, quantity in ROLE_QUANTITY.items():
            names = step.names(role)
            if not names:
                continue
            gains = step.gains[role]
            # several candidates: the most sensitive one (smallest gain) corrects this error
            name = min(names, key=lambda n: abs(gains[n]))
            if (name, role) in corrected:
                continue
            corrected.add((name, role))
            changes[name] = changes.get(name, 0.0) + gains[name] * error.of(quantity)
    return bounds.clip(model, changes)


def _weights_and_target(
    protocol: Protocol, rows: list[tuple[str, str]], errors: Mapping[str, PlaneResidual]
) -> tuple[np.ndarray, np.ndarray]:
    """Row weights (1 / tolerance) and the measured errors (mm or deg) the update explains."""
    weight = 1.0 / protocol.tolerance.scale(rows)
    target = np.array([errors[p].of(q) for p, q in rows], dtype=float)
    return weight, target


def gauss_newton_step(
    setup: RobotSetup,
    software: RobotModel,
    protocol: Protocol,
    errors: Mapping[str, PlaneResidual],
    bounds: StepBounds,
    cache: ManeuverCache = NO_CACHE,
) -> tuple[dict[str, float], float]:
    """The update and what it cannot explain: the largest predicted remaining error after the
    update, in units of the tolerance (above 1: the instrument parameters alone cannot bring
    the measurements within tolerance; some other parameter is off).

    Args:
        software: the software model the measured maneuvers were commanded with.
        errors: the latest measurement of each plane.
        cache: where the analyzer of ``software`` may already be (several calibrations of
            one setup share it); default: a new one.
    """
    _check_errors(errors)
    names = [
        n for n in protocol.identifiability.identifiable if n in protocol.instrument_parameters
    ]
    if not names:
        raise RcmcalError("the protocol has no identifiable instrument parameters to update")
    analyzer = cache.analyzer(setup, protocol.maneuver, software)
    all_rows = analyzer.sensitivity_rows()
    rows = [(p, q) for p, q in all_rows if p in errors]
    if not rows:
        raise RcmcalError("no measurement of a protocol plane to update from")
    weight, target = _weights_and_target(protocol, rows, errors)
    scale = np.array([user_scale(software, n) for n in names])
    index = [all_rows.index(r) for r in rows]

    def physical(x_user: np.ndarray) -> RobotModel:
        return software.with_deltas({n: v * s for n, v, s in zip(names, x_user, scale)})

    def predict(x_user: np.ndarray) -> np.ndarray:
        measured = analyzer.measure(physical(x_user))
        return np.array([getattr(measured[p], q) for p, q in rows])

    def jacobian(x_user: np.ndarray | None) -> np.ndarray:
        # at the software model (computed once per analyzer) for None, else at the iterate
        if x_user is None:
            return weight[:, None] * analyzer.sensitivity(names)[index]
        return weight[:, None] * analyzer.sensitivity(names, around=physical(x_user))[index]

    # the inner iterate stays within a few step bounds: beyond them the update is clipped anyway
    reach = INNER_REACH * np.array([bounds.limit(software, n) for n in names])
    x, residual = _secant_gauss_newton(lambda x: weight * (predict(x) - target), jacobian, reach)
    unexplained = float(np.max(np.abs(residual)))
    return bounds.clip(software, dict(zip(names, x.tolist()))), unexplained


def _secant_gauss_newton(
    residual_of: Callable[[np.ndarray], np.ndarray],
    jacobian: Callable[[np.ndarray | None], np.ndarray],
    reach: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Damped Gauss-Newton from 0 within ``[-reach, reach]``: ``(x, residual at x)``.

    The Jacobian at 0 (``jacobian(None)``), then secant (Broyden) updates from each step;
    re-evaluated at the iterate only when the steps stop shrinking fast (a strongly nonlinear
    model). ``x`` in the units of ``reach`` (mm or deg).
    """
    x = np.zeros(len(reach))
    with np.errstate(all="ignore"):
        residual = residual_of(x)
        jac = jacobian(None)
        previous_step = math.inf
        for _ in range(GN_ITERATIONS):
            gram = jac.T @ jac
            damping = GN_DAMPING * max(float(np.trace(gram)), 1e-12)
            try:
                step = -np.linalg.solve(gram + damping * np.eye(len(x)), jac.T @ residual)
            except np.linalg.LinAlgError:
                break
            if not np.all(np.isfinite(step)):
                break
            moved = np.clip(x + step, -reach, reach) - x
            x = x + moved
            change, residual = -residual, residual_of(x)
            change += residual
            size = float(np.max(np.abs(moved)))
            if size < GN_STEP_TOLERANCE:
                break
            if size > JACOBIAN_REFRESH_RATIO * previous_step:
                jac = jacobian(x)
            else:
                jac = jac + np.outer(change - jac @ moved, moved) / float(moved @ moved)
            previous_step = size
    return x, residual
