"""YAML robot specs: declare a robot without Python, beside its URDF.

A robot spec has the fields of :class:`~rcmcal.descriptors.RobotSpec`, in the units people
use (millimetres and degrees)::

    format_version: 1            # optional; the only version so far
    name: myarm                  # required: the name shown in messages and reports
    description: my lab's arm    # optional
    urdf: myarm.urdf             # required: path relative to this YAML file (or absolute)
    tip_frame: needle_tip        # required: a frame (link) of the URDF at the needle tip
    needle_axis: z               # optional (default z): x, -y, ... or [ax, ay, az], tip frame
    home:                        # optional: joint -> value; DEGREES for revolute and
      joint_2: 20                #   continuous joints, MILLIMETRES for prismatic ones;
      joint_3: 100               #   missing joints are 0
    aliases:                     # optional: short name -> <joint>.<component>
      d6: holder.x
    instrument_parameters: [d6, holder.y]   # optional: aliases or parameter names
    planes:                      # optional: exactly two working planes, world normals
      - {name: xz, normal: [0, 1, 0]}
      - {name: yz, normal: [1, 0, 0]}
    needle_length_mm: 35         # optional (default 35)
    rcm_distance_mm: 20          # optional (default 20)

:func:`load_robot_spec` validates every field (unknown keys, types, the URDF, joints, frames,
parameter names) and raises :class:`RobotSpecError` naming the file, the key and the fix.
:func:`dump_robot_spec` writes a spec back (SI in, mm and degrees out).
"""

from __future__ import annotations

import difflib
import math
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml

from rcmcal.descriptors import PlaneSpec, RobotSpec
from rcmcal.errors import RcmcalError
from rcmcal.robot import RobotModel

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
_NAMED_AXES = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}


class RobotSpecError(RcmcalError):
    """A YAML robot spec is malformed or does not match its URDF."""


def _suggest(word: str, choices: list[str] | tuple[str, ...]) -> str:
    close = difflib.get_close_matches(word, list(choices), n=1)
    return f" (did you mean {close[0]!r}?)" if close else ""


class _Reader:
    """Typed access to the spec's keys, every error prefixed with the file name."""

    def __init__(self, path: Path, data: Mapping[str, Any]) -> None:
        self.path = path
        self.data = data

    def fail(self, message: str) -> RobotSpecError:
        return RobotSpecError(f"robot spec {self.path}: {message}")

    def string(self, key: str, default: str | None = None) -> str:
        if key not in self.data:
            if default is None:
                raise self.fail(f"missing required key {key!r}")
            return default
        value = self.data[key]
        if not isinstance(value, str) or not value.strip():
            raise self.fail(f"{key!r} must be a non-empty string, got {_shown(value)}")
        return value.strip()

    def number(self, key: str, default: float, where: str | None = None) -> float:
        value = self.data.get(key, default)
        return _as_number(value, where or repr(key), self.fail)

    def mapping(self, key: str) -> Mapping[str, Any]:
        value = self.data.get(key) or {}
        if not isinstance(value, Mapping):
            raise self.fail(f"{key!r} must be a mapping (name: value), got {_shown(value)}")
        for name in value:
            if not isinstance(name, str):
                raise self.fail(f"{key!r}: keys must be strings, got {_shown(name)}")
        return value


def _shown(value: Any) -> str:
    kind = "null" if value is None else type(value).__name__
    return f"{kind} {value!r}" if value is not None else kind


def _as_number(value: Any, where: str, fail) -> float:  # noqa: ANN001
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise fail(f"{where} must be a number, got {_shown(value)}")
    if not math.isfinite(value):
        raise fail(f"{where} must be finite, got {value!r}")
    return float(value)


def _axis(value: Any, where: str, fail) -> tuple[float, float, float]:  # noqa: ANN001
    if isinstance(value, str):
        text = value.strip().lower()
        sign = -1.0 if text.startswith("-") else 1.0
        key = text.lstrip("+-")
        if key in _NAMED_AXES:
            return tuple(sign * v for v in _NAMED_AXES[key])
        raise fail(f"{where} must be x, y, z, -x, -y, -z or [ax, ay, az], got {value!r}")
    if not isinstance(value, list | tuple) or len(value) != 3:
        raise fail(f"{where} must be x, y, z, -x, -y, -z or [ax, ay, az], got {_shown(value)}")
    vector = tuple(_as_number(v, f"{where}[{i}]", fail) for i, v in enumerate(value))
    norm = math.sqrt(sum(v * v for v in vector))
    if norm < 1e-12:
        raise fail(f"{where} must not be the zero vector")
    return tuple(v / norm for v in vector)


def load_robot_spec(path: str | os.PathLike) -> RobotSpec:
    """Read and validate a YAML robot spec; returns a :class:`RobotSpec` in SI units.

    The URDF path is resolved relative to the YAML file. Raises :class:`RobotSpecError`
    (exit code 2 on the command line) naming the file, the key and what to do.
    """
    path = Path(path)
    if not path.is_file():
        raise RobotSpecError(f"robot spec not found: {path}")
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise RobotSpecError(f"cannot read robot spec {path}: {exc}") from None
    except yaml.YAMLError as exc:
        where = getattr(exc, "problem_mark", None)
        line = f" at line {where.line + 1}" if where is not None else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise RobotSpecError(f"robot spec {path}: invalid YAML{line}: {problem}") from None
    return robot_spec_from_dict(data, path)


def robot_spec_from_dict(data: Any, path: str | os.PathLike = "<robot spec>") -> RobotSpec:
    """Validate a parsed robot spec (see the module docstring); ``path`` locates the URDF."""
    path = Path(path)
    if not isinstance(data, Mapping):
        raise RobotSpecError(
            f"robot spec {path}: expected a mapping of keys ({', '.join(REQUIRED_KEYS)}, ...), "
            f"got {_shown(data)}"
        )
    reader = _Reader(path, data)
    for key in data:
        if key not in KNOWN_KEYS:
            raise reader.fail(
                f"unknown key {key!r}{_suggest(str(key), KNOWN_KEYS)}; "
                f"known keys: {', '.join(KNOWN_KEYS)}"
            )
    if "format_version" in data and data["format_version"] != FORMAT_VERSION:
        raise reader.fail(
            f"format_version {data['format_version']!r} is not supported "
            f"(this rcmcal reads version {FORMAT_VERSION})"
        )
    for key in REQUIRED_KEYS:
        if key not in data:
            raise reader.fail(f"missing required key {key!r}")

    name = reader.string("name")
    description = reader.string("description", f"robot spec {path.name}")
    urdf_text = reader.string("urdf")
    urdf = Path(urdf_text).expanduser()
    if not urdf.is_absolute():
        urdf = path.parent / urdf
    if not urdf.is_file():
        raise reader.fail(
            f"'urdf': file {urdf_text!r} not found (looked for {urdf}; "
            "a relative path is relative to the robot spec)"
        )
    try:
        model = RobotModel.load(urdf)
    except RcmcalError as exc:
        raise reader.fail(f"'urdf': {exc}") from None

    tip_frame = reader.string("tip_frame")
    if not model.model.existFrame(tip_frame):
        links = model.link_names()
        raise reader.fail(
            f"'tip_frame': {tip_frame!r} is not a frame of {urdf.name}"
            f"{_suggest(tip_frame, links)}; the end of its longest chain is "
            f"{model.longest_chain_end()!r}"
        )
    needle_axis = _axis(data.get("needle_axis", "z"), "'needle_axis'", reader.fail)

    home: dict[str, float] = {}
    for joint_name, value in reader.mapping("home").items():
        if joint_name not in model.joint_names:
            raise reader.fail(
                f"'home': unknown joint {joint_name!r}{_suggest(joint_name, model.joint_names)} "
                f"(movable joints: {', '.join(model.joint_names)})"
            )
        number = _as_number(value, f"'home.{joint_name}'", reader.fail)
        joint = model.movable_joint(joint_name)
        home[joint_name] = number * 1e-3 if joint.type == "prismatic" else math.radians(number)
    q_home = model.configuration(home)
    problems = model.limit_violations(q_home)
    if problems:
        raise reader.fail(f"'home' (degrees for revolute joints, mm for prismatic): {problems[0]}")

    parameter_names = [p.name for p in model.parameters]
    aliases: dict[str, str] = {}
    for alias, target in reader.mapping("aliases").items():
        if not isinstance(target, str):
            raise reader.fail(f"'aliases.{alias}' must be a parameter name, got {_shown(target)}")
        if target not in parameter_names:
            raise reader.fail(
                f"'aliases.{alias}': {target!r} is not a parameter of {urdf.name}"
                f"{_suggest(target, parameter_names)} (parameters are <joint>.<component>, "
                "component one of x y z roll pitch yaw offset)"
            )
        if alias in parameter_names:
            raise reader.fail(f"'aliases': alias {alias!r} is already a parameter name")
        aliases[alias] = target

    instrument = data.get("instrument_parameters") or []
    if not isinstance(instrument, list | tuple) or not all(isinstance(v, str) for v in instrument):
        raise reader.fail(
            f"'instrument_parameters' must be a list of parameter names, got {_shown(instrument)}"
        )
    known_names = list(aliases) + parameter_names
    for item in instrument:
        if item not in aliases and item not in parameter_names:
            raise reader.fail(
                f"'instrument_parameters': {item!r} is neither an alias nor a parameter of "
                f"{urdf.name}{_suggest(item, known_names)}"
            )
    if len(set(instrument)) != len(instrument):
        raise reader.fail("'instrument_parameters' lists a parameter twice")

    planes = _planes(data.get("planes"), reader)
    needle_length_mm = reader.number("needle_length_mm", DEFAULT_NEEDLE_LENGTH_MM)
    rcm_distance_mm = reader.number("rcm_distance_mm", DEFAULT_RCM_DISTANCE_MM)
    if needle_length_mm <= 0:
        raise reader.fail(f"'needle_length_mm' must be positive, got {needle_length_mm:g}")
    if not 0 < rcm_distance_mm < needle_length_mm:
        raise reader.fail(
            f"'rcm_distance_mm' ({rcm_distance_mm:g}) must lie between 0 and "
            f"'needle_length_mm' ({needle_length_mm:g})"
        )
    return RobotSpec(
        name=name,
        description=description,
        urdf=str(urdf.resolve()),
        tip_frame=tip_frame,
        needle_axis=needle_axis,
        home=home,
        aliases=aliases,
        instrument_parameters=tuple(instrument),
        planes=planes,
        needle_length_m=needle_length_mm * 1e-3,
        rcm_distance_m=rcm_distance_mm * 1e-3,
    )


def _planes(value: Any, reader: _Reader) -> tuple[PlaneSpec, ...]:
    if value is None or value == []:
        return ()
    if not isinstance(value, list) or len(value) != 2:
        raise reader.fail(
            "'planes' must be a list of exactly two {name, normal} entries (or left out to "
            f"derive them from the needle), got {_shown(value)}"
        )
    planes = []
    for index, item in enumerate(value):
        where = f"'planes[{index}]'"
        if not isinstance(item, Mapping) or set(item) != {"name", "normal"}:
            raise reader.fail(f"{where} must be a mapping with keys name and normal, got {item!r}")
        if not isinstance(item["name"], str) or not item["name"]:
            raise reader.fail(f"{where}.name must be a string, got {_shown(item['name'])}")
        planes.append(
            PlaneSpec(item["name"], _axis(item["normal"], f"{where}.normal", reader.fail))
        )
    if planes[0].name == planes[1].name:
        raise reader.fail(f"'planes': both planes are named {planes[0].name!r}")
    return tuple(planes)


def robot_spec_to_dict(spec: RobotSpec, relative_to: str | os.PathLike | None = None) -> dict:
    """The YAML-ready form of ``spec`` (mm, degrees); the URDF path relative to
    ``relative_to`` (a directory) when given."""
    model = RobotModel.load(spec.urdf)
    urdf = Path(spec.urdf)
    if relative_to is not None:
        urdf = Path(os.path.relpath(urdf.resolve(), Path(relative_to).resolve()))
    home = {}
    for joint, value in spec.home.items():
        kind = model.movable_joint(joint).type
        home[joint] = round(value * 1e3 if kind == "prismatic" else math.degrees(value), 9)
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
    spec: RobotSpec, path: str | os.PathLike | None = None, header: str = ""
) -> str:
    """YAML text of ``spec`` (URDF path relative to ``path``'s folder); written to ``path``
    when given. ``header`` is prepended as ``#`` comment lines."""
    folder = Path(path).parent if path is not None else None
    body = yaml.safe_dump(
        robot_spec_to_dict(spec, relative_to=folder), sort_keys=False, default_flow_style=None
    )
    comments = "".join(f"# {line}".rstrip() + "\n" for line in header.splitlines())
    comments += "# home: degrees for revolute joints, millimetres for prismatic joints\n"
    text = comments + body
    if path is not None:
        from rcmcal.io import atomic_write_text

        atomic_write_text(path, text)
    return text
