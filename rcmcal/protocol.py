"""The calibration protocol: what to adjust in which plane, written from an :class:`Analysis`.

A protocol is a plain document (YAML on disk, the same content as JSON with ``--json``) in
user units (mm, degrees). :func:`load_protocol` validates it with precise messages, and
:func:`check_robot` refuses to apply it to a robot whose URDF structure differs.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from rcmcal.analysis import CLASSES, Analysis, user_scale, user_unit
from rcmcal.errors import RcmcalError

FORMAT_VERSION = 1
DEFAULT_TOLERANCE_MM = 0.5
DEFAULT_TOLERANCE_DEG = 1.0


class ProtocolError(RcmcalError):
    """A protocol file that cannot be used."""


def _r(value: float, digits: int = 6) -> float:
    return float(round(float(value), digits))


def build_protocol(
    analysis: Analysis,
    tolerance_mm: float = DEFAULT_TOLERANCE_MM,
    tolerance_deg: float = DEFAULT_TOLERANCE_DEG,
) -> dict[str, Any]:
    """The protocol document of an analysis (SPEC.md ``rcmcal protocol`` keys and more)."""
    setup, settings, model = analysis.setup, analysis.settings, analysis.setup.model
    instrument = set(setup.instrument_parameters)
    display = setup.display
    parameters = []
    for name in analysis.parameters:
        p = model.parameter(name)
        parameters.append(
            {
                "name": display(name),
                "urdf_parameter": name,
                "joint": p.joint,
                "component": p.component,
                "unit": user_unit(model, name),
                "nominal": _r(p.nominal / user_scale(model, name), 9),
                "instrument": name in instrument,
                "effects": {
                    plane: {
                        "position_mm": _r(e.position_mm),
                        "deviation_deg": _r(e.deviation_deg),
                        "class": e.cls,
                    }
                    for plane, e in analysis.effects[name].items()
                },
            }
        )
    columns = list(analysis.parameters)
    steps = []
    for plane in analysis.planes:
        roles = {"position": "position_mm", "deviation": "deviation_deg"}
        step: dict[str, Any] = {
            "plane": plane.name,
            "position": [],
            "deviation": [],
            "gains": {"position": {}, "deviation": {}},
        }
        for name in analysis.parameters:
            if name not in instrument:
                continue
            cls = analysis.effects[name][plane.name].cls
            for role, quantity in roles.items():
                if role[:3] not in cls:
                    continue
                row = analysis.sensitivity_rows.index((plane.name, quantity))
                step[role].append(display(name))
                # software change (mm or deg) per unit of measured error: the inverse sensitivity
                step["gains"][role][display(name)] = _r(
                    1.0 / analysis.sensitivity[row, columns.index(name)]
                )
        steps.append(step)
    ident = dict(analysis.identifiability)
    for key in ("parameters", "identifiable", "not_identifiable"):
        ident[key] = [display(n) for n in ident.get(key, [])]
    ident["observed_by"] = {
        k: [display(n) for n in v] for k, v in ident.get("observed_by", {}).items()
    }
    if ident.get("singular_values"):
        ident["singular_values"] = [_r(v) for v in ident["singular_values"]]
        ident["condition_number"] = (
            _r(ident["condition_number"]) if ident["condition_number"] else None
        )
    return {
        "format_version": FORMAT_VERSION,
        "robot": setup.name,
        "urdf": str(setup.spec.urdf),
        "urdf_checksum": model.checksum,
        "dof": model.dof,
        "tip_frame": setup.spec.tip_frame,
        "tip_frame_reason": setup.tip_frame_reason,
        "needle_axis": [float(v) for v in setup.needle.axis],
        "home": [
            {"joint": n, "value": _r(v * 1e3, 9), "unit": "mm"}
            if model.movable_joint(n).type == "prismatic"
            else {"joint": n, "value": _r(math.degrees(v), 9), "unit": "deg"}
            for n, v in zip(model.joint_names, setup.home)
        ],
        "rcm_distance_mm": _r(setup.rcm_distance_m * 1e3),
        "needle_length_mm": _r(setup.needle_length_m * 1e3),
        "amplitude_deg": _r(settings.amplitude_deg),
        "repetitions": settings.repetitions,
        "samples_per_cycle": settings.samples_per_cycle,
        "delta_mm": _r(settings.delta_mm),
        "delta_deg": _r(settings.delta_deg),
        "thresholds": {
            "position_mm": settings.position_threshold_mm,
            "deviation_deg": settings.deviation_threshold_deg,
        },
        "planes": [
            {"name": p.name, "normal": [_r(v, 12) for v in p.normal]} for p in analysis.planes
        ],
        "parameters": parameters,
        "coupled": [[display(n) for n in group] for group in analysis.coupled],
        "identifiability": ident,
        "steps": steps,
        "tolerance": {"position_mm": tolerance_mm, "deviation_deg": tolerance_deg},
        "sensitivity": {
            "rows": [{"plane": p, "quantity": q} for p, q in analysis.sensitivity_rows],
            "parameters": [display(n) for n in columns],
            "units": "row unit (mm or deg) per mm or per deg of the parameter",
            "matrix": [[_r(v, 9) for v in row] for row in analysis.sensitivity],
        },
        "warnings": list(analysis.warnings),
    }


# -- files ---------------------------------------------------------------------------------

REQUIRED = {
    "format_version": int,
    "robot": str,
    "urdf_checksum": str,
    "dof": int,
    "tip_frame": str,
    "rcm_distance_mm": (int, float),
    "needle_length_mm": (int, float),
    "amplitude_deg": (int, float),
    "planes": list,
    "parameters": list,
    "steps": list,
    "tolerance": dict,
    "sensitivity": dict,
}


def dump_yaml(protocol: dict[str, Any]) -> str:
    import yaml

    header = "# rcmcal calibration protocol (units: mm and degrees)\n"
    return header + yaml.safe_dump(protocol, sort_keys=False, default_flow_style=None, width=100)


def load_protocol(path: str | Path) -> dict[str, Any]:
    """Read and validate a protocol file (YAML or JSON). Raises ProtocolError."""
    import yaml

    path = Path(path)
    if not path.is_file():
        raise ProtocolError(f"protocol file not found: {path}")
    try:
        document = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (yaml.YAMLError, UnicodeDecodeError) as exc:
        first = str(exc).splitlines()[0]
        raise ProtocolError(f"protocol {path}: not valid YAML ({first})") from None
    validate_protocol(document, str(path))
    return document


def _fail(source: str, where: str, message: str) -> None:
    raise ProtocolError(f"protocol {source}: {where}: {message}")


def validate_protocol(document: Any, source: str = "<protocol>") -> None:
    """Check structure and types; the first problem found is reported precisely."""
    if not isinstance(document, dict):
        raise ProtocolError(f"protocol {source}: expected a mapping at the top level")
    for key, kind in REQUIRED.items():
        if key not in document:
            _fail(source, key, "missing")
        if not isinstance(document[key], kind) or isinstance(document[key], bool):
            _fail(source, key, f"expected {_kind_name(kind)}, got {type(document[key]).__name__}")
    if document["format_version"] != FORMAT_VERSION:
        _fail(
            source,
            "format_version",
            f"{document['format_version']} is not supported (this rcmcal reads {FORMAT_VERSION})",
        )
    planes = document["planes"]
    if len(planes) != 2:
        _fail(source, "planes", f"expected exactly two planes, got {len(planes)}")
    plane_names = []
    for i, plane in enumerate(planes):
        if not isinstance(plane, dict) or not isinstance(plane.get("name"), str):
            _fail(source, f"planes[{i}]", "needs a name")
        normal = plane.get("normal")
        if not (
            isinstance(normal, list) and len(normal) == 3 and all(_is_number(v) for v in normal)
        ):
            _fail(source, f"planes[{i}].normal", "expected three numbers")
        if not math.isclose(float(np.linalg.norm(normal)), 1.0, abs_tol=1e-6):
            _fail(source, f"planes[{i}].normal", "must be a unit vector")
        plane_names.append(plane["name"])
    names = []
    for i, parameter in enumerate(document["parameters"]):
        if not isinstance(parameter, dict) or not isinstance(parameter.get("name"), str):
            _fail(source, f"parameters[{i}]", "needs a name")
        if not isinstance(parameter.get("urdf_parameter"), str):
            _fail(source, f"parameters[{i}].urdf_parameter", "missing")
        if parameter.get("unit") not in ("mm", "deg"):
            _fail(source, f"parameters[{i}].unit", "must be mm or deg")
        for plane, effect in (parameter.get("effects") or {}).items():
            if plane not in plane_names:
                _fail(source, f"parameters[{i}].effects", f"unknown plane {plane!r}")
            if effect.get("class") not in CLASSES:
                _fail(
                    source,
                    f"parameters[{i}].effects.{plane}.class",
                    f"must be one of {', '.join(CLASSES)}",
                )
        names.append(parameter["name"])
    for i, step in enumerate(document["steps"]):
        if not isinstance(step, dict):
            _fail(source, f"steps[{i}]", "expected a mapping")
        if step.get("plane") not in plane_names:
            _fail(
                source,
                f"steps[{i}].plane",
                f"unknown plane {step.get('plane')!r} (planes: {', '.join(plane_names)})",
            )
        for role in ("position", "deviation"):
            values = step.get(role, [])
            if not isinstance(values, list):
                _fail(source, f"steps[{i}].{role}", "expected a list of parameter names")
            for j, name in enumerate(values):
                if name not in names:
                    _fail(source, f"steps[{i}].{role}[{j}]", f"unknown parameter {name!r}")
    tolerance = document["tolerance"]
    for key in ("position_mm", "deviation_deg"):
        if not _is_number(tolerance.get(key)) or tolerance[key] <= 0:
            _fail(source, f"tolerance.{key}", "expected a positive number")
    sens = document["sensitivity"]
    matrix, rows, columns = sens.get("matrix"), sens.get("rows"), sens.get("parameters")
    if not (isinstance(matrix, list) and isinstance(rows, list) and isinstance(columns, list)):
        _fail(source, "sensitivity", "needs rows, parameters and matrix")
    if len(matrix) != len(rows) or any(
        not isinstance(r, list) or len(r) != len(columns) or not all(_is_number(v) for v in r)
        for r in matrix
    ):
        _fail(
            source,
            "sensitivity.matrix",
            f"expected {len(rows)} rows of {len(columns)} numbers (rows x parameters)",
        )


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _kind_name(kind: Any) -> str:
    if isinstance(kind, tuple):
        return "a number"
    return {int: "an integer", str: "a string", list: "a list", dict: "a mapping"}[kind]


def check_robot(protocol: dict[str, Any], checksum: str, source: str = "the protocol") -> None:
    """Refuse a protocol written for a robot with a different URDF structure."""
    if protocol["urdf_checksum"] != checksum:
        raise ProtocolError(
            f"{source} was generated for a different robot (URDF structure checksum "
            f"{protocol['urdf_checksum'][:12]}..., this robot's is {checksum[:12]}...); "
            "run `rcmcal protocol` for this robot"
        )


def setup_from_protocol(protocol: dict[str, Any], robot: str | None = None):  # noqa: ANN201
    """The robot a protocol was made for, with the protocol's tip frame, needle, home pose,
    aliases, instrument parameters and planes. ``robot`` (name or URDF) overrides where the
    URDF is found; a registered name is looked up, else the protocol's ``urdf`` path is used."""
    from rcmcal.descriptors import PlaneSpec, RobotSpec
    from rcmcal.plugins import default_registry
    from rcmcal.robot_setup import resolve_robot

    registry = default_registry()
    name = robot or protocol["robot"]
    if name in registry.robots and not Path(name).is_file():
        urdf = registry.robot(name).urdf
    elif robot and robot.endswith((".yaml", ".yml")):
        from rcmcal.robotspec import load_robot_spec

        urdf = load_robot_spec(robot).urdf
    elif robot:
        urdf = robot
    else:
        urdf = protocol.get("urdf", "")
    if not urdf or not Path(urdf).is_file():
        raise ProtocolError(
            f"cannot find the URDF of robot {name!r} ({urdf or 'no urdf in the protocol'}); "
            "give the robot name or URDF path"
        )
    from rcmcal.robot import RobotModel

    check_robot(protocol, RobotModel.load(urdf).checksum, f"the protocol of {protocol['robot']!r}")
    home = {}
    for item in protocol.get("home", []):
        value = float(item["value"])
        home[item["joint"]] = value * 1e-3 if item["unit"] == "mm" else math.radians(value)
    aliases = {
        p["name"]: p["urdf_parameter"]
        for p in protocol["parameters"]
        if p["name"] != p["urdf_parameter"]
    }
    spec = RobotSpec(
        name=protocol["robot"],
        description=f"from protocol of {protocol['robot']}",
        urdf=str(urdf),
        tip_frame=protocol["tip_frame"],
        needle_axis=tuple(float(v) for v in protocol.get("needle_axis", (0.0, 0.0, 1.0))),
        home=home,
        aliases=aliases,
        instrument_parameters=tuple(p["name"] for p in protocol["parameters"] if p["instrument"]),
        planes=tuple(
            PlaneSpec(p["name"], tuple(float(v) for v in p["normal"])) for p in protocol["planes"]
        ),
        needle_length_m=float(protocol["needle_length_mm"]) * 1e-3,
        rcm_distance_m=float(protocol["rcm_distance_mm"]) * 1e-3,
    )
    return resolve_robot(name, spec=spec)


def with_software_urdf(setup, urdf: str | Path):  # noqa: ANN001, ANN201
    """``setup`` whose software model takes its parameter values from another URDF file of
    the same robot (e.g. the previous calibration's output)."""
    from dataclasses import replace

    from rcmcal.robot import RobotModel

    current = RobotModel.load(urdf, setup.model.tip_frame, setup.model.description)
    if current.checksum != setup.model.checksum:
        raise ProtocolError(
            f"{urdf} is not the same robot as {setup.spec.urdf} (different URDF structure)"
        )
    software = setup.model.with_values(current.values)
    return replace(setup, model=software, needle=setup.needle.on(software))
