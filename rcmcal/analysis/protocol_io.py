"""The protocol document <-> :class:`rcmcal.analysis.protocol.Protocol`: the one validation layer.

:func:`parse_protocol` checks every field (presence, type, range; booleans are not numbers,
NaN and infinities are refused) and reports the first problem as
``protocol FILE: KEY: what is wrong (got VALUE)``. :func:`protocol_document` writes the same
document back (the file format of ``format_version`` 1). The files: :func:`load_protocol`
reads one (YAML or JSON), :func:`dump_yaml` gives its text.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from rcmcal.analysis.analyzer import CLASSES, QUANTITIES, AnalysisSettings, Tolerance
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
from rcmcal.documents import FieldReader, quote, read_yaml_file
from rcmcal.geometry.plane import PlaneSpec

#: Ranges of the maneuver settings a protocol may hold (beyond them: a typo or a hostile file).
MAX_REPETITIONS = 20
SAMPLES_PER_CYCLE = (8, 2000)
MAX_AMPLITUDE_DEG = 60.0
MAX_LENGTH_MM = 10_000.0
MAX_DOF = 100
MAX_PARAMETERS = 10_000
MAX_ABS_VALUE = 1e9  #: gains, sensitivities, nominal values, effects
MAX_STRING = 1000  #: characters of a name
#: Largest protocol file read, bytes (a protocol is some 30 kB).
PROTOCOL_FILE_BYTES = 8 << 20


# -- reading -------------------------------------------------------------------------------


def _planes(r: FieldReader, doc: dict) -> tuple[PlaneSpec, PlaneSpec]:
    planes = r.list(r.key(doc, "planes", ""), "planes", most=100)
    if len(planes) != 2:
        r.fail("planes", f"expected exactly two planes, got {len(planes)}")
    entries = []
    for i, plane in enumerate(planes):
        plane = r.mapping(plane, f"planes[{i}]")
        name = r.string(r.key(plane, "name", f"planes[{i}]."), f"planes[{i}].name")
        normal = r.vector(r.key(plane, "normal", f"planes[{i}]."), f"planes[{i}].normal")
        if not math.isclose(math.hypot(*normal), 1.0, abs_tol=1e-6):
            r.fail(f"planes[{i}].normal", f"must be a unit vector, got {list(normal)}")
        entries.append(PlaneSpec(name, normal))
    if entries[0].name == entries[1].name:
        r.fail("planes", f"two planes are named {quote(entries[0].name)}")
    return tuple(entries)


def _effects(r: FieldReader, value: Any, where: str, planes: tuple[str, ...]) -> dict:
    effects = r.mapping(value, where)
    out = {}
    for plane in planes:
        e = r.mapping(r.key(effects, plane, f"{where}."), f"{where}.{plane}")
        cls = r.key(e, "class", f"{where}.{plane}.")
        if cls not in CLASSES:
            r.fail(
                f"{where}.{plane}.class", f"must be one of {', '.join(CLASSES)}, got {r.got(cls)}"
            )
        out[plane] = EffectEntry(
            r.number(r.key(e, "position_mm", f"{where}.{plane}."), f"{where}.{plane}.position_mm"),
            r.number(
                r.key(e, "deviation_deg", f"{where}.{plane}."), f"{where}.{plane}.deviation_deg"
            ),
            cls,
        )
    for plane in effects:
        if plane not in planes:
            r.fail(where, f"unknown plane {r.got(plane)}")
    return out


def _parameters(r: FieldReader, doc: dict, planes: tuple[str, ...]) -> tuple[ParameterEntry, ...]:
    items = r.list(r.key(doc, "parameters", ""), "parameters")
    entries, seen = [], set()
    for i, item in enumerate(items):
        w = f"parameters[{i}]"
        item = r.mapping(item, w)
        display = r.string(r.key(item, "name", f"{w}."), f"{w}.name")
        name = r.string(r.key(item, "urdf_parameter", f"{w}."), f"{w}.urdf_parameter")
        unit = r.key(item, "unit", f"{w}.")
        if unit not in ("mm", "deg"):
            r.fail(f"{w}.unit", f"must be mm or deg, got {r.got(unit)}")
        if display in seen or name in seen - {display}:
            r.fail(f"{w}.name", f"parameter {quote(display)} appears twice")
        seen.update({display, name})
        entries.append(
            ParameterEntry(
                name=name,
                display=display,
                joint=r.string(r.key(item, "joint", f"{w}.", name.rsplit(".", 1)[0]), f"{w}.joint"),
                component=r.string(
                    r.key(item, "component", f"{w}.", name.rsplit(".", 1)[-1]), f"{w}.component"
                ),
                unit=unit,
                nominal=r.number(r.key(item, "nominal", f"{w}.", 0.0), f"{w}.nominal"),
                instrument=r.boolean(r.key(item, "instrument", f"{w}."), f"{w}.instrument"),
                effects=_effects(r, r.key(item, "effects", f"{w}."), f"{w}.effects", planes),
            )
        )
    return tuple(entries)


class _Names:
    """Display or canonical names -> canonical names, with the protocol's instrument set."""

    def __init__(self, r: FieldReader, parameters: tuple[ParameterEntry, ...]) -> None:
        self.r = r
        self.canonical = {p.display: p.name for p in parameters} | {
            p.name: p.name for p in parameters
        }
        self.instrument = {p.name for p in parameters if p.instrument}

    def one(self, value: Any, where: str, instrument: bool = False) -> str:
        if not isinstance(value, str) or value not in self.canonical:
            self.r.fail(where, f"unknown parameter {self.r.got(value)}")
        name = self.canonical[value]
        if instrument and name not in self.instrument:
            self.r.fail(
                where,
                f"{quote(value)} is not an instrument parameter (an update moves only parameters "
                "with instrument: true)",
            )
        return name

    def many(self, value: Any, where: str, instrument: bool = False) -> tuple[str, ...]:
        items = self.r.list(value, where)
        return tuple(self.one(v, f"{where}[{j}]", instrument) for j, v in enumerate(items))


def _steps(r: FieldReader, doc: dict, planes: tuple[str, ...], names: _Names) -> tuple[Step, ...]:
    items = r.list(r.key(doc, "steps", ""), "steps", most=2)
    steps = []
    for i, item in enumerate(items):
        w = f"steps[{i}]"
        item = r.mapping(item, w)
        plane = r.key(item, "plane", f"{w}.")
        if plane not in planes:
            r.fail(f"{w}.plane", f"unknown plane {r.got(plane)} (planes: {', '.join(planes)})")
        if any(s.plane == plane for s in steps):
            r.fail(f"{w}.plane", f"a second step for plane {quote(plane)}")
        chosen = {
            role: names.many(item.get(role, []), f"{w}.{role}", instrument=True)
            for role in ROLE_QUANTITY
        }
        gains_doc = r.mapping(item.get("gains", {}), f"{w}.gains")
        gains = {}
        for role in ROLE_QUANTITY:
            table = r.mapping(gains_doc.get(role, {}), f"{w}.gains.{role}")
            gains[role] = {
                names.one(k, f"{w}.gains.{role}", instrument=True): r.number(
                    v, f"{w}.gains.{role}.{k}"
                )
                for k, v in table.items()
            }
            for name in chosen[role]:
                if name not in gains[role]:
                    r.fail(f"{w}.gains.{role}", f"no gain for {quote(name)}")
        steps.append(Step(plane, chosen["position"], chosen["deviation"], gains))
    return tuple(steps)


def _sensitivity(r: FieldReader, doc: dict, planes: tuple[str, ...], names: _Names) -> Sensitivity:
    sens = r.mapping(r.key(doc, "sensitivity", ""), "sensitivity")
    rows_doc = r.list(r.key(sens, "rows", "sensitivity."), "sensitivity.rows", most=4)
    rows = []
    for i, row in enumerate(rows_doc):
        row = r.mapping(row, f"sensitivity.rows[{i}]")
        plane, quantity = row.get("plane"), row.get("quantity")
        if plane not in planes or quantity not in QUANTITIES:
            r.fail(
                f"sensitivity.rows[{i}]",
                f"expected a plane of the protocol and a quantity ({', '.join(QUANTITIES)}), "
                f"got {r.got(row)}",
            )
        rows.append((plane, quantity))
    if sorted(rows) != sorted((p, q) for p in planes for q in QUANTITIES):
        r.fail("sensitivity.rows", "expected one row per plane and quantity")
    columns = names.many(r.key(sens, "parameters", "sensitivity."), "sensitivity.parameters")
    matrix = r.list(r.key(sens, "matrix", "sensitivity."), "sensitivity.matrix", most=4)
    if len(matrix) != len(rows) or any(
        not isinstance(row, list) or len(row) != len(columns) for row in matrix
    ):
        r.fail(
            "sensitivity.matrix",
            f"expected {len(rows)} rows of {len(columns)} numbers (rows x parameters)",
        )
    values = tuple(
        tuple(r.number(v, f"sensitivity.matrix[{i}][{j}]") for j, v in enumerate(row))
        for i, row in enumerate(matrix)
    )
    return Sensitivity(tuple(rows), columns, values)


def _identifiability(r: FieldReader, doc: dict, names: _Names) -> Identifiability:
    w = "identifiability"
    ident = r.mapping(r.key(doc, w, ""), w)
    condition = ident.get("condition_number")
    observed = r.mapping(ident.get("observed_by", {}), f"{w}.observed_by")
    return Identifiability(
        parameters=names.many(ident.get("parameters", []), f"{w}.parameters", instrument=True),
        rank=r.integer(ident.get("rank", 0), f"{w}.rank", 0, MAX_PARAMETERS),
        singular_values=tuple(
            r.number(v, f"{w}.singular_values[{i}]")
            for i, v in enumerate(r.list(ident.get("singular_values", []), f"{w}.singular_values"))
        ),
        condition_number=None
        if condition is None
        else r.number(condition, f"{w}.condition_number", low=0.0, high=math.inf),
        identifiable=names.many(
            r.key(ident, "identifiable", f"{w}."), f"{w}.identifiable", instrument=True
        ),
        not_identifiable=names.many(ident.get("not_identifiable", []), f"{w}.not_identifiable"),
        observed_by={
            r.string(k, f"{w}.observed_by"): names.many(v, f"{w}.observed_by.{k}")
            for k, v in observed.items()
        },
    )


def _maneuver(r: FieldReader, doc: dict) -> AnalysisSettings:
    base = AnalysisSettings()
    thresholds = r.mapping(doc.get("thresholds", {}), "thresholds")
    return AnalysisSettings(
        amplitude_deg=r.positive(
            r.key(doc, "amplitude_deg", ""), "amplitude_deg", MAX_AMPLITUDE_DEG
        ),
        repetitions=r.integer(
            doc.get("repetitions", base.repetitions), "repetitions", 1, MAX_REPETITIONS
        ),
        samples_per_cycle=r.integer(
            doc.get("samples_per_cycle", base.samples_per_cycle),
            "samples_per_cycle",
            *SAMPLES_PER_CYCLE,
        ),
        delta_mm=r.positive(doc.get("delta_mm", base.delta_mm), "delta_mm", MAX_LENGTH_MM),
        delta_deg=r.positive(doc.get("delta_deg", base.delta_deg), "delta_deg", 180.0),
        position_threshold_mm=r.positive(
            thresholds.get("position_mm", base.position_threshold_mm), "thresholds.position_mm"
        ),
        deviation_threshold_deg=r.positive(
            thresholds.get("deviation_deg", base.deviation_threshold_deg),
            "thresholds.deviation_deg",
        ),
    )


def _home(r: FieldReader, doc: dict) -> tuple[HomeValue, ...]:
    items = r.list(doc.get("home", []), "home", most=MAX_DOF)
    home = []
    for i, item in enumerate(items):
        item = r.mapping(item, f"home[{i}]")
        unit = r.key(item, "unit", f"home[{i}].")
        if unit not in ("mm", "deg"):
            r.fail(f"home[{i}].unit", f"must be mm or deg, got {r.got(unit)}")
        home.append(
            HomeValue(
                r.string(r.key(item, "joint", f"home[{i}]."), f"home[{i}].joint"),
                r.number(r.key(item, "value", f"home[{i}]."), f"home[{i}].value", -1e5, 1e5),
                unit,
            )
        )
    return tuple(home)


def _tolerance(r: FieldReader, doc: dict) -> Tolerance:
    tol = r.mapping(r.key(doc, "tolerance", ""), "tolerance")
    return Tolerance(
        r.positive(r.key(tol, "position_mm", "tolerance."), "tolerance.position_mm", 1e3),
        r.positive(r.key(tol, "deviation_deg", "tolerance."), "tolerance.deviation_deg", 180.0),
    )


def _optional_string(r: FieldReader, doc: dict, key: str) -> str:
    value = doc.get(key, "")
    if not isinstance(value, str) or len(value) > 10_000:
        r.fail(key, f"expected a string, got {r.got(value)}")
    return value


def parse_protocol(document: Any, source: str = "<protocol>") -> Protocol:
    """Validate and type a protocol document. Raises ProtocolError at the first problem."""
    r = FieldReader(f"protocol {source}", ProtocolError, MAX_ABS_VALUE, MAX_PARAMETERS, MAX_STRING)
    if not isinstance(document, dict):
        r.fail("expected a mapping at the top level")
    version = r.key(document, "format_version", "")
    if version != FORMAT_VERSION or isinstance(version, bool):
        r.fail(
            "format_version",
            f"{r.got(version)} is not supported (this rcmcal reads {FORMAT_VERSION})",
        )
    planes = _planes(r, document)
    plane_names = tuple(p.name for p in planes)
    parameters = _parameters(r, document, plane_names)
    names = _Names(r, parameters)
    coupled = r.list(document.get("coupled", []), "coupled")
    return Protocol(
        robot=r.string(r.key(document, "robot", ""), "robot"),
        urdf=_optional_string(r, document, "urdf"),
        urdf_checksum=r.string(r.key(document, "urdf_checksum", ""), "urdf_checksum"),
        dof=r.integer(r.key(document, "dof", ""), "dof", 1, MAX_DOF),
        tip_frame=r.string(r.key(document, "tip_frame", ""), "tip_frame"),
        tip_frame_reason=_optional_string(r, document, "tip_frame_reason"),
        needle_axis=r.vector(document.get("needle_axis", [0.0, 0.0, 1.0]), "needle_axis"),
        home=_home(r, document),
        rcm_distance_mm=r.positive(
            r.key(document, "rcm_distance_mm", ""), "rcm_distance_mm", MAX_LENGTH_MM
        ),
        needle_length_mm=r.positive(
            r.key(document, "needle_length_mm", ""), "needle_length_mm", MAX_LENGTH_MM
        ),
        maneuver=_maneuver(r, document),
        planes=planes,
        parameters=parameters,
        coupled=tuple(names.many(g, f"coupled[{i}]") for i, g in enumerate(coupled)),
        identifiability=_identifiability(r, document, names),
        steps=_steps(r, document, plane_names, names),
        tolerance=_tolerance(r, document),
        sensitivity=_sensitivity(r, document, plane_names, names),
        warnings=tuple(
            r.string(w, f"warnings[{i}]")
            for i, w in enumerate(r.list(document.get("warnings", []), "warnings"))
        ),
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
