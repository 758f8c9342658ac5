"""YAML robot specs: declare a robot without Python, beside its URDF.

A robot spec has the fields of :class:`~rcmcal.robot.spec.RobotSpec`, in the units people
use (millimetres and degrees)::

    format_version: 1            # optional; the only version so far
    name: myarm                  # required: the name shown in messages and reports
    description: my lab's arm    # optional
    urdf: myarm.urdf             # required: path relative to this YAML file (or absolute)
    tip_frame: needle_tip        # required: a frame (link) of the URDF at the needle tip
    needle_axis: z               # optional (default z): x, -y, ... or [ax, ay, az], tip frame
    home:                        # optional: joint -> value; DEGREES for revolute and
      joint_2: 20                #   continuous joints, MILLIMETRES for prismatic ones;
      joint_3: 100               #   missing joints are 0; without home: a bare URDF's derived one
    aliases:                     # optional: short name -> <joint>.<component>
      d6: holder.x
    instrument_parameters: [d6, holder.y]   # optional: aliases or parameter names
    planes:                      # optional: exactly two working planes, world normals
      - {name: xz, normal: [0, 1, 0]}
      - {name: yz, normal: [1, 0, 0]}
    needle_length_mm: 35         # optional (default 35)
    rcm_distance_mm: 20          # optional (default 20)

:func:`load_robot_spec` checks the YAML's shape (unknown keys, types, units) and then the
spec against its URDF with :func:`spec_problems`, raising :class:`RobotSpecError` naming the
file, the key and the fix. :func:`spec_problems` is the one robot-spec validation: the YAML
loader, :func:`rcmcal.robot.resolve.resolve_robot` (through :func:`check_spec`) and
:func:`rcmcal.testing.check_robot_spec` all use it, so a robot declared in YAML, by a plugin or
by a test meets the same rules. :func:`dump_robot_spec` writes a spec back (SI in, mm and
degrees out).
"""

from __future__ import annotations

import difflib
import math
import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from rcmcal.documents import FieldReader, quote, read_yaml_file
from rcmcal.errors import ArgumentError, RcmcalError
from rcmcal.geometry.plane import PlaneSpec, parse_axis
from rcmcal.robot.model import RobotModel
from rcmcal.units import joint_scale

#: A software RCM needs at least this many movable joints (tip position and needle direction).
MIN_MOVABLE_JOINTS = 5
#: Largest robot spec read, bytes (a spec is a few hundred).
SPEC_FILE_BYTES = 1 << 20


@dataclass(frozen=True)
class RobotSpec:
    """A robot as a plugin registers it.

    Attributes:
        name: registered name, used as ``ROBOT`` on the command line.
        description: one line shown by ``rcmcal robots``.
        urdf: path of the URDF file (use :func:`rcmcal.robot.model.shipped_urdf` for package data).
        tip_frame: name of the frame at the needle tip.
        needle_axis: needle direction hub -> tip, in the tip frame (unit vector).
        home: joint positions of the home pose, by joint name (m or rad); missing joints are 0.
        aliases: paper-style names for parameters, ``{"d5": "d5.x"}``.
        instrument_parameters: parameter names (aliases allowed) that change when an
            instrument is assembled: the ones a calibration adjusts.
        planes: optional fixed working planes (exactly two); derived when empty.
        needle_length_m: shoulder-to-tip needle length.
        rcm_distance_m: RCM distance from the tip.
    """

    name: str
    description: str
    urdf: str
    tip_frame: str
    needle_axis: tuple[float, float, float] = (0.0, 0.0, 1.0)
    home: Mapping[str, float] = field(default_factory=dict)
    aliases: Mapping[str, str] = field(default_factory=dict)
    instrument_parameters: tuple[str, ...] = ()
    planes: tuple[PlaneSpec, ...] = ()
    needle_length_m: float = 0.035
    rcm_distance_m: float = 0.020


FORMAT_VERSION = 1
REQUIRED_KEYS = ("name", "urdf", "tip_frame")
OPTIONAL_KEYS = (
    "format_version",
    "description",
    "needle_axis",
    "home",
    "aliases",
    "instrument_parameters",
    "planes",
    "needle_length_mm",
    "rcm_distance_mm",
)
KNOWN_KEYS = REQUIRED_KEYS + OPTIONAL_KEYS
DEFAULT_NEEDLE_LENGTH_MM = 35.0
DEFAULT_RCM_DISTANCE_MM = 20.0
#: Longest needle (shoulder to tip) a spec may declare, m: longer is a unit mistake.
MAX_NEEDLE_LENGTH_M = 1.0


class RobotSpecError(RcmcalError):
    """A YAML robot spec is malformed or does not match its URDF."""


def _suggest(word: str, choices: list[str] | tuple[str, ...]) -> str:
    close = difflib.get_close_matches(word, list(choices), n=1)
    return f" (did you mean {quote(close[0])}?)" if close else ""


def _reader(path: Path) -> FieldReader:
    """The field reader of the spec file ``path``: every error prefixed with the file name."""
    return FieldReader(f"robot spec {path}", RobotSpecError)


def _axis(value: Any, where: str, reader: FieldReader) -> tuple[float, float, float]:
    """A unit axis through the one axis parser (:func:`rcmcal.geometry.plane.parse_axis`)."""
    if not isinstance(value, str | list | tuple):
        reader.fail(
            f"{where} must be x, y, z, -x, -y, -z or [ax, ay, az], got {reader.shown(value)}"
        )
    try:
        return parse_axis(value, where)
    except ArgumentError as exc:
        reader.fail(f"{where}: {exc.message}")


# -- the one robot-spec validation ---------------------------------------------------------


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


# -- the YAML edge ---------------------------------------------------------------------------


def load_robot_spec(path: str | os.PathLike) -> RobotSpec:
    """Read and validate a YAML robot spec; returns a :class:`RobotSpec` in SI units.

    The URDF path is resolved relative to the YAML file. Raises :class:`RobotSpecError`
    (exit code 2 on the command line) naming the file, the key and what to do.
    """
    return load_robot_spec_and_model(path)[0]


def load_robot_spec_and_model(path: str | os.PathLike) -> tuple[RobotSpec, RobotModel]:
    """:func:`load_robot_spec`, with the whole URDF it loaded to check the spec (a resolver
    models the chain from it instead of loading the file again)."""
    path = Path(path)
    if not path.exists():
        raise RobotSpecError(f"robot spec not found: {path}")
    data = read_yaml_file(path, "robot spec", RobotSpecError, limit=SPEC_FILE_BYTES)
    return _spec_and_model(data, path)


#: How a problem's RobotSpec field (SI) is named in the YAML (mm, degrees).
_YAML_KEYS = {
    "home": "'home' (degrees for revolute joints, mm for prismatic)",
    "needle_length_m": "'needle_length_mm'",
    "rcm_distance_m": "'rcm_distance_mm'",
}


def robot_spec_from_dict(data: Any, path: str | os.PathLike = "<robot spec>") -> RobotSpec:
    """Validate a parsed robot spec (see the module docstring); ``path`` locates the URDF.

    The YAML's shape and units are checked here; the spec against its URDF by
    :func:`spec_problems`, the first problem raised naming its YAML key.
    """
    return _spec_and_model(data, path)[0]


def _spec_and_model(data: Any, path: str | os.PathLike) -> tuple[RobotSpec, RobotModel]:
    path = Path(path)
    reader = _reader(path)
    data = _checked_keys(data, reader)
    name = reader.text(data, "name")
    description = reader.text(data, "description", f"robot spec {path.name}")
    urdf, model = _urdf(reader, data, path)
    spec = RobotSpec(
        name=name,
        description=description,
        urdf=str(urdf.resolve()),
        tip_frame=reader.text(data, "tip_frame"),
        needle_axis=_axis(data.get("needle_axis", "z"), "'needle_axis'", reader),
        home=_home_si(reader, data, model),
        aliases=_aliases(reader, data),
        instrument_parameters=_instrument(reader, data),
        planes=_planes(reader, data.get("planes")),
        needle_length_m=_millimetres(reader, data, "needle_length_mm", DEFAULT_NEEDLE_LENGTH_MM),
        rcm_distance_m=_millimetres(reader, data, "rcm_distance_mm", DEFAULT_RCM_DISTANCE_MM),
    )
    problems = spec_problems(spec, model)
    if problems:
        key = problems[0].key
        reader.fail(f"{_YAML_KEYS.get(key, repr(key))}: {problems[0].message}")
    return spec, model


def _millimetres(reader: FieldReader, data: Mapping[str, Any], key: str, default: float) -> float:
    """The length ``data[key]`` (mm; ``default`` when absent) in metres."""
    return reader.finite(data.get(key, default), repr(key)) * 1e-3


def _checked_keys(data: Any, reader: FieldReader) -> Mapping[str, Any]:
    """``data`` when it is a mapping with known keys, the required ones and our version."""
    if not isinstance(data, Mapping):
        reader.fail(
            f"expected a mapping of keys ({', '.join(REQUIRED_KEYS)}, ...), "
            f"got {reader.shown(data)}"
        )
    for key in data:
        if key not in KNOWN_KEYS:
            reader.fail(
                f"unknown key {quote(key)}{_suggest(str(key), KNOWN_KEYS)}; "
                f"known keys: {', '.join(KNOWN_KEYS)}"
            )
    version = data.get("format_version", FORMAT_VERSION)
    if type(version) is not int or version != FORMAT_VERSION:
        reader.fail(
            f"format_version {quote(data['format_version'])} is not supported "
            f"(this rcmcal reads version {FORMAT_VERSION})"
        )
    for key in REQUIRED_KEYS:
        if key not in data:
            reader.fail(f"missing required key {quote(key)}")
    return data


def _urdf(reader: FieldReader, data: Mapping[str, Any], path: Path) -> tuple[Path, RobotModel]:
    """The URDF path (relative to the spec) and its model."""
    urdf_text = reader.text(data, "urdf")
    urdf = Path(urdf_text).expanduser()
    if not urdf.is_absolute():
        urdf = path.parent / urdf
    if not urdf.is_file():
        reader.fail(
            f"'urdf': file {quote(urdf_text)} not found (looked for {urdf}; "
            "a relative path is relative to the robot spec)"
        )
    try:
        return urdf, RobotModel.load(urdf)
    except RcmcalError as exc:
        reader.fail(f"'urdf': {exc}")


def _home_si(reader: FieldReader, data: Mapping[str, Any], model: RobotModel) -> dict[str, float]:
    """``home`` in SI: degrees -> rad for revolute joints, mm -> m for prismatic ones (an
    unknown joint is kept as given, for :func:`spec_problems` to name)."""
    home: dict[str, float] = {}
    for joint_name, value in reader.table(data, "home").items():
        number = reader.finite(value, f"'home.{joint_name}'")
        if joint_name not in model.joint_names:
            home[joint_name] = number
            continue
        home[joint_name] = number * joint_scale(model.movable_joint(joint_name).type)
    return home


def _aliases(reader: FieldReader, data: Mapping[str, Any]) -> dict[str, str]:
    aliases = {}
    for alias, target in reader.table(data, "aliases").items():
        if not isinstance(target, str):
            reader.fail(f"'aliases.{alias}' must be a parameter name, got {reader.shown(target)}")
        aliases[alias] = target
    return aliases


def _instrument(reader: FieldReader, data: Mapping[str, Any]) -> tuple[str, ...]:
    instrument = data.get("instrument_parameters") or []
    if not isinstance(instrument, list | tuple) or not all(isinstance(v, str) for v in instrument):
        reader.fail(
            "'instrument_parameters' must be a list of parameter names, "
            f"got {reader.shown(instrument)}"
        )
    return tuple(instrument)


def _planes(reader: FieldReader, value: Any) -> tuple[PlaneSpec, ...]:
    """The planes' shape (a list of {name, normal}); how many, and their names, are checked
    by :func:`spec_problems`."""
    if value is None or value == []:
        return ()
    if not isinstance(value, list):
        reader.fail(
            "'planes' must be a list of exactly two {name, normal} entries (or left out to "
            f"derive them from the needle), got {reader.shown(value)}"
        )
    planes = []
    for index, item in enumerate(value):
        where = f"'planes[{index}]'"
        if not isinstance(item, Mapping) or set(item) != {"name", "normal"}:
            reader.fail(f"{where} must be a mapping with keys name and normal, got {quote(item)}")
        if not isinstance(item["name"], str) or not item["name"]:
            reader.fail(f"{where}.name must be a string, got {reader.shown(item['name'])}")
        planes.append(PlaneSpec(item["name"], _axis(item["normal"], f"{where}.normal", reader)))
    return tuple(planes)


def robot_spec_to_dict(
    spec: RobotSpec,
    relative_to: str | os.PathLike | None = None,
    model: RobotModel | None = None,
) -> dict:
    """The YAML-ready form of ``spec`` (mm, degrees); the URDF path relative to
    ``relative_to`` (a directory) when given. ``model``: the URDF's model, when it is not
    (yet) at ``spec.urdf``."""
    model = model or RobotModel.load(spec.urdf)
    urdf = Path(spec.urdf)
    if relative_to is not None:
        urdf = Path(os.path.relpath(urdf.resolve(), Path(relative_to).resolve()))
    home = {}
    for joint, value in spec.home.items():
        home[joint] = round(value / joint_scale(model.movable_joint(joint).type), 9)
    document: dict[str, Any] = {
        "format_version": FORMAT_VERSION,
        "name": spec.name,
        "description": spec.description,
        "urdf": urdf.as_posix(),
        "tip_frame": spec.tip_frame,
        "needle_axis": [float(v) for v in spec.needle_axis],
        "home": home,
        "aliases": dict(spec.aliases),
        "instrument_parameters": list(spec.instrument_parameters),
        "needle_length_mm": round(spec.needle_length_m * 1e3, 9),
        "rcm_distance_mm": round(spec.rcm_distance_m * 1e3, 9),
    }
    if spec.planes:
        document["planes"] = [
            {"name": p.name, "normal": [float(v) for v in p.normal]} for p in spec.planes
        ]
    return document


def dump_robot_spec(
    spec: RobotSpec,
    path: str | os.PathLike | None = None,
    header: str = "",
    write: bool = True,
    model: RobotModel | None = None,
) -> str:
    """YAML text of ``spec`` (URDF path relative to ``path``'s folder); written to ``path``
    when given and ``write``. ``header`` is prepended as ``#`` comment lines. ``model``: the
    URDF's model, when it is not (yet) at ``spec.urdf``."""
    folder = Path(path).parent if path is not None else None
    body = yaml.safe_dump(
        robot_spec_to_dict(spec, relative_to=folder, model=model),
        sort_keys=False,
        default_flow_style=None,
    )
    comments = "".join(f"# {line}".rstrip() + "\n" for line in header.splitlines())
    comments += "# home: degrees for revolute joints, millimetres for prismatic joints\n"
    text = comments + body
    if path is not None and write:
        from rcmcal.files import atomic_write_text

        atomic_write_text(path, text)
    return text
