"""The YAML edge of robot specs: :func:`load_robot_spec` reads and checks a spec file,
:func:`dump_robot_spec` writes one (SI in, mm and degrees out; see :mod:`rcmcal.robot.spec`)."""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml

from rcmcal.documents import QUOTED, At, Field, Schema, quote, read_yaml_file, shown
from rcmcal.errors import ArgumentError, RcmcalError
from rcmcal.geometry.plane import PlaneSpec, parse_axis
from rcmcal.robot.model import RobotModel
from rcmcal.robot.spec.declaration import (
    DEFAULT_JOINT_OFFSET_DEG,
    DEFAULT_LINK_LENGTH_MM,
    DEFAULT_NEEDLE_LENGTH_MM,
    DEFAULT_RCM_DISTANCE_MM,
    FORMAT_VERSION,
    MAX_JOINT_OFFSET_DEG,
    MAX_LINK_LENGTH_MM,
    REQUIRED_KEYS,
    SPEC_FILE_BYTES,
    ArmAccuracy,
    RobotSpec,
    RobotSpecError,
)
from rcmcal.robot.spec.validation import spec_problems
from rcmcal.units import joint_scale

_TEXT = {"kind": "text", "nonempty": True}
_LENGTH = {"kind": "number", "unit": "mm"}
#: The spec file's keys (the spec against its URDF is checked by :func:`spec_problems`).
SCHEMA = Schema(
    (
        Field("name", **_TEXT),
        Field("urdf", **_TEXT),
        Field("tip_frame", **_TEXT),
        Field("format_version", default=FORMAT_VERSION),
        Field("description", default=None, **_TEXT),
        Field("needle_axis", default="z"),
        Field("home", "mapping", default={}, null_is_absent=True, means="(name: value)"),
        Field("aliases", "mapping", default={}, null_is_absent=True, means="(name: value)"),
        Field("instrument_parameters", default=None, null_is_absent=True),
        Field("planes", default=None),
        Field("needle_length_mm", default=DEFAULT_NEEDLE_LENGTH_MM, **_LENGTH),
        Field("rcm_distance_mm", default=DEFAULT_RCM_DISTANCE_MM, **_LENGTH),
        Field("arm_accuracy", "mapping", default={}, null_is_absent=True, means="(class)"),
    )
)
#: ``arm_accuracy``: the arm's accuracy class (half-widths; 0: exact).
ARM_ACCURACY = Schema(
    (
        Field("joint_offset_deg", "number", "deg", 0.0, MAX_JOINT_OFFSET_DEG,
              default=DEFAULT_JOINT_OFFSET_DEG),
        Field("link_length_mm", "number", "mm", 0.0, MAX_LINK_LENGTH_MM,
              default=DEFAULT_LINK_LENGTH_MM),
    )
)  # fmt: skip
_FINITE = Field("value", "number")


def _at(path: Path) -> At:
    """Where the spec file ``path``'s messages point: every one prefixed with the file name."""
    return At(f"robot spec {path}", RobotSpecError, phrasing=QUOTED)


def _axis(value: Any, where: str, at: At) -> tuple[float, float, float]:
    """A unit axis through the one axis parser (:func:`rcmcal.geometry.plane.parse_axis`)."""
    if not isinstance(value, str | list | tuple):
        at.fail(f"{where} must be x, y, z, -x, -y, -z or [ax, ay, az], got {shown(value)}")
    try:
        return parse_axis(value, where)
    except ArgumentError as exc:
        at.fail(f"{where}: {exc.message}")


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
    at = _at(path)
    if not isinstance(data, Mapping):
        at.fail(f"expected a mapping of keys ({', '.join(REQUIRED_KEYS)}, ...), got {shown(data)}")
    SCHEMA.known(data, at)
    version = data.get("format_version", FORMAT_VERSION)
    if type(version) is not int or version != FORMAT_VERSION:
        at.fail(
            f"format_version {quote(data['format_version'])} is not supported "
            f"(this rcmcal reads version {FORMAT_VERSION})"
        )
    values = SCHEMA.read(data, at)
    urdf, model = _urdf(at, values["urdf"].strip(), path)
    spec = RobotSpec(
        name=values["name"].strip(),
        description=(values["description"] or f"robot spec {path.name}").strip(),
        urdf=str(urdf.resolve()),
        tip_frame=values["tip_frame"].strip(),
        needle_axis=_axis(values["needle_axis"], "'needle_axis'", at),
        home=_home_si(at, values["home"], model),
        aliases=_aliases(at, values["aliases"]),
        instrument_parameters=_instrument(at, values["instrument_parameters"]),
        planes=_planes(at, values["planes"]),
        needle_length_m=values["needle_length_mm"] * 1e-3,
        rcm_distance_m=values["rcm_distance_mm"] * 1e-3,
        arm_accuracy=ArmAccuracy(
            **ARM_ACCURACY.read(values["arm_accuracy"], at.child("arm_accuracy"))
        ),
    )
    problems = spec_problems(spec, model)
    if problems:
        key = problems[0].key
        at.fail(f"{_YAML_KEYS.get(key, repr(key))}: {problems[0].message}")
    return spec, model


def _urdf(at: At, urdf_text: str, path: Path) -> tuple[Path, RobotModel]:
    """The URDF path (relative to the spec) and its model."""
    urdf = Path(urdf_text).expanduser()
    if not urdf.is_absolute():
        urdf = path.parent / urdf
    if not urdf.is_file():
        at.fail(
            f"'urdf': file {quote(urdf_text)} not found (looked for {urdf}; "
            "a relative path is relative to the robot spec)"
        )
    try:
        return urdf, RobotModel.load(urdf)
    except RcmcalError as exc:
        at.fail(f"'urdf': {exc}")


def _home_si(at: At, home_given: Mapping[str, Any], model: RobotModel) -> dict[str, float]:
    """``home`` in SI: degrees -> rad for revolute joints, mm -> m for prismatic ones (an
    unknown joint is kept as given, for :func:`spec_problems` to name)."""
    home: dict[str, float] = {}
    for joint_name, value in home_given.items():
        number = _FINITE.check(value, at.child("home"), joint_name)
        if joint_name not in model.joint_names:
            home[joint_name] = number
            continue
        home[joint_name] = number * joint_scale(model.movable_joint(joint_name).type)
    return home


def _aliases(at: At, given: Mapping[str, Any]) -> dict[str, str]:
    aliases = {}
    for alias, target in given.items():
        if not isinstance(target, str):
            at.fail(f"'aliases.{alias}' must be a parameter name, got {shown(target)}")
        aliases[alias] = target
    return aliases


def _instrument(at: At, instrument: Any) -> tuple[str, ...]:
    instrument = instrument or []
    if not isinstance(instrument, list | tuple) or not all(isinstance(v, str) for v in instrument):
        at.fail(
            f"'instrument_parameters' must be a list of parameter names, got {shown(instrument)}"
        )
    return tuple(instrument)


def _planes(at: At, value: Any) -> tuple[PlaneSpec, ...]:
    """The planes' shape (a list of {name, normal}); how many, and their names, are checked
    by :func:`spec_problems`."""
    if value is None or value == []:
        return ()
    if not isinstance(value, list):
        at.fail(
            "'planes' must be a list of exactly two {name, normal} entries (or left out to "
            f"derive them from the needle), got {shown(value)}"
        )
    planes = []
    for index, item in enumerate(value):
        where = f"'planes[{index}]'"
        if not isinstance(item, Mapping) or set(item) != {"name", "normal"}:
            at.fail(f"{where} must be a mapping with keys name and normal, got {quote(item)}")
        if not isinstance(item["name"], str) or not item["name"]:
            at.fail(f"{where}.name must be a string, got {shown(item['name'])}")
        planes.append(PlaneSpec(item["name"], _axis(item["normal"], f"{where}.normal", at)))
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
    if not spec.arm_accuracy.is_default:
        document["arm_accuracy"] = {
            "joint_offset_deg": spec.arm_accuracy.joint_offset_deg,
            "link_length_mm": spec.arm_accuracy.link_length_mm,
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
