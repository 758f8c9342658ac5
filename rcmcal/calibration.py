"""The adjust-test calibration loop: maneuver, measure from frames, update, repeat.

A driver session has two parts a lab can supply separately:

- ``robot``: a :class:`RobotDriver`, ``execute(joint_names, times_s, q)``: moves the robot
  along a joint trajectory (rad or m per joint), returning when the motion is done;
- ``cameras``: a :class:`FrameSource`, ``start(plane)`` before the motion, ``stop()`` after it
  returns the frames captured in between (in order), and ``pixel_size_mm(plane)``.

The loop never looks at the physical robot's parameters: only frames. Safety: every commanded
trajectory is checked against the joint limits and for jumps before the driver sees it; an
update is bounded (:data:`rcmcal.update.MAX_STEP_MM`); a loop whose error grows on two
consecutive iterations stops (exit code 1).
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from rcmcal.analysis import user_scale, user_unit
from rcmcal.errors import RcmcalError
from rcmcal.rcm import Maneuver, check_trajectory
from rcmcal.robot import RobotModel
from rcmcal.robot_setup import RobotSetup
from rcmcal.update import (
    MAX_STEP_DEG,
    MAX_STEP_MM,
    PlaneError,
    analysis_settings,
    apply_changes,
    error_norm,
    gauss_newton_step,
    rules_update,
    within_tolerance,
)

log = logging.getLogger(__name__)

DEFAULT_MAX_ITERATIONS = 6
#: The Gauss-Newton loop stops when an update leaves more than this fraction of the error.
NO_PROGRESS_FRACTION = 0.9


class RobotDriver(Protocol):
    def execute(self, joint_names: Sequence[str], times_s: np.ndarray, q: np.ndarray) -> None: ...


class FrameSource(Protocol):
    def start(self, plane: str) -> None: ...

    def stop(self) -> list[np.ndarray]: ...

    def pixel_size_mm(self, plane: str) -> float: ...


class DriverSession(Protocol):
    robot: RobotDriver
    cameras: FrameSource


@dataclass
class LoopSettings:
    method: str = "gauss-newton"
    tolerance_mm: float = 0.5
    tolerance_deg: float = 1.0
    max_iterations: int = DEFAULT_MAX_ITERATIONS
    max_step_mm: float = MAX_STEP_MM
    max_step_deg: float = MAX_STEP_DEG
    segmenter: str = "opencv"


@dataclass
class Measurement:
    """One executed maneuver and what the frames said."""

    plane: str
    error: PlaneError
    evaluation: dict[str, Any]
    software: dict[str, float]  #: the software parameter values it was commanded with (SI)


@dataclass
class CalibrationResult:
    converged: bool
    method: str
    maneuvers: dict[str, int]
    iterations: list[dict[str, Any]]
    final: dict[str, PlaneError]
    software: RobotModel
    measurements: list[Measurement] = field(default_factory=list)
    stop_reason: str = ""


Progress = Callable[[str], None]


class CalibrationLoop:
    """Runs the protocol against a driver session."""

    def __init__(
        self,
        setup: RobotSetup,
        protocol: Mapping[str, Any],
        session: DriverSession,
        settings: LoopSettings,
        progress: Progress | None = None,
    ) -> None:
        if settings.method not in ("gauss-newton", "rules"):
            raise RcmcalError(f"unknown method {settings.method!r} (gauss-newton or rules)")
        if settings.max_iterations < 1:
            raise RcmcalError("--max-iterations must be at least 1")
        self.setup = setup
        self.protocol = protocol
        self.session = session
        self.settings = settings
        self.progress = progress or (lambda text: log.info(text))
        self.plane_order = [step["plane"] for step in protocol["steps"]]
        self.maneuver_settings = analysis_settings(protocol)
        self.software = setup.model
        self.maneuvers = {p: 0 for p in self.plane_order}
        self.iterations: list[dict[str, Any]] = []
        self.measurements: list[Measurement] = []

    # -- one maneuver --------------------------------------------------------------------

    def _maneuver(self, plane: str) -> Maneuver:
        controller = self.setup.controller(model=self.software)
        spec = self.setup.plane_spec(plane)
        s = self.maneuver_settings
        import math

        return controller.maneuver(
            plane,
            spec.normal,
            amplitude_rad=math.radians(s.amplitude_deg),
            repetitions=s.repetitions,
            samples_per_cycle=s.samples_per_cycle,
        )

    def measure(self, plane: str) -> Measurement:
        """Command one maneuver in ``plane`` with the current software model and evaluate it."""
        from rcmcal.vision.evaluate import evaluate_frames

        maneuver = self._maneuver(plane)
        check_trajectory(self.software, maneuver.joint_names, maneuver.q)  # before anything moves
        cameras, robot = self.session.cameras, self.session.robot
        self.progress(
            f"plane {plane} maneuver {self.maneuvers[plane] + 1}: pivoting +-"
            f"{self.maneuver_settings.amplitude_deg:g} deg, {len(maneuver.q)} samples ..."
        )
        cameras.start(plane)
        robot.execute(maneuver.joint_names, maneuver.times_s, maneuver.q)
        frames = cameras.stop()
        self.maneuvers[plane] += 1
        evaluation = evaluate_frames(
            frames,
            pixel_size_mm=cameras.pixel_size_mm(plane),
            needle_length_mm=self.setup.needle_length_m * 1e3,
            segmenter=self.settings.segmenter,
            include_observations=True,
        )
        error = PlaneError(
            evaluation["rcm_to_tip_mm"] - self.setup.rcm_distance_m * 1e3,
            evaluation["deviation_deg"],
        )
        m = Measurement(plane, error, evaluation, dict(self.software.values))
        self.measurements.append(m)
        self.progress(
            f"plane {plane} maneuver {self.maneuvers[plane]}: position error "
            f"{error.position_error_mm:+.3f} mm, deviation {error.deviation_deg:+.3f} deg "
            f"({evaluation['frames_used']}/{evaluation['frames']} frames)"
        )
        return m

    def _ok(self, error: PlaneError) -> bool:
        return within_tolerance(error, self.settings.tolerance_mm, self.settings.tolerance_deg)

    def _norm(self, error: PlaneError) -> float:
        return error_norm(error, self.settings.tolerance_mm, self.settings.tolerance_deg)

    def _record(self, plane: str, m: Measurement, updates: Mapping[str, float]) -> None:
        self.iterations.append(
            {
                "plane": plane,
                "position_error_mm": m.error.position_error_mm,
                "deviation_deg": m.error.deviation_deg,
                "updates": {self.setup.display(n): v for n, v in updates.items()},
            }
        )

    def _apply(self, updates: Mapping[str, float]) -> None:
        if updates:
            text = ", ".join(
                f"{self.setup.display(n)} {v:+.3f} {user_unit(self.software, n)}"
                for n, v in updates.items()
            )
            self.progress(f"  update: {text}")
        self.software = apply_changes(self.software, updates)

    # -- the loops -----------------------------------------------------------------------

    def run(self) -> CalibrationResult:
        if self.settings.method == "gauss-newton":
            return self._run_gauss_newton()
        return self._run_rules()

    def _result(
        self, converged: bool, final: dict[str, PlaneError], reason: str
    ) -> CalibrationResult:
        return CalibrationResult(
            converged,
            self.settings.method,
            dict(self.maneuvers),
            self.iterations,
            final,
            self.software,
            self.measurements,
            reason,
        )

    def _run_gauss_newton(self) -> CalibrationResult:
        latest = {plane: self.measure(plane) for plane in self.plane_order}
        history: list[float] = [max(self._norm(m.error) for m in latest.values())]
        for _ in range(self.settings.max_iterations):
            if all(self._ok(m.error) for m in latest.values()):
                for plane, m in latest.items():
                    self._record(plane, m, {})
                return self._result(
                    True, {p: m.error for p, m in latest.items()}, "within tolerance"
                )
            updates, unexplained = gauss_newton_step(
                self.setup,
                self.software,
                self.protocol,
                {p: m.error for p, m in latest.items()},
                self.settings.max_step_mm,
                self.settings.max_step_deg,
            )
            for index, (plane, m) in enumerate(latest.items()):
                self._record(plane, m, updates if index == 0 else {})
            self._apply(updates)
            latest = {plane: self.measure(plane) for plane in self.plane_order}
            history.append(max(self._norm(m.error) for m in latest.values()))
            if all(self._ok(m.error) for m in latest.values()):
                continue  # recorded and returned at the top of the loop
            if _grew_twice(history):
                return self._stopped(latest, "the error grew on two consecutive iterations")
            if unexplained > 1.0:
                suspects = likely_causes(self.protocol, {p: m.error for p, m in latest.items()})
                hint = (
                    f"; the remaining error looks like {' or '.join(suspects)}"
                    if suspects
                    else " (see the protocol's identifiability.observed_by)"
                )
                return self._stopped(
                    latest,
                    f"the instrument parameters cannot explain the measurements (their best fit "
                    f"leaves {unexplained:.1f} x the tolerance): a parameter outside the protocol "
                    f"is off{hint}",
                )
            if history[-1] > NO_PROGRESS_FRACTION * history[-2]:
                return self._stopped(latest, "no progress: the update did not reduce the error")
        if all(self._ok(m.error) for m in latest.values()):
            for plane, m in latest.items():
                self._record(plane, m, {})
            return self._result(True, {p: m.error for p, m in latest.items()}, "within tolerance")
        for plane, m in latest.items():
            self._record(plane, m, {})
        return self._result(
            False, {p: m.error for p, m in latest.items()}, "iteration limit reached"
        )

    def _run_rules(self) -> CalibrationResult:
        final: dict[str, PlaneError] = {}
        for plane in self.plane_order:
            m = self.measure(plane)
            history = [self._norm(m.error)]
            iterations = 0
            while not self._ok(m.error):
                if iterations >= self.settings.max_iterations:
                    self._record(plane, m, {})
                    final[plane] = m.error
                    return self._finish_rules(final, plane, "iteration limit reached")
                updates = rules_update(
                    self.setup,
                    self.protocol,
                    plane,
                    m.error,
                    self.settings.max_step_mm,
                    self.settings.max_step_deg,
                )
                self._record(plane, m, updates)
                self._apply(updates)
                iterations += 1
                m = self.measure(plane)
                history.append(self._norm(m.error))
                if _grew_twice(history):
                    final[plane] = m.error
                    self._record(plane, m, {})
                    return self._finish_rules(
                        final, plane, "the error grew on two consecutive iterations"
                    )
            self._record(plane, m, {})
            final[plane] = m.error
        # a later plane's update may disturb an earlier plane: verify them again
        for plane in self.plane_order[:-1]:
            if self._changed_since(plane):
                m = self.measure(plane)
                self._record(plane, m, {})
                final[plane] = m.error
        ok = all(self._ok(e) for e in final.values())
        return self._result(
            ok, final, "within tolerance" if ok else "an earlier plane left its tolerance"
        )

    def _changed_since(self, plane: str) -> bool:
        last = next(m for m in reversed(self.measurements) if m.plane == plane)
        return last.software != self.software.values

    def _finish_rules(
        self, final: dict[str, PlaneError], plane: str, reason: str
    ) -> CalibrationResult:
        self.progress(f"stopped in plane {plane}: {reason}")
        return self._result(False, final, reason)

    def _stopped(self, latest: Mapping[str, Measurement], reason: str) -> CalibrationResult:
        for plane, m in latest.items():
            self._record(plane, m, {})
        self.progress(f"stopped: {reason}")
        return self._result(False, {p: m.error for p, m in latest.items()}, reason)


#: A non-instrument parameter "looks like" the remaining error when its sensitivity column,
#: outside the instrument parameters' span, is this parallel to it (cosine).
SUSPECT_COSINE = 0.95


def likely_causes(
    protocol: Mapping[str, Any], errors: Mapping[str, PlaneError], most: int = 3
) -> list[str]:
    """Named non-instrument parameters whose effect (from the protocol's sensitivity matrix,
    outside the span of the instrument parameters) matches the remaining error's pattern."""
    sens = protocol["sensitivity"]
    rows = [(r["plane"], r["quantity"]) for r in sens["rows"]]
    names = sens["parameters"]
    matrix = np.array(sens["matrix"], dtype=float)
    keep = [i for i, (plane, _) in enumerate(rows) if plane in errors]
    tol = protocol["tolerance"]
    scale = np.array(
        [tol["position_mm"] if q == "position_mm" else tol["deviation_deg"] for _, q in rows]
    )[keep]
    matrix = matrix[keep] / scale[:, None]
    residual = (
        np.array(
            [
                errors[p].position_error_mm if q == "position_mm" else errors[p].deviation_deg
                for p, q in (rows[i] for i in keep)
            ]
        )
        / scale
    )
    instrument = {p["name"] for p in protocol["parameters"] if p["instrument"]}
    aliased = {p["name"] for p in protocol["parameters"] if p["name"] != p["urdf_parameter"]}
    inst_cols = matrix[:, [j for j, n in enumerate(names) if n in instrument]]
    basis = (
        np.linalg.svd(inst_cols, full_matrices=False)[0]
        if inst_cols.size
        else np.zeros((len(keep), 0))
    )
    project = lambda v: v - basis @ (basis.T @ v)  # noqa: E731
    r = project(residual)
    if np.linalg.norm(r) < 1e-9:
        return []
    scores = []
    for j, name in enumerate(names):
        if name in instrument:
            continue
        c = project(matrix[:, j])
        norm = np.linalg.norm(c)
        if norm > 1e-9:
            cosine = abs(float(c @ r)) / (norm * np.linalg.norm(r))
            if cosine >= SUSPECT_COSINE:
                scores.append((name not in aliased, -cosine, name))
    return [name for _, _, name in sorted(scores)[:most]]


def _grew_twice(history: list[float]) -> bool:
    return len(history) >= 3 and history[-1] > history[-2] > history[-3]


def parameter_table(
    setup: RobotSetup, software: RobotModel, names: Sequence[str]
) -> dict[str, dict]:
    """``{display name: {nominal, calibrated, unit}}`` in mm or degrees."""
    table = {}
    for name in names:
        scale = user_scale(software, name)
        table[setup.display(name)] = {
            "nominal": setup.model.values[name] / scale,
            "calibrated": software.values[name] / scale,
            "unit": user_unit(software, name),
        }
    return table
