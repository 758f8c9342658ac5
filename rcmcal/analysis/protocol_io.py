"""The protocol document <-> :class:`rcmcal.analysis.protocol.Protocol`, read through the schemas.

:func:`parse_protocol` checks every field (presence, type, range; booleans are not numbers,
NaN and infinities are refused) and reports the first problem as
``protocol FILE: KEY: expected ..., got VALUE`` (the fields are declared in
:mod:`.protocol_fields`). :func:`protocol_document` writes the same document back (the file
format of ``format_version`` 1). The files: :func:`load_protocol` reads one (YAML or JSON),
:func:`dump_yaml` gives its text.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from rcmcal.analysis.analyzer import QUANTITIES, AnalysisSettings, Tolerance
from rcmcal.analysis.protocol import (
    FORMAT_VERSION,
    ROLE_QUANTITY,
    EffectEntry,
    HomeValue,
    Identifiability,
    ParameterEntry,
    Protocol,
    ProtocolError,
    Sensitivity,
    Step,
)
from rcmcal.analysis.protocol_fields import (
    EFFECT,
    HOME,
    IDENTIFIABILITY,
    MAX_PARAMETERS,
    PARAMETER,
    PLANE,
    PROTOCOL_FILE_BYTES,
    SENSITIVITY,
    STEP,
    THRESHOLDS,
    TOLERANCE,
    TOP,
    VALUE,
    WORD,
)
from rcmcal.documents import EXPECTED, At, Field, Schema, quote, read_yaml_file
from rcmcal.geometry.plane import PlaneSpec

# -- reading: the fields are declared in protocol_fields -----------------------------------------


def _entries(schema: Schema, items: list, at: At, key: str) -> list[dict[str, Any]]:
    """Each mapping of the list ``items`` (under ``key``) read with ``schema``."""
    return [schema.read(item, at.child(f"{key}[{i}]")) for i, item in enumerate(items)]


def _planes(at: At, doc: dict) -> tuple[PlaneSpec, PlaneSpec]:
    planes = _entries(PLANE, doc["planes"], at, "planes")
    if len(planes) != 2:
        at.fail(f"planes: expected exactly two planes, got {len(planes)}")
    entries = []
    for i, plane in enumerate(planes):
        normal = plane["normal"]
        if not any(normal):
            at.fail(f"planes[{i}].normal: must not be zero")
        if not math.isclose(math.hypot(*normal), 1.0, abs_tol=1e-6):
            at.fail(f"planes[{i}].normal: must be a unit vector, got {list(normal)}")
        entries.append(PlaneSpec(plane["name"], normal))
    if entries[0].name == entries[1].name:
        at.fail(f"planes: two planes are named {quote(entries[0].name)}")
    return tuple(entries)


def _effects(value: dict, at: At, planes: tuple[str, ...]) -> dict:
    out = {}
    for plane in planes:
        if plane not in value:
            at.missing(plane)
        e = EFFECT.read(value[plane], at.child(plane))
        out[plane] = EffectEntry(e["position_mm"], e["deviation_deg"], e["class"])
    for plane in value:
        if plane not in planes:
            at.fail(f"{at.prefix[:-1]}: unknown plane {quote(plane)}")
    return out


def _parameters(at: At, doc: dict, planes: tuple[str, ...]) -> tuple[ParameterEntry, ...]:
    entries, seen = [], set()
    for i, item in enumerate(_entries(PARAMETER, doc["parameters"], at, "parameters")):
        w = f"parameters[{i}]"
        display, name = item["name"], item["urdf_parameter"]
        if display in seen or name in seen - {display}:
            at.fail(f"{w}.name: parameter {quote(display)} appears twice")
        seen.update({display, name})
        joint, _, component = name.rpartition(".")
        entries.append(
            ParameterEntry(
                name=name,
                display=display,
                joint=item["joint"] if item["joint"] is not None else joint or component,
                component=item["component"] if item["component"] is not None else component,
                unit=item["unit"],
                nominal=item["nominal"],
                instrument=item["instrument"],
                effects=_effects(item["effects"], at.child(f"{w}.effects"), planes),
            )
        )
    return tuple(entries)


class _Names:
    """Display or canonical names -> canonical names, with the protocol's instrument set."""

    def __init__(self, at: At, parameters: tuple[ParameterEntry, ...]) -> None:
        self.at = at
        self.canonical = {p.display: p.name for p in parameters} | {
            p.name: p.name for p in parameters
        }
        self.instrument = {p.name for p in parameters if p.instrument}

    def one(self, value: Any, where: str, instrument: bool = False) -> str:
        if not isinstance(value, str) or value not in self.canonical:
            self.at.fail(f"{where}: unknown parameter {quote(value)}")
        name = self.canonical[value]
        if instrument and name not in self.instrument:
            self.at.fail(
                f"{where}: {quote(value)} is not an instrument parameter (an update moves only "
                "parameters with instrument: true)"
            )
        return name

    def many(self, value: Any, where: str, instrument: bool = False) -> tuple[str, ...]:
        items = Field(where, "list", most=MAX_PARAMETERS).check(value, self.at)
        return tuple(self.one(v, f"{where}[{j}]", instrument) for j, v in enumerate(items))


def _steps(at: At, doc: dict, planes: tuple[str, ...], names: _Names) -> tuple[Step, ...]:
    steps: list[Step] = []
    for i, item in enumerate(_entries(STEP, doc["steps"], at, "steps")):
        w = f"steps[{i}]"
        plane = item["plane"]
        if plane not in planes:
            at.fail(f"{w}.plane: unknown plane {quote(plane)} (planes: {', '.join(planes)})")
        if any(s.plane == plane for s in steps):
            at.fail(f"{w}.plane: a second step for plane {quote(plane)}")
        chosen = {
            role: names.many(item[role], f"{w}.{role}", instrument=True) for role in ROLE_QUANTITY
        }
        gains = {}
        for role in ROLE_QUANTITY:
            key = f"{w}.gains.{role}"
            table = Field(key, "mapping").check(item["gains"].get(role, {}), at)
            gains[role] = {
                names.one(k, key, instrument=True): VALUE.check(v, at, f"{key}.{k}")
                for k, v in table.items()
            }
            for name in chosen[role]:
                if name not in gains[role]:
                    at.fail(f"{key}: no gain for {quote(name)}")
        steps.append(Step(plane, chosen["position"], chosen["deviation"], gains))
    return tuple(steps)


def _sensitivity(at: At, doc: dict, planes: tuple[str, ...], names: _Names) -> Sensitivity:
    sens = SENSITIVITY.read(doc["sensitivity"], at.child("sensitivity"))
    rows = []
    for i, row in enumerate(sens["rows"]):
        row = Field(f"sensitivity.rows[{i}]", "mapping").check(row, at)
        plane, quantity = row.get("plane"), row.get("quantity")
        if plane not in planes or quantity not in QUANTITIES:
            at.fail(
                f"sensitivity.rows[{i}]: expected a plane of the protocol and a quantity "
                f"({', '.join(QUANTITIES)}), got {quote(row)}"
            )
        rows.append((plane, quantity))
    if sorted(rows) != sorted((p, q) for p in planes for q in QUANTITIES):
        at.fail("sensitivity.rows: expected one row per plane and quantity")
    columns = names.many(sens["parameters"], "sensitivity.parameters")
    matrix = sens["matrix"]
    if len(matrix) != len(rows) or any(
        not isinstance(row, list) or len(row) != len(columns) for row in matrix
    ):
        at.fail(
            f"sensitivity.matrix: expected {len(rows)} rows of {len(columns)} numbers "
            "(rows x parameters)"
        )
    values = tuple(
        tuple(VALUE.check(v, at, f"sensitivity.matrix[{i}][{j}]") for j, v in enumerate(row))
        for i, row in enumerate(matrix)
    )
    return Sensitivity(tuple(rows), columns, values)


def _identifiability(at: At, doc: dict, names: _Names) -> Identifiability:
    w = "identifiability"
    ident = IDENTIFIABILITY.read(doc[w], at.child(w))
    return Identifiability(
        parameters=names.many(ident["parameters"], f"{w}.parameters", instrument=True),
        rank=ident["rank"],
        singular_values=tuple(
            VALUE.check(v, at, f"{w}.singular_values[{i}]")
            for i, v in enumerate(ident["singular_values"])
        ),
        condition_number=ident["condition_number"],
        identifiable=names.many(ident["identifiable"], f"{w}.identifiable", instrument=True),
        not_identifiable=names.many(ident["not_identifiable"], f"{w}.not_identifiable"),
        observed_by={
            WORD.check(k, at, f"{w}.observed_by"): names.many(v, f"{w}.observed_by.{k}")
            for k, v in ident["observed_by"].items()
        },
    )


def _maneuver(at: At, doc: dict) -> AnalysisSettings:
    base = AnalysisSettings()
    thresholds = THRESHOLDS.read(doc["thresholds"], at.child("thresholds"))

    def given(value: Any, default: Any) -> Any:
        return default if value is None else value

    return AnalysisSettings(
        amplitude_deg=doc["amplitude_deg"],
        repetitions=given(doc["repetitions"], base.repetitions),
        samples_per_cycle=given(doc["samples_per_cycle"], base.samples_per_cycle),
        delta_mm=given(doc["delta_mm"], base.delta_mm),
        delta_deg=given(doc["delta_deg"], base.delta_deg),
        position_threshold_mm=given(thresholds["position_mm"], base.position_threshold_mm),
        deviation_threshold_deg=given(thresholds["deviation_deg"], base.deviation_threshold_deg),
    )


def _home(at: At, doc: dict) -> tuple[HomeValue, ...]:
    return tuple(
        HomeValue(h["joint"], h["value"], h["unit"])
        for h in _entries(HOME, doc["home"], at, "home")
    )


def parse_protocol(document: Any, source: str = "<protocol>") -> Protocol:
    """Validate and type a protocol document. Raises ProtocolError at the first problem."""
    at = At(f"protocol {source}", ProtocolError, phrasing=EXPECTED)
    if not isinstance(document, dict):
        at.fail("expected a mapping at the top level")
    version = document.get("format_version", ...)
    if version is ...:
        at.missing("format_version")
    if version != FORMAT_VERSION or isinstance(version, bool):
        at.fail(
            f"format_version: {quote(version)} is not supported (this rcmcal reads "
            f"{FORMAT_VERSION})"
        )
    doc = TOP.read(document, at)
    planes = _planes(at, doc)
    plane_names = tuple(p.name for p in planes)
    parameters = _parameters(at, doc, plane_names)
    names = _Names(at, parameters)
    needle_axis = doc["needle_axis"]
    if not any(needle_axis):
        at.fail("needle_axis: must not be zero")
    return Protocol(
        robot=doc["robot"],
        urdf=doc["urdf"],
        urdf_checksum=doc["urdf_checksum"],
        dof=doc["dof"],
        tip_frame=doc["tip_frame"],
        tip_frame_reason=doc["tip_frame_reason"],
        needle_axis=tuple(float(v) for v in needle_axis),
        home=_home(at, doc),
        rcm_distance_mm=doc["rcm_distance_mm"],
        needle_length_mm=doc["needle_length_mm"],
        maneuver=_maneuver(at, doc),
        planes=planes,
        parameters=parameters,
        coupled=tuple(names.many(g, f"coupled[{i}]") for i, g in enumerate(doc["coupled"])),
        identifiability=_identifiability(at, doc, names),
        steps=_steps(at, doc, plane_names, names),
        tolerance=Tolerance(**TOLERANCE.read(doc["tolerance"], at.child("tolerance"))),
        sensitivity=_sensitivity(at, doc, plane_names, names),
        warnings=tuple(WORD.check(w, at, f"warnings[{i}]") for i, w in enumerate(doc["warnings"])),
    )


# -- writing -------------------------------------------------------------------------------


def _parameter_document(p: ParameterEntry) -> dict[str, Any]:
    return {
        "name": p.display,
        "urdf_parameter": p.name,
        "joint": p.joint,
        "component": p.component,
        "unit": p.unit,
        "nominal": p.nominal,
        "instrument": p.instrument,
        "effects": {
            plane: {"position_mm": e.position_mm, "deviation_deg": e.deviation_deg, "class": e.cls}
            for plane, e in p.effects.items()
        },
    }


def _identifiability_document(protocol: Protocol) -> dict[str, Any]:
    ident, show = protocol.identifiability, protocol.display
    return {
        "parameters": [show(n) for n in ident.parameters],
        "rank": ident.rank,
        "singular_values": list(ident.singular_values),
        "condition_number": ident.condition_number,
        "identifiable": [show(n) for n in ident.identifiable],
        "not_identifiable": [show(n) for n in ident.not_identifiable],
        "observed_by": {k: [show(n) for n in v] for k, v in ident.observed_by.items()},
    }


def protocol_document(protocol: Protocol) -> dict[str, Any]:
    """The document of ``protocol`` (display names, mm and degrees)."""
    show, m = protocol.display, protocol.maneuver
    return {
        "format_version": protocol.format_version,
        "robot": protocol.robot,
        "urdf": protocol.urdf,
        "urdf_checksum": protocol.urdf_checksum,
        "dof": protocol.dof,
        "tip_frame": protocol.tip_frame,
        "tip_frame_reason": protocol.tip_frame_reason,
        "needle_axis": list(protocol.needle_axis),
        "home": [{"joint": h.joint, "value": h.value, "unit": h.unit} for h in protocol.home],
        "rcm_distance_mm": protocol.rcm_distance_mm,
        "needle_length_mm": protocol.needle_length_mm,
        "amplitude_deg": m.amplitude_deg,
        "repetitions": m.repetitions,
        "samples_per_cycle": m.samples_per_cycle,
        "delta_mm": m.delta_mm,
        "delta_deg": m.delta_deg,
        "thresholds": {
            "position_mm": m.position_threshold_mm,
            "deviation_deg": m.deviation_threshold_deg,
        },
        "planes": [{"name": p.name, "normal": list(p.normal)} for p in protocol.planes],
        "parameters": [_parameter_document(p) for p in protocol.parameters],
        "coupled": [[show(n) for n in group] for group in protocol.coupled],
        "identifiability": _identifiability_document(protocol),
        "steps": [
            {
                "plane": s.plane,
                "position": [show(n) for n in s.position],
                "deviation": [show(n) for n in s.deviation],
                "gains": {
                    role: {show(n): g for n, g in s.gains.get(role, {}).items()}
                    for role in ROLE_QUANTITY
                },
            }
            for s in protocol.steps
        ],
        "tolerance": {
            "position_mm": protocol.tolerance.position_mm,
            "deviation_deg": protocol.tolerance.deviation_deg,
        },
        "sensitivity": {
            "rows": [{"plane": p, "quantity": q} for p, q in protocol.sensitivity.rows],
            "parameters": [show(n) for n in protocol.sensitivity.parameters],
            "units": "row unit (mm or deg) per mm or per deg of the parameter",
            "matrix": [list(row) for row in protocol.sensitivity.matrix],
        },
        "warnings": list(protocol.warnings),
    }


# -- files ---------------------------------------------------------------------------------


def dump_yaml(protocol: Protocol) -> str:
    """The protocol file's text (YAML, with a header line)."""
    import yaml

    header = "# rcmcal calibration protocol (units: mm and degrees)\n"
    return header + yaml.safe_dump(
        protocol_document(protocol), sort_keys=False, default_flow_style=None, width=100
    )


def load_protocol(path: str | Path) -> Protocol:
    """Read and validate a protocol file (YAML or JSON). Raises ProtocolError."""
    path = Path(path)
    if not path.exists():
        raise ProtocolError(f"protocol file not found: {path}")
    document = read_yaml_file(path, "protocol", ProtocolError, limit=PROTOCOL_FILE_BYTES)
    return parse_protocol(document, str(path))
