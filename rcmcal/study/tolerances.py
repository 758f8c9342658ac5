"""Per-parameter tolerance distributions and the seeded draw of one assembly.

A tolerance file (YAML) names parameters by alias or ``<joint>.<component>`` and gives each a
distribution in the parameter's user unit (mm for translations, degrees for rotations)::

    parameters:
      d5: {distribution: uniform, half_width: 2.0}   # mm: the physical d5 is nominal +- 2 mm
      l1: {distribution: normal, sigma: 0.05}        # mm: standard deviation

Defaults (:func:`default_tolerances`, the paper's setting): every instrument parameter uniform
within +-:data:`INSTRUMENT_HALF_WIDTH` (mm or deg, the range of the paper's re-assembly
experiment, Fig. 10), every other named (aliased) arm parameter normal with sigma
:data:`ARM_SIGMA` (mm or deg, machining), and the arm's accuracy class (issue 32; the robot
spec's ``arm_accuracy``, :class:`rcmcal.robot.spec.ArmAccuracy`): every movable joint's offset
uniform within +- the class's ``joint_offset_deg`` (a prismatic joint's: ``link_length_mm``),
and every other non-zero translation (x, y, z: a link's length) of a movable joint's origin
uniform within +- ``link_length_mm``. Parameters not listed stay exact.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from rcmcal.documents import At, Field, Schema, read_yaml_file
from rcmcal.errors import RcmcalError

#: Default half-width of an instrument parameter's uniform assembly error (mm or deg).
INSTRUMENT_HALF_WIDTH = 2.0
#: Default standard deviation of an arm parameter's machining error (mm or deg).
ARM_SIGMA = 0.05
DISTRIBUTIONS = ("normal", "uniform")
#: Plausible sigma or half-width (low, high, unit) besides 0: beyond, a typo or a hostile file.
SIZE_RANGE = (1e-6, 100.0, "mm or deg")
_DISTRIBUTION = Field("distribution", "choice", choices=DISTRIBUTIONS)
#: One parameter's entry, by distribution: its size is a sigma or a half-width (mm or deg).
ENTRY = {
    distribution: Schema(
        (
            _DISTRIBUTION,
            Field(
                key, "number", SIZE_RANGE[2], *SIZE_RANGE[:2], zero=True, hint=f"({distribution})"
            ),
        )
    )
    for distribution, key in (("normal", "sigma"), ("uniform", "half_width"))
}
#: The tolerance file: parameters by alias or ``<joint>.<component>``.
SCHEMA = Schema(
    (Field("parameters", "mapping", means="(parameter: distribution)"),),
    what="a tolerance file",
)
#: Largest tolerance file read, bytes.
TOLERANCE_FILE_BYTES = 1 << 20


@dataclass(frozen=True)
class ParameterTolerance:
    """One parameter's manufacturing (assembly or machining) error distribution, in its user
    unit (mm or deg).

    Attributes:
        name: the display name (alias if the robot has one).
        parameter: the URDF parameter name (``<joint>.<component>``).
        distribution: ``normal`` (``size`` is sigma) or ``uniform`` (``size`` is the half-width).
        size: sigma or half-width, mm or deg, >= 0.
        unit: ``mm`` or ``deg``.
        scale: SI units per user unit (1e-3 or pi/180).
    """

    name: str
    parameter: str
    distribution: str
    size: float
    unit: str
    scale: float

    def describe(self) -> str:
        kind = "sigma" if self.distribution == "normal" else "+-"
        return f"{self.name}: {self.distribution} {kind} {self.size:g} {self.unit}"


def _make(setup: Any, name: str, distribution: str, size: float) -> ParameterTolerance:
    canonical = setup.canonical(name)
    angular = setup.model.parameter(canonical).is_angular
    return ParameterTolerance(
        setup.display(canonical),
        canonical,
        distribution,
        float(size),
        "deg" if angular else "mm",
        math.radians(1.0) if angular else 1e-3,
    )


def default_tolerances(setup: Any) -> list[ParameterTolerance]:
    """The paper's tolerances (instrument uniform +-2, named arm parameters normal sigma
    0.05), then the arm's accuracy class (:func:`arm_class_tolerances`)."""
    instrument = list(setup.instrument_parameters)
    arm = [p for p in setup.aliases.values() if p not in instrument]
    paper = [_make(setup, n, "uniform", INSTRUMENT_HALF_WIDTH) for n in instrument] + [
        _make(setup, n, "normal", ARM_SIGMA) for n in arm
    ]
    return paper + arm_class_tolerances(setup, {t.parameter for t in paper})


def arm_class_tolerances(setup: Any, listed: set[str] = frozenset()) -> list[ParameterTolerance]:
    """The arm's accuracy class as uniform tolerances (see the module docstring), in URDF
    order, leaving out the instrument's parameters and those already ``listed``."""
    accuracy = setup.spec.arm_accuracy
    model = setup.model
    skip = set(listed) | {setup.canonical(n) for n in setup.instrument_parameters}
    out = []
    for p in model.parameters:
        if p.name in skip or p.joint not in model.joint_names:
            continue
        if p.component == "offset":
            size = accuracy.joint_offset_deg if p.is_angular else accuracy.link_length_mm
        elif p.component in ("x", "y", "z") and p.nominal != 0:
            size = accuracy.link_length_mm
        else:
            continue
        if size > 0:
            out.append(_make(setup, p.name, "uniform", size))
    return out


def parse_tolerances(
    setup: Any, document: Any, source: str = "tolerances"
) -> list[ParameterTolerance]:
    """Validate a tolerance document (see the module docstring). Raises RcmcalError."""
    at = At(source, RcmcalError)
    known = [setup.display(p.name) for p in setup.model.parameters]
    tolerances: list[ParameterTolerance] = []
    for name, spec in SCHEMA.read(document, at)["parameters"].items():
        entry = at.child(f"parameters.{name}")
        try:
            setup.canonical(name)
        except RcmcalError:
            hint = ", ".join(a for a in setup.aliases) or ", ".join(known[:6])
            at.fail(
                f"parameters.{name}: unknown parameter of robot {setup.name} (e.g. {hint}; or "
                "<urdf joint>.<x|y|z|roll|pitch|yaw|offset>)"
            )
        if not isinstance(spec, Mapping):
            at.fail(f"parameters.{name} must be a mapping ({{distribution: normal, sigma: S}})")
        distribution = spec.get("distribution", "normal" if "sigma" in spec else "uniform")
        _DISTRIBUTION.check(distribution, entry)
        schema = ENTRY[distribution]
        key = schema.keys[1]
        size = schema.read({**spec, "distribution": distribution}, entry)[key]
        tolerances.append(_make(setup, name, distribution, size))
    if len({t.parameter for t in tolerances}) != len(tolerances):
        at.fail("a parameter is listed twice (alias and URDF name?)")
    return tolerances


def load_tolerances(setup: Any, path: str | Path) -> list[ParameterTolerance]:
    """Read and validate a tolerance file (YAML). Raises RcmcalError in one line."""
    document = read_yaml_file(path, "tolerance file", RcmcalError, limit=TOLERANCE_FILE_BYTES)
    return parse_tolerances(setup, document, str(path))


def to_document(tolerances: Sequence[ParameterTolerance]) -> dict[str, Any]:
    """The tolerance file content (YAML/JSON) of ``tolerances``."""
    key = {"normal": "sigma", "uniform": "half_width"}
    return {
        "parameters": {
            t.name: {"distribution": t.distribution, key[t.distribution]: t.size}
            for t in tolerances
        }
    }


@dataclass(frozen=True)
class Assembly:
    """One drawn physical robot: errors in user units (mm/deg) and SI deltas by URDF name."""

    seed: int
    errors: dict[str, float]  #: display name -> drawn error (mm or deg)
    deltas: dict[str, float]  #: URDF parameter -> SI delta

    def perturb_text(self) -> str:
        """The ``--perturb NAME=VALUE,...`` of ``rcmcal calibrate`` that builds this robot."""
        return ",".join(f"{n}={v!r}" for n, v in self.errors.items())


def draw_assembly(tolerances: Sequence[ParameterTolerance], seed: int) -> Assembly:
    """The assembly of ``seed``: one draw per tolerance, in order, from ``default_rng(seed)``."""
    rng = np.random.default_rng([seed, 0])  # stream 0: the assembly; the fast model uses 1
    errors: dict[str, float] = {}
    deltas: dict[str, float] = {}
    for t in tolerances:
        # one standard draw per tolerance, scaled: the stream never depends on the sizes
        unit = rng.standard_normal() if t.distribution == "normal" else rng.uniform(-1.0, 1.0)
        value = float(unit) * t.size
        errors[t.name] = value
        deltas[t.parameter] = value * t.scale
    return Assembly(seed, errors, deltas)
