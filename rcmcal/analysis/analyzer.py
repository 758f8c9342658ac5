"""The plane-decomposition analysis (the paper's step 0, automatic from the URDF).

For each working plane the *software* model commands a symmetric pivot maneuver; the
*physical* robot is the software model with one parameter changed, executing the same joint
commands. Its needle lines and shoulder points, projected into the plane, go through the same
estimator as camera measurements (:mod:`rcmcal.geometry.estimate`): RCM distance from the tip and radial
deviation. Internally SI; results in mm and degrees (the user-facing units).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import partial
from typing import Any, Protocol

import numpy as np

from rcmcal.errors import RcmcalError
from rcmcal.geometry.estimate import estimate_rcm
from rcmcal.geometry.plane import Plane
from rcmcal.robot.model import RobotModel
from rcmcal.robot.rcm import (
    DEFAULT_AMPLITUDE_RAD,
    DEFAULT_REPETITIONS,
    Maneuver,
    Needle,
    RcmController,
)
from rcmcal.robot.setup import RobotSetup
from rcmcal.units import user_scale

#: A parameter changed by +delta "affects the position" in a plane when the RCM distance from
#: the tip moves by more than this (mm); "affects the deviation" above this many degrees.
POSITION_THRESHOLD_MM = 0.1
DEVIATION_THRESHOLD_DEG = 0.1
#: Default ablation steps: 5 mm for translations, 1 degree for rotations and joint offsets.
DEFAULT_DELTA_MM = 5.0
DEFAULT_DELTA_DEG = 1.0
#: Central-difference steps of the sensitivity matrix.
SENSITIVITY_STEP_MM = 0.01
SENSITIVITY_STEP_DEG = 0.01
#: Two sensitivity columns are "parallel" (the parameters act only jointly) when the angle
#: between them, in tolerance-scaled units, is below this (radians).
COUPLING_TOLERANCE_RAD = 1e-3
#: A column smaller than this (tolerance units per mm or degree) counts as no effect at all.
NEGLIGIBLE_COLUMN = 1e-6
#: Decomposability: warn when an instrument parameter's +delta tilts the needle out of a plane
#: by more than this (degrees) or moves it across the plane by more than this over a sweep (mm).
OUT_OF_PLANE_TILT_DEG = 0.5
OUT_OF_PLANE_RANGE_MM = 0.1

CLASSES = ("none", "pos", "dev", "pos+dev")
#: The calibration tolerance by default: the paper's 0.5 mm on the RCM position, 1 degree on
#: the deviation.
DEFAULT_TOLERANCE_MM = 0.5
DEFAULT_TOLERANCE_DEG = 1.0
QUANTITIES = ("position_mm", "deviation_deg")


@dataclass(frozen=True)
class Tolerance:
    """The calibration tolerance: RCM position (mm) and radial deviation (degrees). One value
    serves both the stop rule and the least-squares weighting."""

    position_mm: float = DEFAULT_TOLERANCE_MM
    deviation_deg: float = DEFAULT_TOLERANCE_DEG

    def __post_init__(self) -> None:
        for name in ("position_mm", "deviation_deg"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise RcmcalError(f"tolerance {name} must be a number, got {value!r}")
            if not (math.isfinite(value) and value > 0):
                raise RcmcalError(f"tolerance {name} must be finite and positive, got {value!r}")

    def of(self, quantity: str) -> float:
        """The tolerance of ``position_mm`` or ``deviation_deg``."""
        return self.position_mm if quantity == "position_mm" else self.deviation_deg

    def scale(self, rows: Sequence[tuple[str, str]]) -> np.ndarray:
        """Per-row divisors (rows: ``(plane, quantity)``) in units of the tolerance."""
        return np.array([self.of(q) for _, q in rows], dtype=float)


def classify(
    position_mm: float,
    deviation_deg: float,
    position_threshold_mm: float = POSITION_THRESHOLD_MM,
    deviation_threshold_deg: float = DEVIATION_THRESHOLD_DEG,
) -> str:
    """``none``, ``pos``, ``dev`` or ``pos+dev`` from one parameter's effect in one plane."""
    pos = abs(position_mm) > position_threshold_mm
    dev = abs(deviation_deg) > deviation_threshold_deg
    return {(False, False): "none", (True, False): "pos", (False, True): "dev"}.get(
        (pos, dev), "pos+dev"
    )


@dataclass(frozen=True)
class PlaneMeasurement:
    """What the estimator reports for one maneuver in one plane (mm, degrees)."""

    rcm_to_tip_mm: float
    position_mm: float  #: rcm_to_tip_mm minus the commanded RCM distance
    deviation_deg: float
    out_of_plane_tilt_deg: float  #: largest angle of the needle out of the plane
    out_of_plane_range_mm: float  #: range of the shoulder's distance from the plane


@dataclass(frozen=True)
class PlaneObservations:
    """Exact geometry of one maneuver projected into a plane (m), and its out-of-plane part."""

    shoulders: np.ndarray  #: (N, 2)
    directions: np.ndarray  #: (N, 2), hub -> tip
    tips: np.ndarray  #: (N, 2)
    tilt_rad: float
    offset_range_m: float


def project_maneuver(
    needle: Needle, maneuver: Maneuver, plane: Plane, needle_length_m: float
) -> PlaneObservations:
    """Project the needle of ``needle.robot`` executing ``maneuver`` into ``plane``."""
    tips, directions = needle.maneuver_states(maneuver)
    shoulders = tips - needle_length_m * directions
    across = plane.out_of_plane(shoulders)
    tilt = float(np.max(np.abs(np.arcsin(np.clip(directions @ plane.normal, -1.0, 1.0)))))
    return PlaneObservations(
        shoulders=plane.project_points(shoulders),
        directions=plane.project_directions(directions),
        tips=plane.project_points(tips),
        tilt_rad=tilt,
        offset_range_m=float(across.max() - across.min()),
    )


def measure_plane(
    needle: Needle, maneuver: Maneuver, plane: Plane, needle_length_m: float
) -> PlaneMeasurement:
    """Run the estimator on the exact geometry of ``needle.robot`` executing ``maneuver``."""
    obs = project_maneuver(needle, maneuver, plane, needle_length_m)
    est = estimate_rcm(obs.shoulders, obs.directions, needle_length_m)
    return PlaneMeasurement(
        rcm_to_tip_mm=est.rcm_to_tip * 1e3,
        position_mm=(est.rcm_to_tip - maneuver.rcm_distance_m) * 1e3,
        deviation_deg=math.degrees(est.deviation_rad),
        out_of_plane_tilt_deg=math.degrees(obs.tilt_rad),
        out_of_plane_range_mm=obs.offset_range_m * 1e3,
    )


@dataclass(frozen=True)
class Effect:
    """One parameter's ablation result in one plane."""

    position_mm: float
    deviation_deg: float
    cls: str
    tilt_deg: float
    range_mm: float


@dataclass(frozen=True)
class AnalysisSettings:
    """Maneuver and ablation settings (user units: mm, degrees)."""

    amplitude_deg: float = math.degrees(DEFAULT_AMPLITUDE_RAD)
    repetitions: int = DEFAULT_REPETITIONS
    samples_per_cycle: int = 60
    delta_mm: float = DEFAULT_DELTA_MM
    delta_deg: float = DEFAULT_DELTA_DEG
    position_threshold_mm: float = POSITION_THRESHOLD_MM
    deviation_threshold_deg: float = DEVIATION_THRESHOLD_DEG


@dataclass
class Analysis:
    """The result of :func:`analyse`. Parameter lists use URDF parameter names."""

    setup: RobotSetup
    settings: AnalysisSettings
    planes: tuple[Plane, Plane]
    parameters: list[str]
    effects: dict[str, dict[str, Effect]]  #: parameter -> plane -> effect
    #: rows (plane, quantity) x columns ``parameters``; per mm or per degree of the parameter
    sensitivity_rows: list[tuple[str, str]]
    sensitivity: np.ndarray
    coupled: list[list[str]] = field(default_factory=list)
    identifiability: dict = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    maneuvers: dict[str, Maneuver] = field(default_factory=dict)


class SolvedManeuvers(Protocol):
    """Where a software model's maneuvers may already be solved: a
    :class:`~rcmcal.analysis.maneuver_cache.ManeuverCache` (declared here, structurally, since
    the cache builds analyzers: the analyzer must not import it back)."""

    def maneuver(
        self,
        controller: RcmController,
        plane_name: str,
        normal: np.ndarray | tuple[float, float, float],
        **settings: Any,
    ) -> Maneuver:
        """``controller.maneuver(plane_name, normal, **settings)``, perhaps already solved."""
        ...


class PlaneAnalyzer:
    """The nominal maneuvers of a software model, and measurements of physical variants.

    ``software``: the software model (default: the setup's); ``cache``: where its maneuvers
    may already be (a :class:`SolvedManeuvers`, e.g. the
    :class:`~rcmcal.analysis.maneuver_cache.ManeuverCache`; default: solved here).
    """

    def __init__(
        self,
        setup: RobotSetup,
        settings: AnalysisSettings,
        software: RobotModel | None = None,
        cache: SolvedManeuvers | None = None,
    ) -> None:
        self.setup = setup
        self.settings = settings
        self.software = software or setup.model
        controller = setup.controller(model=self.software)
        solve = controller.maneuver if cache is None else partial(cache.maneuver, controller)
        self.planes = setup.planes(controller)
        self.maneuvers = {
            plane.name: solve(
                plane.name,
                plane.normal,
                amplitude_rad=math.radians(settings.amplitude_deg),
                repetitions=settings.repetitions,
                samples_per_cycle=settings.samples_per_cycle,
            )
            for plane in self.planes
        }
        self._at_software: dict[tuple, np.ndarray] = {}

    def measure(self, physical: RobotModel) -> dict[str, PlaneMeasurement]:
        """Both planes' measurements of ``physical`` executing the software's maneuvers."""
        needle = self.setup.needle.on(physical)
        return {
            plane.name: measure_plane(
                needle, self.maneuvers[plane.name], plane, self.setup.needle_length_m
            )
            for plane in self.planes
        }

    def sensitivity(
        self, names: Sequence[str], around: RobotModel | None = None, step_scale: float = 1.0
    ) -> np.ndarray:
        """(2 * planes, len(names)) central-difference derivatives of (position_mm,
        deviation_deg) per plane with respect to each physical parameter, per mm or degree,
        at the physical robot ``around`` (default: equal to the software model; that one is
        computed once per analyzer)."""
        if around is None:
            key = (tuple(names), step_scale)
            if key not in self._at_software:
                self._at_software[key] = self._sensitivity(names, self.software, step_scale)
            return self._at_software[key].copy()
        return self._sensitivity(names, around, step_scale)

    def _sensitivity(
        self, names: Sequence[str], around: RobotModel, step_scale: float
    ) -> np.ndarray:
        columns = []
        for name in names:
            unit_si = user_scale(self.software, name)
            step_user = (
                SENSITIVITY_STEP_DEG
                if self.software.parameter(name).is_angular
                else SENSITIVITY_STEP_MM
            ) * step_scale
            plus = self.measure(around.with_deltas({name: step_user * unit_si}))
            minus = self.measure(around.with_deltas({name: -step_user * unit_si}))
            column = []
            for plane in self.planes:
                p, m = plus[plane.name], minus[plane.name]
                column.append((p.position_mm - m.position_mm) / (2 * step_user))
                column.append((p.deviation_deg - m.deviation_deg) / (2 * step_user))
            columns.append(column)
        return np.array(columns, dtype=float).T.reshape(2 * len(self.planes), len(names))

    def sensitivity_rows(self) -> list[tuple[str, str]]:
        return [(p.name, q) for p in self.planes for q in ("position_mm", "deviation_deg")]


def coupled_groups(names: Sequence[str], matrix: np.ndarray) -> list[list[str]]:
    """Groups of parameters whose (scaled) sensitivity columns are parallel: they act only
    jointly on what the two planes measure."""
    norms = np.linalg.norm(matrix, axis=0)
    live = [j for j in range(len(names)) if norms[j] > NEGLIGIBLE_COLUMN]
    unit = matrix[:, live] / norms[live]
    cos = np.abs(unit.T @ unit)
    threshold = math.cos(COUPLING_TOLERANCE_RAD)
    groups, seen = [], set()
    for a in range(len(live)):
        if a in seen:
            continue
        members = [b for b in range(len(live)) if b not in seen and cos[a, b] >= threshold]
        seen.update(members)
        if len(members) > 1:
            groups.append([names[live[b]] for b in members])
    return groups


def identifiability(names: Sequence[str], block: np.ndarray, rows: list[tuple[str, str]]) -> dict:
    """Rank, singular values, condition number and identifiable parameters of a (scaled)
    sensitivity block (rows: measurements, columns: ``names``)."""
    if block.size == 0:
        return {
            "parameters": [],
            "rank": 0,
            "singular_values": [],
            "condition_number": None,
            "identifiable": [],
            "not_identifiable": [],
        }
    u, s, vt = np.linalg.svd(block, full_matrices=True)
    tol = max(block.shape) * np.finfo(float).eps * (s[0] if len(s) else 0.0) * 1e6
    rank = int(np.sum(s > tol))
    null = vt[rank:].T  # columns span the parameter combinations no measurement sees
    identifiable = [
        n for j, n in enumerate(names) if null.shape[1] == 0 or np.linalg.norm(null[j]) < 1e-6
    ]
    condition = float(s[0] / s[rank - 1]) if rank else None
    return {
        "parameters": list(names),
        "rank": rank,
        "singular_values": [float(v) for v in s],
        "condition_number": condition,
        "identifiable": identifiable,
        "not_identifiable": [n for n in names if n not in identifiable],
    }


def analyse(
    setup: RobotSetup,
    settings: AnalysisSettings | None = None,
    tolerance: Tolerance | None = None,
) -> Analysis:
    """Ablation of every parameter in both planes, sensitivity matrix, coupling, checks."""
    settings = settings or AnalysisSettings()
    analyzer = PlaneAnalyzer(setup, settings)
    model = setup.model
    names = [p.name for p in model.parameters]
    instrument = set(setup.instrument_parameters)
    effects = {name: ablation(analyzer, name) for name in names}

    rows = analyzer.sensitivity_rows()
    matrix = analyzer.sensitivity(names)
    scale = (tolerance or Tolerance()).scale(rows)[:, None]
    scaled = matrix / scale
    coupled = coupled_groups(names, scaled)
    inst_names = [n for n in names if n in instrument]
    block = scaled[:, [names.index(n) for n in inst_names]]
    ident = identifiability(inst_names, block, rows)
    ident["observed_by"] = {
        f"{plane}.{quantity}": [
            n
            for j, n in enumerate(names)
            if abs(matrix[i, j]) * _ablation_size(model, n, settings)
            > _threshold(quantity, settings)
        ]
        for i, (plane, quantity) in enumerate(rows)
    }
    warnings = decomposability_warnings(setup, effects, inst_names)
    warnings += instrument_warnings(setup, inst_names, coupled)
    return Analysis(
        setup=setup,
        settings=settings,
        planes=analyzer.planes,
        parameters=names,
        effects=effects,
        sensitivity_rows=rows,
        sensitivity=matrix,
        coupled=coupled,
        identifiability=ident,
        warnings=warnings,
        maneuvers=analyzer.maneuvers,
    )


def ablation(analyzer: PlaneAnalyzer, name: str) -> dict[str, Effect]:
    """The effect in each plane of parameter ``name`` changed by the ablation step (the
    settings' ``delta_mm`` or ``delta_deg``), classified by the settings' thresholds."""
    model, settings = analyzer.software, analyzer.settings
    delta = _ablation_size(model, name, settings) * user_scale(model, name)
    measured = analyzer.measure(model.with_deltas({name: delta}))
    return {
        plane: Effect(
            m.position_mm,
            m.deviation_deg,
            classify(
                m.position_mm,
                m.deviation_deg,
                settings.position_threshold_mm,
                settings.deviation_threshold_deg,
            ),
            m.out_of_plane_tilt_deg,
            m.out_of_plane_range_mm,
        )
        for plane, m in measured.items()
    }


def instrument_warnings(
    setup: RobotSetup, instrument: Sequence[str], coupled: Sequence[Sequence[str]]
) -> list[str]:
    """No instrument parameters at all, or one that acts only jointly with other parameters."""
    warnings = []
    if not instrument:
        warnings.append(
            "no instrument parameters: the steps adjust nothing; name the parameters a new "
            "instrument changes with --instrument (e.g. the needle holder's joint origin x,y,z)"
        )
    for group in coupled:
        both = [n for n in group if n in instrument]
        if both and len(group) > 1:
            others = [setup.display(n) for n in group if n not in both]
            if others:
                warnings.append(
                    f"instrument parameter {', '.join(setup.display(n) for n in both)} acts only "
                    f"jointly with {', '.join(others[:4])}{' ...' if len(others) > 4 else ''}: the "
                    "calibration corrects their combination"
                )
    return warnings


def _ablation_size(model: RobotModel, name: str, settings: AnalysisSettings) -> float:
    return settings.delta_deg if model.parameter(name).is_angular else settings.delta_mm


def _threshold(quantity: str, settings: AnalysisSettings) -> float:
    return (
        settings.position_threshold_mm
        if quantity == "position_mm"
        else settings.deviation_threshold_deg
    )


def decomposability_warnings(
    setup: RobotSetup, effects: dict[str, dict[str, Effect]], names: Sequence[str]
) -> list[str]:
    """Where an instrument parameter's effect is not confined as the two-plane method assumes."""
    warnings = []
    for name in names:
        label = setup.display(name)
        for plane, effect in effects[name].items():
            if effect.tilt_deg > OUT_OF_PLANE_TILT_DEG or effect.range_mm > OUT_OF_PLANE_RANGE_MM:
                warnings.append(
                    f"{label}: its error moves the needle out of plane {plane} (tilt up to "
                    f"{effect.tilt_deg:.2f} deg, {effect.range_mm:.2f} mm across the plane over a "
                    "sweep); that plane's camera sees it only in projection"
                )
        devs = [plane for plane, effect in effects[name].items() if "dev" in effect.cls]
        if len(devs) == 2:
            warnings.append(
                f"{label}: its error tilts the trajectory in both planes ({', '.join(devs)}); the "
                "per-plane corrections interact, prefer the least-squares update over both planes"
            )
    return warnings
