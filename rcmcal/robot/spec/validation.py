"""The one robot-spec validation: :func:`spec_problems` of a :class:`RobotSpec` against its
URDF's model, whether the spec came from YAML, a plugin or a test (see :mod:`rcmcal.robot.spec`)."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

from rcmcal.documents import quote
from rcmcal.geometry.plane import PlaneSpec
from rcmcal.robot.model import RobotModel
from rcmcal.robot.spec.declaration import (
    MAX_NEEDLE_LENGTH_M,
    MIN_MOVABLE_JOINTS,
    RobotSpec,
    RobotSpecError,
)
from rcmcal.robot.spec.declaration import suggest as _suggest


@dataclass(frozen=True)
class SpecProblem:
    """One way a robot spec does not fit its URDF.

    Attributes:
        key: the :class:`~rcmcal.robot.spec.RobotSpec` field at fault (``tip_frame``,
            ``home``, ``aliases.t1``, ...).
        message: what is wrong and what the URDF offers instead, one line.
    """

    key: str
    message: str


def spec_problems(spec: RobotSpec, model: RobotModel, check_home: bool = True) -> list[SpecProblem]:
    """Every way ``spec`` (SI units) does not fit its URDF ``model``; empty when it is usable.

    ``check_home=False`` leaves the home pose out (a bare URDF's home is found later, or
    given on the command line).

    Checks, in order: at least :data:`MIN_MOVABLE_JOINTS` movable joints; the tip frame exists
    (the checks after it need it); the needle axis is a finite non-zero 3-vector; the home pose
    names movable joints, holds finite numbers (m or rad) and lies within the joint limits;
    aliases name parameters and shadow none; instrument parameters are aliases or parameters,
    each once; there are zero or two planes, named apart, with finite non-zero normals whose
    axis names (xy, xz, yz) match; the needle length is positive and the RCM distance from the
    tip lies within it (m).
    """
    problems: list[SpecProblem] = []

    def add(key: str, message: str) -> None:
        problems.append(SpecProblem(key, message))

    if model.dof < MIN_MOVABLE_JOINTS:
        add(
            "urdf",
            f"{model.dof} movable joint(s); a software RCM needs at least {MIN_MOVABLE_JOINTS} "
            "(tip position and needle direction)",
        )
        return problems
    urdf = Path(str(model.source)).name
    tip = spec.tip_frame
    if not isinstance(tip, str) or not tip or not model.model.existFrame(tip):
        add(
            "tip_frame",
            f"tip frame {quote(tip)} does not exist in {urdf}{_suggest(str(tip), model.link_names())}; "
            f"the end of its longest chain is {quote(model.longest_chain_end())}",
        )
        return problems
    vector = _vector_problem(spec.needle_axis)
    if vector:
        add("needle_axis", f"needle axis {vector}")
    if check_home:
        _home_problems(spec.home, model, add)
    _name_problems(spec, model, urdf, add)
    _plane_problems(spec.planes, add)
    _needle_problems(spec.needle_length_m, spec.rcm_distance_m, add)
    return problems


def check_spec(
    spec: RobotSpec, model: RobotModel, where: str | None = None, check_home: bool = True
) -> None:
    """Raise :class:`RobotSpecError` with the first of :func:`spec_problems`, prefixed by
    ``where`` (default: ``robot NAME``)."""
    problems = spec_problems(spec, model, check_home)
    if problems:
        raise RobotSpecError(f"{where or f'robot {spec.name}'}: {problems[0].message}")


def _vector_problem(value: object) -> str | None:
    """Why ``value`` is not a finite non-zero 3-vector (None when it is)."""
    if not isinstance(value, tuple | list) or len(value) != 3:
        return f"must be three numbers, got {quote(value)}"
    if not all(isinstance(v, int | float) and not isinstance(v, bool) for v in value):
        return f"must be three numbers, got {quote(value)}"
    if not all(math.isfinite(v) for v in value):
        return f"must be finite, got {quote(tuple(value))}"
    if math.sqrt(sum(v * v for v in value)) < 1e-12:
        return "must not be the zero vector"
    return None


def _home_problems(home: object, model: RobotModel, add: Callable[[str, str], None]) -> None:
    if not isinstance(home, Mapping):
        add("home", f"home pose must map joint names to values, got {type(home).__name__}")
        return
    unknown = [joint for joint in home if joint not in model.joint_names]
    if unknown:
        add(
            "home",
            f"home pose names unknown joint{'s' if len(unknown) > 1 else ''} "
            f"{', '.join(map(repr, unknown))}"
            f"{_suggest(str(unknown[0]), model.joint_names)} "
            f"(movable joints: {', '.join(model.joint_names)})",
        )
        return
    bad = {j: v for j, v in home.items() if isinstance(v, bool) or not _finite(v)}
    if bad:
        joint, value = next(iter(bad.items()))
        add(
            "home",
            f"home pose: joint {quote(joint)} must be a finite number (m or rad), got {quote(value)}",
        )
        return
    violations = model.limit_violations(model.configuration(home))
    if violations:
        add("home", f"home pose outside the joint limits: {'; '.join(violations)}")


def _finite(value: object) -> bool:
    return isinstance(value, int | float) and math.isfinite(value)


def _name_problems(
    spec: RobotSpec, model: RobotModel, urdf: str, add: Callable[[str, str], None]
) -> None:
    """Aliases name parameters and shadow none; instrument parameters exist, each once."""
    parameters = [p.name for p in model.parameters]
    aliases = spec.aliases if isinstance(spec.aliases, Mapping) else {}
    if not isinstance(spec.aliases, Mapping):
        add("aliases", f"aliases must map short names to parameters, got {quote(spec.aliases)}")
    for alias, target in aliases.items():
        if target not in parameters:
            add(
                f"aliases.{alias}",
                f"alias {quote(alias)} -> {quote(target)}: not a parameter of {urdf}"
                f"{_suggest(str(target), parameters)} (parameters are <joint>.<component>, "
                "component one of x y z roll pitch yaw offset)",
            )
        elif alias in parameters:
            add("aliases", f"alias {quote(alias)} is already a parameter name")
    instrument = spec.instrument_parameters
    if not isinstance(instrument, tuple | list):
        add("instrument_parameters", f"must be a list of parameter names, got {quote(instrument)}")
        return
    known = [*aliases, *parameters]
    for item in instrument:
        if item not in aliases and item not in parameters:
            add(
                "instrument_parameters",
                f"instrument parameter {quote(item)}: unknown parameter {quote(item)}, neither an alias "
                f"nor a parameter of {urdf}{_suggest(str(item), known)}",
            )
    if len(set(instrument)) != len(instrument):
        add("instrument_parameters", "an instrument parameter is listed twice")


def _plane_problems(planes: object, add: Callable[[str, str], None]) -> None:
    """Zero planes (derived) or two, named apart, normals finite, axis names matching."""
    import numpy as np

    from rcmcal.geometry.plane import plane_name

    if not isinstance(planes, tuple | list) or len(planes) not in (0, 2):
        count = len(planes) if isinstance(planes, tuple | list) else type(planes).__name__
        add("planes", f"a robot fixes exactly two working planes (or none), not {count}")
        return
    if not all(isinstance(p, PlaneSpec) for p in planes):
        add("planes", "planes must be PlaneSpec(name, normal) entries")
        return
    if planes and planes[0].name == planes[1].name:
        add("planes", f"both planes are named {quote(planes[0].name)}")
        return
    for index, plane in enumerate(planes):
        vector = _vector_problem(plane.normal)
        if vector:
            add(f"planes[{index}]", f"the normal of plane {quote(plane.name)} {vector}")
            return
        expected = plane_name(np.array(plane.normal, dtype=float), plane.name)
        if expected in ("xy", "xz", "yz") and expected != plane.name:
            add(
                f"planes[{index}]",
                f"plane {quote(plane.name)} has a normal that names it {quote(expected)}",
            )


def _needle_problems(length_m: object, rcm_m: object, add: Callable[[str, str], None]) -> None:
    if (
        isinstance(length_m, bool)
        or not _finite(length_m)
        or not 0 < length_m <= MAX_NEEDLE_LENGTH_M
    ):
        add(
            "needle_length_m",
            f"the needle length must be a length within (0, {MAX_NEEDLE_LENGTH_M:g}] m, "
            f"got {quote(length_m)} m",
        )
        return
    if isinstance(rcm_m, bool) or not _finite(rcm_m) or not 0 < rcm_m < length_m:
        shown = f"{rcm_m * 1e3:g} mm" if _finite(rcm_m) else repr(rcm_m)
        add(
            "rcm_distance_m",
            f"the RCM distance from the tip ({shown}) must lie between 0 and the needle "
            f"length ({length_m * 1e3:g} mm)",
        )
