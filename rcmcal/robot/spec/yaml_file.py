"""The YAML edge of robot specs: :func:`load_robot_spec` reads and checks a spec file,
:func:`dump_robot_spec` writes one (SI in, mm and degrees out; see :mod:`rcmcal.robot.spec`)."""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml

from rcmcal.documents import FieldReader, quote, read_yaml_file
from rcmcal.errors import ArgumentError, RcmcalError
from rcmcal.geometry.plane import PlaneSpec, parse_axis
from rcmcal.robot.model import RobotModel
from rcmcal.robot.spec.declaration import (
    DEFAULT_NEEDLE_LENGTH_MM,
    DEFAULT_RCM_DISTANCE_MM,
    FORMAT_VERSION,
    KNOWN_KEYS,
    REQUIRED_KEYS,
    SPEC_FILE_BYTES,
    RobotSpec,
    RobotSpecError,
)
from rcmcal.robot.spec.declaration import suggest as _suggest
from rcmcal.robot.spec.validation import spec_problems
from rcmcal.units import joint_scale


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
