"""The adjust-test calibration loop: maneuver, measure, update, repeat.

The entry point is :func:`run_calibration` (or :meth:`rcmcal.calibration.plan.CalibrationPlan.run`).
Each iteration commands one pivot maneuver per plane from the current software model, asks a
:class:`~rcmcal.calibration.measure.MeasurementSource` what it measured (a rig's frames through
the segmenter and the estimator; a fast geometric model in a study), and updates the instrument
parameters (:mod:`rcmcal.calibration.update`).

Safety: every commanded trajectory is checked against the joint limits and for jumps before the
source sees it, and against the velocity and acceleration limits (the URDF's and the source's
``joint_limits``, :mod:`rcmcal.robot.limits`; maneuvers are slowed to fit them); every update
passes the safety envelope (:func:`rcmcal.calibration.safety.check_update`); a loop whose error
grows on two consecutive iterations stops. A loop that stops without converging returns the best
*verified* software model (measured in every plane, smallest error in tolerance units), never
the last one.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from rcmcal.analysis.maneuver_cache import NO_CACHE, ManeuverCache
from rcmcal.analysis.protocol import Protocol
from rcmcal.calibration.diagnosis import likely_causes, rank_candidates
from rcmcal.calibration.measure import MeasurementSource
from rcmcal.calibration.safety import (
    MAX_STEP_DEG,
    MAX_STEP_MM,
    StepBounds,
    UnsafeUpdateError,
    check_update,
)
from rcmcal.calibration.tracked import tracker_figures, tracker_words
from rcmcal.calibration.update import (
    METHODS,
    PlaneResidual,
    error_norm,
    gauss_newton_step,
    rules_update,
)
from rcmcal.errors import ManeuverError, RcmcalError
from rcmcal.robot.model import RobotModel
from rcmcal.robot.rcm import Maneuver, check_trajectory
from rcmcal.robot.setup import RobotSetup
from rcmcal.units import user_scale, user_unit

log = logging.getLogger(__name__)

DEFAULT_MAX_ITERATIONS = 6
MAX_ITERATIONS = 100
#: The most verifying repeats per plane.
MAX_REPEATS = 20
#: The Gauss-Newton loop stops when an update leaves more than this fraction of the error.
NO_PROGRESS_FRACTION = 0.9

#: Called with one line of text about the loop's progress (a maneuver done, an update made).
ReportLine = Callable[[str], None]


@dataclass(frozen=True)
class LoopSettings:
    """How the loop runs. The tolerance is the protocol's (:meth:`Protocol.with_tolerance`)."""

    method: str = "gauss-newton"
    max_iterations: int = DEFAULT_MAX_ITERATIONS
    max_step_mm: float = MAX_STEP_MM  #: bound of one update of a translation (mm)
    max_step_deg: float = MAX_STEP_DEG  #: bound of one update of a rotation (degrees)
    #: verifying maneuvers per plane of the converged model (their spread: the repeatability)
    verify_repeats: int = 1

    def __post_init__(self) -> None:
        if (
            isinstance(self.verify_repeats, bool)
            or not isinstance(self.verify_repeats, int)
            or not 1 <= self.verify_repeats <= MAX_REPEATS
        ):
            raise RcmcalError(
                f"verify_repeats must be an integer within [1, {MAX_REPEATS}], "
                f"got {self.verify_repeats!r}"
            )
        if self.method not in METHODS:
            raise RcmcalError(f"unknown method {self.method!r} ({' or '.join(METHODS)})")
        if (
            isinstance(self.max_iterations, bool)
            or not isinstance(self.max_iterations, int)
            or not 1 <= self.max_iterations <= MAX_ITERATIONS
        ):
            raise RcmcalError(
                f"max_iterations must be an integer within [1, {MAX_ITERATIONS}], "
                f"got {self.max_iterations!r}"
            )
        self.bounds  # noqa: B018 - validates the step bounds

    @property
    def bounds(self) -> StepBounds:
        return StepBounds(self.max_step_mm, self.max_step_deg)


@dataclass
class Measurement:
    """One executed maneuver and what it measured."""

    plane: str
    error: PlaneResidual
    evaluation: Mapping[str, Any]  #: the reading's details (frames, observations, ...)
    software: dict[str, float]  #: the software parameter values it was commanded with (SI)
    model: RobotModel | None = None  #: the software model it was commanded with


@dataclass
class CalibrationResult:
    """The loop's outcome. ``software`` is what may be written: the converged model, or when
    the loop stopped without converging the best verified one; ``final`` its measurements."""

    converged: bool
    method: str
    maneuvers: dict[str, int]
    iterations: list[dict[str, Any]]
    final: dict[str, PlaneResidual]
    software: RobotModel
    measurements: list[Measurement] = field(default_factory=list)
    stop_reason: str = ""
    last_software: RobotModel | None = None  #: the model of the last update (may be worse)
    #: when the instrument parameters cannot explain the errors: the ranked candidates
    diagnosis: list[dict[str, Any]] = field(default_factory=list)

    def verification(self) -> dict[str, list[Measurement]]:
        """Per plane, every maneuver measured with ``software`` (the verifying ones, repeats
        included), in order; a plane never measured with it is absent."""
        values = self.software.values
        out: dict[str, list[Measurement]] = {}
        for m in self.measurements:
            if m.software == values:
                out.setdefault(m.plane, []).append(m)
        return out


class _Stop(Exception):
    """Ends the loop early with a reason (not an error: the result says why)."""


def run_calibration(
    setup: RobotSetup,
    protocol: Protocol,
    source: MeasurementSource,
    settings: LoopSettings | None = None,
    progress: ReportLine | None = None,
    cache: ManeuverCache = NO_CACHE,
) -> CalibrationResult:
    """Calibrate the instrument parameters of ``setup`` by the ``protocol``.

    Args:
        setup: the robot; its model is the starting software model.
        protocol: the protocol (its tolerance is the stop rule and the least-squares weighting).
        source: a :class:`MeasurementSource` (``measure(plane, maneuver) -> PlaneReading`` and
            its ``joint_limits``).
        settings: method, iteration limit, step bounds.
        progress: called with one line of text per event (default: logging).
        cache: maneuvers and analyzers shared with other calibrations of ``setup`` (a study).
    """
    return CalibrationLoop(setup, protocol, source, settings, progress, cache).run()


class CalibrationLoop:
    """Runs the protocol against a measurement source (see :func:`run_calibration`)."""

    def __init__(
        self,
        setup: RobotSetup,
        protocol: Protocol,
        source: MeasurementSource,
        settings: LoopSettings | None = None,
        progress: ReportLine | None = None,
        cache: ManeuverCache = NO_CACHE,
    ) -> None:
        if not isinstance(source, MeasurementSource):
            raise TypeError(
                f"{type(source).__name__} is not a measurement source: it needs "
                "measure(plane, maneuver) and joint_limits (see rcmcal.calibration.measure)"
            )
        self.setup = setup
        self.cache = cache
        self.protocol = protocol
        self.settings = settings or LoopSettings()
        self.source = source
        self.progress = progress or (lambda text: log.info(text))
        self.plane_order = [step.plane for step in protocol.steps]
        self.software = setup.model
        self.maneuvers = {p: 0 for p in self.plane_order}
        self.iterations: list[dict[str, Any]] = []
        self.measurements: list[Measurement] = []
        self.diagnosis: list[dict[str, Any]] = []
        self.joint_limits = source.joint_limits  # a rig's; None: the URDF's only

    # -- one maneuver --------------------------------------------------------------------

    def _maneuver(self, plane: str) -> Maneuver:
        controller = self.setup.controller(model=self.software)
        spec = self.setup.plane_spec(plane)
        s = self.protocol.maneuver
        return self.cache.maneuver(
            controller,
            plane,
            spec.normal,
            amplitude_rad=math.radians(s.amplitude_deg),
            repetitions=s.repetitions,
            samples_per_cycle=s.samples_per_cycle,
            joint_limits=self.joint_limits,
        )

    def measure(self, plane: str) -> Measurement:
        """Command one maneuver in ``plane`` with the current software model and measure it."""
        try:
            maneuver = self._maneuver(plane)
            check_trajectory(
                self.software, maneuver.joint_names, maneuver.q, maneuver.times_s, self.joint_limits
            )
        except ManeuverError as exc:
            if self.software.values == self.setup.model.values:
                raise  # the starting model cannot pivot: bad input, nothing to fall back on
            raise _Stop(f"the updated model cannot pivot in plane {plane} ({exc})") from None
        self.progress(
            f"plane {plane} maneuver {self.maneuvers[plane] + 1}: pivoting +-"
            f"{self.protocol.maneuver.amplitude_deg:g} deg, {len(maneuver.q)} samples ..."
        )
        reading = self.source.measure(plane, maneuver)
        self.maneuvers[plane] += 1
        error = PlaneResidual(
            reading.rcm_to_tip_mm - self.protocol.rcm_distance_mm, reading.deviation_deg
        )
        m = Measurement(plane, error, reading.details, dict(self.software.values), self.software)
        self.measurements.append(m)
        used = reading.details.get("frames_used")
        frames = f" ({used}/{reading.details.get('frames')} frames)" if used is not None else ""
        depth = reading.details.get("depth_correction")
        if depth:
            frames += f", needle {depth['depth_mm']:+.2f} mm off the board (camera {depth['from_camera']})"
        tracked = tracker_figures(reading.details)
        frames += f"; {tracker_words(tracked)}" if tracked else ""
        self.progress(
            f"plane {plane} maneuver {self.maneuvers[plane]}: position error "
            f"{error.position_error_mm:+.3f} mm, deviation {error.deviation_deg:+.3f} deg{frames}"
        )
        if not error.finite:
            self._record(plane, m, {})
            raise _Stop(f"the measurement of plane {plane} is not a number")
        return m

    def _ok(self, error: PlaneResidual) -> bool:
        return self._norm(error) < 1.0

    def _norm(self, error: PlaneResidual) -> float:
        return error_norm(error, self.protocol)

    def _record(self, plane: str, m: Measurement, updates: Mapping[str, float]) -> None:
        self.iterations.append(
            {
                "plane": plane,
                "position_error_mm": m.error.position_error_mm,
                "deviation_deg": m.error.deviation_deg,
                "updates": {self.protocol.display(n): v for n, v in updates.items()},
            }
        )
        budget = m.evaluation.get("uncertainty")
        if budget:
            self.iterations[-1]["uncertainty"] = budget
        depth = m.evaluation.get("depth_correction")
        if depth:  # measured through the other plane's camera, and corrected for
            self.iterations[-1]["needle_depth_mm"] = depth["depth_mm"]
        tracked = tracker_figures(m.evaluation)
        if tracked:  # the 3-D RCM, its scatter and the out-of-plane motion (mm, deg)
            self.iterations[-1]["tracker"] = tracked

    def _apply(self, updates: Mapping[str, float]) -> None:
        """Verify ``updates`` with the safety envelope, then make them the software model."""
        try:
            software = check_update(
                self.software,
                updates,
                self.settings.bounds,
                self.protocol.instrument_parameters,
                self.protocol.display,
            )
        except UnsafeUpdateError as exc:
            raise _Stop(str(exc)) from None
        if updates:
            text = ", ".join(
                f"{self.protocol.display(n)} {v:+.3f} {user_unit(self.software, n)}"
                for n, v in updates.items()
            )
            self.progress(f"  update: {text}")
        self.software = software

    # -- the loops -----------------------------------------------------------------------

    def run(self) -> CalibrationResult:
        try:
            if self.settings.method == "gauss-newton":
                return self._run_gauss_newton()
            return self._run_rules()
        except _Stop as stop:
            return self._stopped({}, str(stop))

    def _latest(self) -> dict[str, Measurement]:
        return {plane: self.measure(plane) for plane in self.plane_order}

    def _converged(self, latest: Mapping[str, Measurement]) -> CalibrationResult:
        for plane, m in latest.items():
            self._record(plane, m, {})
        for plane in latest:  # the repeats of the verifying maneuver, for the repeatability
            for _ in range(self.settings.verify_repeats - 1):
                self._record(plane, self.measure(plane), {})
                self.iterations[-1]["repeat"] = True
        return self._result(True, {p: m.error for p, m in latest.items()}, "within tolerance")

    def _run_gauss_newton(self) -> CalibrationResult:
        latest = self._latest()
        history: list[float] = [max(self._norm(m.error) for m in latest.values())]
        for _ in range(self.settings.max_iterations):
            if all(self._ok(m.error) for m in latest.values()):
                return self._converged(latest)
            errors = {p: m.error for p, m in latest.items()}
            updates, unexplained = gauss_newton_step(
                self.setup, self.software, self.protocol, errors, self.settings.bounds, self.cache
            )
            for index, (plane, m) in enumerate(latest.items()):
                self._record(plane, m, updates if index == 0 else {})
            self._apply(updates)
            latest = self._latest()
            history.append(max(self._norm(m.error) for m in latest.values()))
            if all(self._ok(m.error) for m in latest.values()):
                continue  # recorded and returned at the top of the loop
            reason = self._gauss_newton_stop(history, unexplained, latest)
            if reason:
                return self._stopped(latest, reason)
        if all(self._ok(m.error) for m in latest.values()):
            return self._converged(latest)
        return self._stopped(latest, "iteration limit reached")

    def _gauss_newton_stop(
        self, history: list[float], unexplained: float, latest: Mapping[str, Measurement]
    ) -> str:
        if _grew_twice(history):
            return "the error grew on two consecutive iterations"
        if unexplained > 1.0:
            errors = {p: m.error for p, m in latest.items()}
            self.diagnosis = rank_candidates(
                self.protocol, errors, model=self.setup.model, accuracy=self.setup.spec.arm_accuracy
            )
            suspects = [" + ".join(c["parameters"]) for c in self.diagnosis[:2]] or likely_causes(
                self.protocol, errors
            )
            hint = (
                f"; the remaining error looks like {' or '.join(suspects)}"
                if suspects
                else " (see the protocol's identifiability.observed_by)"
            )
            return (
                f"the instrument parameters cannot explain the measurements (their best fit "
                f"leaves {unexplained:.1f} x the tolerance): a parameter outside the protocol "
                f"is off{hint}"
            )
        if history[-1] > NO_PROGRESS_FRACTION * history[-2]:
            return "no progress: the update did not reduce the error"
        return ""

    def _run_rules(self) -> CalibrationResult:
        final: dict[str, PlaneResidual] = {}
        for plane in self.plane_order:
            m, reason = self._rules_plane(plane)
            final[plane] = m.error
            if reason:
                self.progress(f"stopped in plane {plane}: {reason}")
                return self._result(False, final, reason)
        # a later plane's update may disturb an earlier plane: verify them again
        for plane in self.plane_order[:-1]:
            if self._changed_since(plane):
                m = self.measure(plane)
                self._record(plane, m, {})
                final[plane] = m.error
        ok = all(self._ok(e) for e in final.values())
        if ok:
            for plane in self.plane_order:
                for _ in range(self.settings.verify_repeats - 1):
                    self._record(plane, self.measure(plane), {})
                    self.iterations[-1]["repeat"] = True
        return self._result(
            ok, final, "within tolerance" if ok else "an earlier plane left its tolerance"
        )

    def _rules_plane(self, plane: str) -> tuple[Measurement, str]:
        """Adjust one plane until within tolerance: its last measurement and a stop reason."""
        m = self.measure(plane)
        history = [self._norm(m.error)]
        iterations = 0
        while not self._ok(m.error):
            if iterations >= self.settings.max_iterations:
                self._record(plane, m, {})
                return m, "iteration limit reached"
            updates = rules_update(
                self.protocol, plane, m.error, self.settings.bounds, self.software
            )
            self._record(plane, m, updates)
            self._apply(updates)
            iterations += 1
            m = self.measure(plane)
            history.append(self._norm(m.error))
            if _grew_twice(history):
                self._record(plane, m, {})
                return m, "the error grew on two consecutive iterations"
        self._record(plane, m, {})
        return m, ""

    def _changed_since(self, plane: str) -> bool:
        last = next(m for m in reversed(self.measurements) if m.plane == plane)
        return last.software != self.software.values

    # -- results -------------------------------------------------------------------------

    def _best_verified(self) -> tuple[RobotModel, dict[str, PlaneResidual]] | None:
        """The software model measured in every plane with the smallest error (tolerance
        units), and those measurements; None when no model was measured in every plane."""
        states: dict[tuple, dict[str, Measurement]] = {}
        for m in self.measurements:
            states.setdefault(tuple(sorted(m.software.items())), {})[m.plane] = m
        best = None
        for by_plane in states.values():
            if set(by_plane) != set(self.plane_order):
                continue
            norm = max(self._norm(m.error) for m in by_plane.values())
            if best is None or norm < best[0]:
                best = (norm, by_plane)
        if best is None:
            return None
        by_plane = best[1]
        model = next(iter(by_plane.values())).model
        return model, {p: by_plane[p].error for p in self.plane_order}

    def _result(
        self, converged: bool, final: dict[str, PlaneResidual], reason: str
    ) -> CalibrationResult:
        software = self.software
        if not converged:
            best = self._best_verified()
            model, final = best if best else (self.setup.model, final)
            if model is not None and model.values != self.software.values:
                software = model
                reason += (
                    "; the output holds the best verified parameters, not the last update"
                    if best
                    else "; the output holds the starting parameters (none verified in every plane)"
                )
        return CalibrationResult(
            converged,
            self.settings.method,
            dict(self.maneuvers),
            self.iterations,
            final,
            software,
            self.measurements,
            reason,
            self.software,
            self.diagnosis,
        )

    def _stopped(self, latest: Mapping[str, Measurement], reason: str) -> CalibrationResult:
        for plane, m in latest.items():
            self._record(plane, m, {})
        self.progress(f"stopped: {reason}")
        final = {p: m.error for p, m in latest.items()}
        if not final:
            final = {m.plane: m.error for m in self.measurements}
        return self._result(False, final, reason)


def _grew_twice(history: list[float]) -> bool:
    return len(history) >= 3 and history[-1] > history[-2] > history[-3]


def parameter_table(
    setup: RobotSetup, software: RobotModel, names: Sequence[str]
) -> dict[str, dict]:
    """``{display name: {nominal, calibrated, unit}}`` in mm or degrees; nominal is the
    setup's (starting) software model."""
    table = {}
    for name in names:
        scale = user_scale(software, name)
        table[setup.display(name)] = {
            "nominal": setup.model.values[name] / scale,
            "calibrated": software.values[name] / scale,
            "unit": user_unit(software, name),
        }
    return table
