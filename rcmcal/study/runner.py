"""The one adapter into the calibration API: one study sample = one unchanged calibration.

Everything the study needs from the loop, the protocol and the simulation goes through this
module (see docs/study.md, "The seam"), so a change of that API is re-pointed here alone:

- :func:`load_context` builds the robot setup from the protocol document
  (:func:`rcmcal.robot.resolve.resolve_declared`), once per worker process;
- :func:`run_sample` draws the seed's assembly, builds the simulated physical robot
  (:class:`rcmcal.sim.world.SimulatedSession`) and runs
  :func:`rcmcal.calibration.run_calibration` unchanged, with its measurement source:
  ``render`` measures the session's cameras through the one frame-measurement source
  (:meth:`rcmcal.drivers.rig_session.RigMeasurement.of_session`, not spooled) and the image
  pipeline with the segmenter it is given (exactly what ``rcmcal calibrate --perturb ...
  --noise-seed SEED`` runs); ``fast`` is
  :class:`FastMeasurement`, the loop's geometric source
  (:class:`~rcmcal.calibration.GeometricMeasurement`) with the fitted noise and bias of
  :class:`~rcmcal.study.fast_model.FastModel` added;
- the true final residuals come from the hidden physical robot, as ``calibrate``'s report.

Maneuvers and analyzers are cached per software model (the context's
:class:`~rcmcal.analysis.maneuver_cache.ManeuverCache`, passed to every calibration): every
sample's first maneuvers and first update run the same nominal model, so their inverse
kinematics is solved once per worker. Units: mm and degrees in rows, SI inside.
"""

from __future__ import annotations

import hashlib
import json
import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace
from functools import cached_property
from typing import Any

import numpy as np

from rcmcal.analysis.analyzer import (
    DEFAULT_TOLERANCE_DEG,
    DEFAULT_TOLERANCE_MM,
    Tolerance,
    analyse,
)
from rcmcal.analysis.maneuver_cache import ManeuverCache
from rcmcal.analysis.protocol import Protocol, declared_robot
from rcmcal.analysis.protocol import build_protocol as protocol_of
from rcmcal.analysis.protocol_io import (
    dump_yaml,
    load_protocol,
    parse_protocol,
    protocol_document,
)
from rcmcal.calibration import (
    MAX_STEP_DEG,
    MAX_STEP_MM,
    CalibrationResult,
    GeometricMeasurement,
    LoopSettings,
    MeasurementSource,
    PlaneReading,
    run_calibration,
)
from rcmcal.calibration.loop import DEFAULT_MAX_ITERATIONS
from rcmcal.drivers.rig_session import RigMeasurement
from rcmcal.errors import RcmcalError
from rcmcal.robot.model import RobotModel
from rcmcal.robot.rcm import Maneuver
from rcmcal.robot.resolve import resolve_declared, resolve_robot
from rcmcal.robot.setup import RobotSetup
from rcmcal.robot.spec import RobotSpec
from rcmcal.sim.scene import CAMERA_HEIGHT, CAMERA_PIXEL_SIZE_MM, CAMERA_WIDTH, CameraSettings
from rcmcal.sim.world import SimulatedSession
from rcmcal.study.contributors import largest_contributor
from rcmcal.study.fast_model import FastModel, from_document
from rcmcal.study.tolerances import Assembly, ParameterTolerance, draw_assembly, parse_tolerances
from rcmcal.vision.segment import Segmenter

MODELS = ("fast", "render")
#: Failure causes (a row's ``cause``); ``none`` for a success.
CAUSES = (
    "diverged",
    "unexplained_error",
    "iteration_limit",
    "no_progress",
    "earlier_plane",
    "false_convergence",
    "error",
)


@dataclass(frozen=True)
class StudyConfig:
    """Everything a worker needs to run any sample (plain data: it travels to the cluster).

    Attributes:
        robot: the ``ROBOT`` argument (registered name, URDF path or YAML robot spec).
        urdf: its URDF as the study's edge found it (:func:`build_protocol`'s setup:
            ``setup.spec.urdf``); the workers load it (it must exist there too).
        protocol: the protocol document (mm/deg), as ``rcmcal protocol`` writes it.
        tolerances: the tolerance document (:func:`rcmcal.study.tolerances.to_document`).
        model: ``fast`` or ``render``.
        fast_model: the fast-model document (its fitted constants).
        method, tolerance_mm, tolerance_deg, max_iterations, max_step_mm, max_step_deg:
            the loop's settings, as ``rcmcal calibrate`` takes them (mm, deg).
        width, height, pixel_size_mm, segmenter: the simulated cameras (``render`` only).
    """

    robot: str
    urdf: str
    protocol: Mapping[str, Any]
    tolerances: Mapping[str, Any]
    model: str = "fast"
    fast_model: Mapping[str, Any] | None = None
    method: str = "gauss-newton"
    tolerance_mm: float = DEFAULT_TOLERANCE_MM
    tolerance_deg: float = DEFAULT_TOLERANCE_DEG
    max_iterations: int = DEFAULT_MAX_ITERATIONS
    max_step_mm: float = MAX_STEP_MM
    max_step_deg: float = MAX_STEP_DEG
    width: int = CAMERA_WIDTH
    height: int = CAMERA_HEIGHT
    pixel_size_mm: float = CAMERA_PIXEL_SIZE_MM
    segmenter: str = "opencv"

    @cached_property
    def key(self) -> str:
        """A digest of the whole configuration (worker-side context cache key)."""
        text = json.dumps({f.name: getattr(self, f.name) for f in fields(self)}, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


def protocol_digest(protocol: Mapping[str, Any]) -> str:
    """A digest of a protocol document: a resumed study must use the same one."""
    return hashlib.sha256(json.dumps(protocol, sort_keys=True).encode()).hexdigest()[:16]


# -- the robot and its protocol ----------------------------------------------------------


def build_protocol(
    robot: str,
    protocol_file: str | None,
    tolerance_mm: float,
    tolerance_deg: float,
    registered: Mapping[str, RobotSpec],
) -> tuple[dict[str, Any], RobotSetup]:
    """The protocol document (loaded, else analysed now, as ``calibrate`` does) with the
    study's tolerance, and the setup the workers will build from it (``registered``: the
    registered robots, where ``robot`` is looked up). A document, not a :class:`Protocol`:
    it travels to the workers as plain data."""
    tolerance = Tolerance(tolerance_mm, tolerance_deg)
    if protocol_file:
        protocol = load_protocol(protocol_file).with_tolerance(tolerance)
        setup = resolve_declared(declared_robot(protocol), robot, registered)
    else:
        analysed = resolve_robot(robot, registered)
        protocol = protocol_of(analyse(analysed, tolerance=tolerance), tolerance)
        # the workers' setup, from the protocol, on the model already loaded
        setup = resolve_declared(declared_robot(protocol), robot, registered, analysed.model)
        # the protocol does not carry the arm's class: the spec's, for the default tolerances
        spec = replace(setup.spec, arm_accuracy=analysed.spec.arm_accuracy)
        setup = replace(setup, spec=spec)
    document = json.loads(json.dumps(protocol_document(protocol)))
    return document, setup


def typed_protocol(document: Mapping[str, Any]) -> Protocol:
    """The :class:`Protocol` of a study's protocol document."""
    return parse_protocol(dict(document), "the study's protocol")


def dump_protocol(protocol: Mapping[str, Any]) -> str:
    return dump_yaml(typed_protocol(protocol))


@dataclass
class Context:
    """A worker's prepared study: setup, tolerances and fast model (built once per config),
    and the maneuvers and analyzers its samples share."""

    config: StudyConfig
    setup: RobotSetup
    protocol: Protocol
    tolerances: list[ParameterTolerance]
    fast_model: FastModel | None
    cache: ManeuverCache = field(default_factory=ManeuverCache)


_CONTEXTS: dict[str, Context] = {}


def load_context(config: StudyConfig) -> Context:
    """The prepared context of ``config``, cached per process."""
    key = config.key
    if key not in _CONTEXTS:
        protocol = typed_protocol(config.protocol)
        setup = resolve_declared(declared_robot(protocol), config.urdf, {})
        tolerances = parse_tolerances(setup, config.tolerances)
        fast = from_document(config.fast_model) if config.model == "fast" else None
        _CONTEXTS.clear()  # one study at a time per worker
        _CONTEXTS[key] = Context(config, setup, protocol, tolerances, fast)
    return _CONTEXTS[key]


# -- the measurement source --------------------------------------------------------------


class FastMeasurement(GeometricMeasurement):
    """The fast measurement source: the exact needle geometry of the hidden physical robot
    through the loop's estimator, plus the fast model's gain, bias, per-calibration offset and
    per-maneuver noise (fitted from rendered frames, :mod:`rcmcal.study.fit`)."""

    def __init__(
        self,
        setup: RobotSetup,
        physical: RobotModel,
        model: FastModel,
        rng: np.random.Generator,
    ) -> None:
        super().__init__(setup, physical)
        self.model, self.rng = model, rng
        self.offsets = {p: model.sample_offsets(p, rng) for p in self.planes}

    def measure(self, plane: str, maneuver: Maneuver) -> PlaneReading:
        exact = super().measure(plane, maneuver)
        rcm_to_tip_mm, deviation_deg = self.model.measure(
            plane, exact.rcm_to_tip_mm, exact.deviation_deg, self.rng, self.offsets[plane]
        )
        frames = len(maneuver.q)
        details = {"frames": frames, "frames_used": frames, "model": "fast"}
        return PlaneReading(rcm_to_tip_mm, deviation_deg, details)


def make_session(context: Context, seed: int, deltas: Mapping[str, float]) -> SimulatedSession:
    """The simulated physical robot and cameras of one sample (``look_seed`` = seed, as the
    ``sim`` driver of ``rcmcal calibrate --noise-seed SEED`` builds them)."""
    c = context.config
    cameras = CameraSettings(c.width, c.height, c.pixel_size_mm, look_seed=seed)
    return SimulatedSession(context.setup, dict(deltas), cameras)


def calibrate_sample(
    context: Context, seed: int, segmenter: Segmenter | None = None
) -> tuple[Assembly, SimulatedSession, CalibrationResult]:
    """Run the loop for ``seed``: (assembly, session, result), maneuvers shared with the
    context's other samples. The ``render`` model measures the frames with ``segmenter``
    (the instance of ``config.segmenter``)."""
    c = context.config
    assembly = draw_assembly(context.tolerances, seed)
    session = make_session(context, seed, assembly.deltas)
    settings = LoopSettings(c.method, c.max_iterations, c.max_step_mm, c.max_step_deg)
    source: MeasurementSource
    if c.model == "fast":
        rng = np.random.default_rng([seed, 1])
        source = FastMeasurement(context.setup, session.truth(), context.fast_model, rng)
    elif segmenter is None:
        raise RcmcalError(f"the render model needs the segmenter {c.segmenter!r}, not given")
    else:
        source = RigMeasurement.of_session(session, context.setup.needle_length_m * 1e3, segmenter)
    result = run_calibration(
        context.setup, context.protocol, source, settings, lambda text: None, context.cache
    )
    return assembly, session, result


def cause_of(stop_reason: str) -> str:
    """The failure cause of a loop's stop reason (``none`` when it converged)."""
    reason = stop_reason.lower()
    for needle, cause in (
        ("within tolerance", "none"),
        ("iteration limit", "iteration_limit"),
        ("grew", "diverged"),
        ("cannot explain", "unexplained_error"),
        ("no progress", "no_progress"),
        ("earlier plane", "earlier_plane"),
    ):
        if needle in reason:
            return cause
    return "error"


def true_residuals(
    context: Context, software: RobotModel, physical: RobotModel
) -> dict[str, tuple[float, float]]:
    """The hidden physical robot's errors under the final software: {plane: (mm, deg)}."""
    analyzer = context.cache.analyzer(context.setup, context.protocol.maneuver, software)
    return {p: (m.position_mm, m.deviation_deg) for p, m in analyzer.measure(physical).items()}


def sample_columns(config: StudyConfig) -> list[str]:
    """The header of ``config``'s samples table: the keys of each :func:`run_sample` row, in
    order (a resumed study's table must have exactly these)."""
    planes = [s["plane"] for s in config.protocol["steps"]]
    columns = ["seed", "success", "converged", "cause", "stop_reason", "cause_parameter"]
    columns += [f"maneuvers_{p}" for p in planes]
    for p in planes:
        columns += [f"true_position_mm_{p}", f"true_deviation_deg_{p}"]
    columns += [f"drawn_{t.name}_{t.unit}" for t in load_context(config).tolerances]
    return [*columns, "elapsed_s"]


def run_sample(
    config: StudyConfig, seed: int, segmenter: Segmenter | None = None
) -> dict[str, Any]:
    """One study sample: its row (seed, outcome, cause, maneuvers, residuals, drawn errors);
    ``segmenter``: the ``render`` model's."""
    start = time.perf_counter()
    context = load_context(config)
    planes = [s["plane"] for s in config.protocol["steps"]]
    assembly = draw_assembly(context.tolerances, seed)
    row: dict[str, Any] = {"seed": seed}
    try:
        assembly, session, result = calibrate_sample(context, seed, segmenter)
    except Exception as exc:  # noqa: BLE001 - a sample's failure is a row, never the study's
        text = str(exc) if isinstance(exc, RcmcalError) else f"{type(exc).__name__}: {exc}"
        row.update(success=0, converged=0, cause="error", stop_reason=text, cause_parameter="")
        row.update({f"maneuvers_{p}": math.nan for p in planes})
        for p in planes:
            row.update({f"true_position_mm_{p}": math.nan, f"true_deviation_deg_{p}": math.nan})
    else:
        true = true_residuals(context, result.software, session.truth())
        truly_ok = all(
            abs(true[p][0]) < config.tolerance_mm and abs(true[p][1]) < config.tolerance_deg
            for p in planes
        )
        cause = cause_of(result.stop_reason)
        if cause == "none" and not truly_ok:
            cause = "false_convergence"
        success = int(result.converged and truly_ok)
        row.update(
            success=success,
            converged=int(result.converged),
            cause=cause,
            stop_reason=result.stop_reason,
            cause_parameter="" if success else largest_contributor(
                context.protocol, context.tolerances, result.software, session.truth(),
                config.tolerance_mm, config.tolerance_deg,
            ),
        )  # fmt: skip
        row.update({f"maneuvers_{p}": result.maneuvers.get(p, 0) for p in planes})
        for p in planes:
            row[f"true_position_mm_{p}"] = true[p][0]
            row[f"true_deviation_deg_{p}"] = true[p][1]
    for t in context.tolerances:
        row[f"drawn_{t.name}_{t.unit}"] = assembly.errors[t.name]
    row["elapsed_s"] = time.perf_counter() - start
    return row


def run_chunk(
    config: StudyConfig, seeds: list[int], segmenter: Segmenter | None = None
) -> list[dict[str, Any]]:
    """:func:`run_sample` for several seeds (one Dask task)."""
    return [run_sample(config, s, segmenter) for s in seeds]


def render_residuals(
    config: StudyConfig, seeds: list[int], segmenter: Segmenter | None = None
) -> list[dict[str, Any]]:
    """Measured (rendered frames -> segment -> estimate) minus exact geometry, for every
    maneuver of each seed's rendered calibration: the data the fast model is fitted from.
    Rows ``{seed, plane, maneuver, position_mm, deviation_deg, exact_position_mm,
    exact_deviation_deg}`` (errors, and the exact values they were made at; mm, deg); one that
    fails before measuring is skipped."""
    context = load_context(config)
    out = []
    for seed in seeds:
        try:
            _, session, result = calibrate_sample(context, seed, segmenter)
        except RcmcalError:
            continue
        exact_source = GeometricMeasurement(context.setup, session.truth())
        counts: dict[str, int] = {}
        for m in result.measurements:
            software = context.setup.model.with_values(m.software)
            controller = context.setup.controller(model=software)
            s = context.protocol.maneuver
            maneuver = context.cache.maneuver(
                controller,
                m.plane,
                context.setup.plane_spec(m.plane).normal,
                amplitude_rad=math.radians(s.amplitude_deg),
                repetitions=s.repetitions,
                samples_per_cycle=s.samples_per_cycle,
            )
            exact = exact_source.measure(m.plane, maneuver)
            counts[m.plane] = counts.get(m.plane, 0) + 1
            out.append(
                {
                    "seed": seed,
                    "plane": m.plane,
                    "maneuver": counts[m.plane],
                    "position_mm": m.evaluation["rcm_to_tip_mm"] - exact.rcm_to_tip_mm,
                    "deviation_deg": m.evaluation["deviation_deg"] - exact.deviation_deg,
                    "exact_position_mm": exact.rcm_to_tip_mm - context.setup.rcm_distance_m * 1e3,
                    "exact_deviation_deg": exact.deviation_deg,
                }
            )
    return out
