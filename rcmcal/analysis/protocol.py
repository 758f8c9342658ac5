"""The calibration protocol: what to adjust in which plane, written from an :class:`Analysis`.

In the code a protocol is a typed, frozen :class:`Protocol`; parameter names inside it are
canonical URDF parameter names (``d5.x``), with an alias map for display (``d5``). Dicts exist
only at the file edge, :mod:`rcmcal.analysis.protocol_io`: ``protocol_document`` /
``dump_yaml`` write the document (YAML on disk, the same content as JSON with ``--json``), and
``load_protocol`` reads it through the documents' one schema layer (:mod:`rcmcal.documents`),
whose messages name the file, key and value.
User units throughout the document: mm and degrees.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from rcmcal.analysis.analyzer import QUANTITIES, Analysis, AnalysisSettings, Tolerance
from rcmcal.analysis.arm_accuracy import arm_accuracy_warnings
from rcmcal.errors import RcmcalError
from rcmcal.geometry.plane import PlaneSpec
from rcmcal.robot.model import RobotModel, structure_mismatch
from rcmcal.robot.resolve import DeclaredRobot
from rcmcal.robot.setup import RobotSetup
from rcmcal.units import joint_scale, joint_unit, user_scale, user_unit

FORMAT_VERSION = 1
#: The two roles of a step's parameters and the measured quantity each one corrects.
ROLE_QUANTITY = {"position": "position_mm", "deviation": "deviation_deg"}


class ProtocolError(RcmcalError):
    """A protocol file that cannot be used."""


@dataclass(frozen=True)
class EffectEntry:
    """A parameter's ablation effect in one plane (mm, degrees) and its class."""

    position_mm: float
    deviation_deg: float
    cls: str


@dataclass(frozen=True)
class ParameterEntry:
    """One kinematic parameter. ``nominal`` is in ``unit`` (mm or deg)."""

    name: str  #: canonical URDF parameter name, ``<joint>.<component>``
    display: str  #: the alias shown to users (the name itself when there is none)
    joint: str
    component: str
    unit: str
    nominal: float
    instrument: bool
    effects: Mapping[str, EffectEntry]  #: plane -> effect


@dataclass(frozen=True)
class Step:
    """One plane's rules: which parameter corrects its position and its deviation, and the
    gains (software change in mm or deg per mm or deg of measured error)."""

    plane: str
    position: tuple[str, ...]  #: canonical names
    deviation: tuple[str, ...]
    gains: Mapping[str, Mapping[str, float]]  #: role -> canonical name -> gain

    def names(self, role: str) -> tuple[str, ...]:
        return self.position if role == "position" else self.deviation


@dataclass(frozen=True)
class HomeValue:
    """A joint of the home pose, in mm (prismatic) or degrees (revolute)."""

    joint: str
    value: float
    unit: str


@dataclass(frozen=True)
class Sensitivity:
    """d(measured quantity) / d(parameter), per mm or degree of the parameter, keyed by
    ``(plane, quantity)`` rows (quantity ``position_mm`` or ``deviation_deg``)."""

    rows: tuple[tuple[str, str], ...]
    parameters: tuple[str, ...]  #: canonical names, the columns
    matrix: tuple[tuple[float, ...], ...]

    def array(self) -> np.ndarray:
        return np.array(self.matrix, dtype=float).reshape(len(self.rows), len(self.parameters))

    def value(self, plane: str, quantity: str, name: str) -> float:
        return self.matrix[self.rows.index((plane, quantity))][self.parameters.index(name)]


@dataclass(frozen=True)
class Identifiability:
    """Rank and identifiable instrument parameters of the instrument sensitivity block."""

    parameters: tuple[str, ...] = ()
    rank: int = 0
    singular_values: tuple[float, ...] = ()
    condition_number: float | None = None
    identifiable: tuple[str, ...] = ()
    not_identifiable: tuple[str, ...] = ()
    observed_by: Mapping[str, tuple[str, ...]] = field(default_factory=dict)


@dataclass(frozen=True)
class Protocol:
    """A calibration protocol (see the module docstring). Lengths mm, angles degrees."""

    robot: str
    urdf: str
    urdf_checksum: str
    dof: int
    tip_frame: str
    needle_axis: tuple[float, float, float]
    home: tuple[HomeValue, ...]
    rcm_distance_mm: float
    needle_length_mm: float
    maneuver: AnalysisSettings
    planes: tuple[PlaneSpec, PlaneSpec]
    parameters: tuple[ParameterEntry, ...]
    coupled: tuple[tuple[str, ...], ...]
    identifiability: Identifiability
    steps: tuple[Step, ...]
    tolerance: Tolerance
    sensitivity: Sensitivity
    warnings: tuple[str, ...] = ()
    format_version: int = FORMAT_VERSION
    tip_frame_reason: str = ""  #: why the tip frame was chosen (a bare URDF's default)

    # -- names -----------------------------------------------------------------------

    @property
    def aliases(self) -> dict[str, str]:
        """``{alias: canonical name}`` of the parameters that have an alias."""
        return {p.display: p.name for p in self.parameters if p.display != p.name}

    def display(self, name: str) -> str:
        """The alias of a canonical parameter name, else the name."""
        entry = self._by_name().get(name)
        return entry.display if entry else name

    def canonical(self, name: str) -> str:
        """The canonical name of an alias or a canonical name."""
        by_name = self._by_name()
        if name in by_name:
            return name
        for p in self.parameters:
            if p.display == name:
                return p.name
        raise ProtocolError(f"the protocol has no parameter {name!r}")

    def parameter(self, name: str) -> ParameterEntry:
        return self._by_name()[self.canonical(name)]

    def _by_name(self) -> dict[str, ParameterEntry]:
        return {p.name: p for p in self.parameters}

    @property
    def instrument_parameters(self) -> tuple[str, ...]:
        """Canonical names of the instrument parameters (the only ones an update moves)."""
        return tuple(p.name for p in self.parameters if p.instrument)

    @property
    def plane_names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.planes)

    def step(self, plane: str) -> Step | None:
        return next((s for s in self.steps if s.plane == plane), None)

    def with_tolerance(self, tolerance: Tolerance | None) -> Protocol:
        """This protocol with another tolerance (``None``: unchanged): the one source of the
        stop rule and of the Gauss-Newton weighting."""
        return self if tolerance is None else replace(self, tolerance=tolerance)


def _r(value: float, digits: int = 6) -> float:
    return float(round(float(value), digits))


def _parameter_entries(analysis: Analysis) -> tuple[ParameterEntry, ...]:
    setup, model = analysis.setup, analysis.setup.model
    instrument = set(setup.instrument_parameters)
    entries = []
    for name in analysis.parameters:
        p = model.parameter(name)
        effects = {
            plane: EffectEntry(_r(e.position_mm), _r(e.deviation_deg), e.cls)
            for plane, e in analysis.effects[name].items()
        }
        entries.append(
            ParameterEntry(
                name=name,
                display=setup.display(name),
                joint=p.joint,
                component=p.component,
                unit=user_unit(model, name),
                nominal=_r(p.nominal / user_scale(model, name), 9),
                instrument=name in instrument,
                effects=effects,
            )
        )
    return tuple(entries)


def _steps(analysis: Analysis) -> tuple[Step, ...]:
    instrument = set(analysis.setup.instrument_parameters)
    columns = list(analysis.parameters)
    steps = []
    for plane in analysis.planes:
        chosen: dict[str, list[str]] = {"position": [], "deviation": []}
        gains: dict[str, dict[str, float]] = {"position": {}, "deviation": {}}
        for name in (n for n in analysis.parameters if n in instrument):
            cls = analysis.effects[name][plane.name].cls
            for role, quantity in ROLE_QUANTITY.items():
                if role[:3] not in cls:
                    continue
                row = analysis.sensitivity_rows.index((plane.name, quantity))
                chosen[role].append(name)
                # software change (mm or deg) per unit of measured error: the inverse sensitivity
                gains[role][name] = _r(1.0 / analysis.sensitivity[row, columns.index(name)])
        steps.append(Step(plane.name, tuple(chosen["position"]), tuple(chosen["deviation"]), gains))
    return tuple(steps)


def _identifiability(analysis: Analysis) -> Identifiability:
    ident = analysis.identifiability
    condition = ident.get("condition_number")
    return Identifiability(
        parameters=tuple(ident.get("parameters", ())),
        rank=int(ident.get("rank", 0)),
        singular_values=tuple(_r(v) for v in ident.get("singular_values", ())),
        condition_number=_r(condition) if condition else None,
        identifiable=tuple(ident.get("identifiable", ())),
        not_identifiable=tuple(ident.get("not_identifiable", ())),
        observed_by={k: tuple(v) for k, v in ident.get("observed_by", {}).items()},
    )


def build_protocol(analysis: Analysis, tolerance: Tolerance | None = None) -> Protocol:
    """The protocol of an analysis, with ``tolerance`` (default 0.5 mm / 1 degree); its
    warnings add the arm accuracy class's (:mod:`rcmcal.analysis.arm_accuracy`)."""
    setup, model = analysis.setup, analysis.setup.model
    tolerance = tolerance or Tolerance()
    home = tuple(
        HomeValue(
            n,
            _r(v / joint_scale(model.movable_joint(n).type), 9),
            joint_unit(model.movable_joint(n).type),
        )
        for n, v in zip(model.joint_names, setup.home)
    )
    settings = analysis.settings
    maneuver = replace(
        settings,
        amplitude_deg=_r(settings.amplitude_deg),
        delta_mm=_r(settings.delta_mm),
        delta_deg=_r(settings.delta_deg),
    )
    return Protocol(
        robot=setup.name,
        urdf=str(setup.spec.urdf),
        urdf_checksum=model.checksum,
        dof=model.dof,
        tip_frame=setup.spec.tip_frame,
        tip_frame_reason=setup.tip_frame_reason,
        needle_axis=tuple(float(v) for v in setup.needle.axis),
        home=home,
        rcm_distance_mm=_r(setup.rcm_distance_m * 1e3),
        needle_length_mm=_r(setup.needle_length_m * 1e3),
        maneuver=maneuver,
        planes=tuple(
            PlaneSpec(p.name, tuple(_r(v, 12) for v in p.normal)) for p in analysis.planes
        ),
        parameters=_parameter_entries(analysis),
        coupled=tuple(tuple(group) for group in analysis.coupled),
        identifiability=_identifiability(analysis),
        steps=_steps(analysis),
        tolerance=tolerance,
        sensitivity=Sensitivity(
            rows=tuple(analysis.sensitivity_rows),
            parameters=tuple(analysis.parameters),
            matrix=tuple(tuple(_r(v, 9) for v in row) for row in analysis.sensitivity),
        ),
        warnings=tuple(analysis.warnings)
        + tuple(arm_accuracy_warnings(analysis, tolerance, setup.spec.arm_accuracy)),
    )


def check_robot(protocol: Protocol, checksum: str, source: str = "the protocol") -> None:
    """Refuse a protocol written for a robot with a different URDF structure."""
    if protocol.urdf_checksum != checksum:
        raise ProtocolError(structure_mismatch(source, protocol.urdf_checksum, checksum))


def declared_robot(protocol: Protocol) -> DeclaredRobot:
    """The robot ``protocol`` was made for, as plain values for
    :func:`rcmcal.robot.resolve.resolve_declared` (which finds and loads its URDF)."""
    return DeclaredRobot(
        name=protocol.robot,
        urdf=protocol.urdf,
        checksum=protocol.urdf_checksum,
        tip_frame=protocol.tip_frame,
        needle_axis=protocol.needle_axis,
        home=tuple((h.joint, h.value, h.unit) for h in protocol.home),
        aliases=protocol.aliases,
        instrument_parameters=tuple(protocol.display(n) for n in protocol.instrument_parameters),
        planes=tuple(PlaneSpec(p.name, p.normal) for p in protocol.planes),
        needle_length_m=protocol.needle_length_mm * 1e-3,
        rcm_distance_m=protocol.rcm_distance_mm * 1e-3,
    )


def with_software_urdf(setup: RobotSetup, urdf: str | Path) -> RobotSetup:
    """``setup`` whose software model takes its parameter values from another URDF file of
    the same robot (e.g. the previous calibration's output)."""
    current = RobotModel.load(urdf, setup.model.tip_frame, setup.model.description)
    if current.checksum != setup.model.checksum:
        raise ProtocolError(
            f"{urdf} is not the same robot as {setup.spec.urdf} (different URDF structure)"
        )
    software = setup.model.with_values(current.values)
    return replace(setup, model=software, needle=setup.needle.on(software))


__all__ = [
    "FORMAT_VERSION",
    "QUANTITIES",
    "EffectEntry",
    "HomeValue",
    "Identifiability",
    "ParameterEntry",
    "Protocol",
    "ProtocolError",
    "Sensitivity",
    "Step",
    "build_protocol",
    "check_robot",
    "declared_robot",
    "with_software_urdf",
]
