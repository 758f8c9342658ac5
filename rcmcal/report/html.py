"""The calibration report: one self-contained HTML page (figures inline as SVG, their text
text: :mod:`rcmcal.report.svg`).

What a reader meets, in order: the verdict with the target and the tolerance stated; a summary
figure of every plane's errors before and after, in tolerance units, and one of each plane's
deviation before and after, in degrees (:mod:`rcmcal.report.charts`); per plane, the needle's
centre lines around the target RCM before and after and the RCM point against its target, on
one scale (:mod:`rcmcal.report.figures`); the verifying maneuver's result; the parameters
(nominal, calibrated, change); the iterations; a glossary of the parameters and the terms.
A dry run's report says it is a rehearsal (``rehearsal=True``), and any ``title`` replaces
the heading.
"""

from __future__ import annotations

import base64
import html
import io
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from rcmcal.analysis.analyzer import Tolerance
from rcmcal.analysis.protocol import Protocol
from rcmcal.files import atomic_write_text
from rcmcal.report.budget import budget_section
from rcmcal.report.charts import deviation_figure, summary_figure
from rcmcal.report.figures import Errors, maneuver_view, plane_figure, pyplot
from rcmcal.report.svg import figure_svg, page_style
from rcmcal.report.tracker import source_words, tracker_section

STYLE = """
body{font-family:system-ui,sans-serif;margin:2em auto;max-width:1200px;color:#222;padding:0 1em}
table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #bbb;padding:4px 10px;text-align:right}
th{background:#eee}td:first-child,th:first-child{text-align:left}.ok{color:#080}.bad{color:#b00}
img{max-width:100%}svg.figure{display:block;max-width:100%;height:auto;margin:.5em 0}.verdict{font-size:1.15em;padding:.6em 1em;border-radius:6px;background:#f4f6f8}
.rehearsal{background:#fff3cd;border:1px solid #e0b400;padding:.6em 1em;border-radius:6px}
dl dt{font-weight:bold;margin-top:.5em}dl dd{margin-left:1.5em}
"""


def figure_png(fig: Any) -> str:
    """A matplotlib figure as base64 PNG text (for an ``<img src="data:...">``)."""
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=90, bbox_inches="tight")
    return base64.b64encode(buffer.getvalue()).decode("ascii")


def _tolerance(document: Mapping[str, Any]) -> Tolerance:
    t = document["tolerance"]
    return Tolerance(float(t["position_mm"]), float(t["deviation_deg"]))


def _first_errors(measurements: list) -> dict[str, Errors]:
    """Each plane's first measurement: the errors before calibration."""
    first: dict[str, Errors] = {}
    for m in measurements:
        first.setdefault(m.plane, Errors(m.error.position_error_mm, m.error.deviation_deg))
    return first


def _final_errors(document: Mapping[str, Any]) -> dict[str, Errors]:
    return {
        p: Errors(e["position_error_mm"], e["deviation_deg"]) for p, e in document["final"].items()
    }


def plane_figures(
    measurements: list, needle_length_mm: float, target_mm: float, tolerance: Tolerance
) -> dict[str, str]:
    """Inline SVG per plane: its first (before) and last (after) maneuver on one scale."""
    plt = pyplot()
    figures = {}
    planes = list(dict.fromkeys(m.plane for m in measurements))
    for plane in planes:
        runs = [m for m in measurements if m.plane == plane and "observations" in m.evaluation]
        if not runs:
            continue
        before, after = (
            maneuver_view(m.evaluation["observations"], needle_length_mm, target_mm)
            for m in (runs[0], runs[-1])
        )
        with page_style():
            fig = plane_figure(plane, before, after, tolerance, target_mm, needle_length_mm)
        label = f"plane {plane}: before, after and the RCM point"
        figures[plane] = figure_svg(fig, label, f"plane{len(figures)}")
        plt.close(fig)
    return figures


def _chart_svgs(measurements: list, document: Mapping[str, Any]) -> dict[str, str]:
    """The before/after charts as inline SVG: ``summary`` (every error, in tolerances) and
    ``deviation`` (degrees); none when no plane has both."""
    before, after = _first_errors(measurements), _final_errors(document)
    if not set(before) & set(after):
        return {}
    charts = {}
    for name, draw, label in (
        ("summary", summary_figure, "errors before and after, in tolerances"),
        ("deviation", deviation_figure, "each plane's deviation before and after"),
    ):
        with page_style():
            fig = draw(before, after, _tolerance(document))
        charts[name] = figure_svg(fig, label, name)
        pyplot().close(fig)
    return charts


def _table(headers: list[str], rows: list[list[Any]]) -> str:
    head = "".join(f"<th>{html.escape(str(h))}</th>" for h in headers)
    body = "".join("<tr>" + "".join(f"<td>{c}</td>" for c in row) + "</tr>" for row in rows)
    return f"<table><tr>{head}</tr>{body}</table>"


def _final_table(document: Mapping[str, Any]) -> str:
    """The verifying maneuver's errors per plane (and the true ones in simulation)."""
    e = html.escape
    sim = document.get("simulation")
    rows = []
    for plane, err in document["final"].items():
        ok = (
            abs(err["position_error_mm"]) < document["tolerance"]["position_mm"]
            and abs(err["deviation_deg"]) < document["tolerance"]["deviation_deg"]
        )
        row = [
            e(plane),
            f"{err['position_error_mm']:+.3f}",
            f"{err['deviation_deg']:+.3f}",
            "<span class='ok'>yes</span>" if ok else "<span class='bad'>no</span>",
        ]
        if sim:
            t = sim["true_final"][plane]
            row += [f"{t['position_error_mm']:+.3f}", f"{t['deviation_deg']:+.3f}"]
        rows.append(row)
    headers = ["plane", "position error (mm)", "deviation (deg)", "within tolerance"]
    if sim:
        headers += ["true position error (mm)", "true deviation (deg)"]
    return _table(headers, rows)


def _parameters_table(document: Mapping[str, Any]) -> str:
    """Nominal vs calibrated parameters (mm, degrees) and the change."""
    e = html.escape
    sim = document.get("simulation")
    prow = []
    for name, p in document["parameters"].items():
        row = [
            e(name),
            p["unit"],
            f"{p['nominal']:.3f}",
            f"{p['calibrated']:.3f}",
            f"{p['calibrated'] - p['nominal']:+.3f}",
        ]
        if sim:
            row.append(f"{sim['physical_parameters'][name]:.3f}")
        prow.append(row)
    headers = ["parameter", "unit", "before (nominal)", "after (calibrated)", "change"]
    return _table(headers + (["true (simulation)"] if sim else []), prow)


def _iterations_table(document: Mapping[str, Any]) -> str:
    e = html.escape
    rows = [
        [
            i + 1,
            e(it["plane"]),
            f"{it['position_error_mm']:+.3f}",
            f"{it['deviation_deg']:+.3f}",
            e(", ".join(f"{n} {v:+.3f}" for n, v in it["updates"].items()) or "-"),
        ]
        for i, it in enumerate(document["iterations"])
    ]
    headers = ["#", "plane", "RCM-to-tip error (mm)", "deviation (deg)", "update applied"]
    return _table(headers, rows)


def _parameter_glossary(protocol: Protocol, names: list[str]) -> list[str]:
    """One ``<dt>``/``<dd>`` pair per calibrated parameter: what it is in the URDF, and which
    plane's error it corrects."""
    e = html.escape
    items = []
    for display in names:
        try:
            entry = protocol.parameter(display)
        except Exception:  # noqa: BLE001 - a name the protocol does not list: no entry
            continue
        kind = "a length" if entry.unit == "mm" else "an angle"
        what = f"the {entry.component} component of joint <code>{e(entry.joint)}</code>'s origin"
        roles = [
            f"plane {e(step.plane)}'s {role}"
            for step in protocol.steps
            for role in ("position", "deviation")
            if entry.name in step.names(role)
        ]
        corrects = f"; corrects {' and '.join(roles)}" if roles else ""
        instrument = (
            " Part of the instrument (a new needle holder changes it)." if entry.instrument else ""
        )
        items.append(
            f"<dt>{e(display)} ({e(entry.unit)})</dt><dd>{kind}: {what} in the URDF "
            f"(<code>{e(entry.name)}</code>), nominal {entry.nominal:.3f} {e(entry.unit)}"
            f"{corrects}.{instrument}</dd>"
        )
    return items


def _glossary(protocol: Protocol, document: Mapping[str, Any]) -> str:
    target, tol = protocol.rcm_distance_mm, _tolerance(document)
    seen, watched = source_words(document)
    terms = [
        "<dt>RCM (remote centre of motion)</dt><dd>the point the needle pivots about. rcmcal "
        "measures it from one maneuver: the least-squares crossing point of the needle's centre "
        f"lines, {seen}.</dd>",
        f"<dt>RCM-to-tip</dt><dd>the RCM's distance from the needle tip along the needle (mm). "
        f"Target {target:g} mm; the <i>RCM-to-tip error</i> (position error) is the measured "
        f"distance minus the target, within +-{tol.position_mm:g} mm to pass.</dd>",
        f"<dt>deviation</dt><dd>how far the motion is from a pure rotation about the RCM: the "
        f"angle (deg) between the path the needle's shoulder actually takes at the middle of "
        f"the pivot and the circle about the RCM it would follow. 0 is a perfect pivot; within "
        f"+-{tol.deviation_deg:g} deg to pass.</dd>",
        "<dt>maneuver</dt><dd>one pivot of the needle in one working plane (the robot rocks the "
        f"needle back and forth about the commanded RCM while {watched}).</dd>",
        "<dt>verifying maneuver</dt><dd>the last maneuver of each plane, commanded with the "
        "calibrated parameters: the result after calibration.</dd>",
        "<dt>nominal / calibrated</dt><dd>the parameter values of the URDF before calibration, "
        "and those written to the calibrated URDF.</dd>",
    ]
    terms += _parameter_glossary(protocol, list(document["parameters"]))
    return "<dl>" + "".join(terms) + "</dl>"


def _provenance(prov: Mapping[str, Any] | None) -> str:
    """Where the result came from: version, date, mode, command, input checksums, devices."""
    if not prov:
        return ""
    e = html.escape
    rows = [
        ["rcmcal", e(prov["rcmcal_version"])],
        ["date (UTC)", e(prov["utc"])],
        ["mode", e(prov["mode"])],
        ["command", f"<code>{e(prov['command'])}</code>"],
    ]
    for key, entry in prov.get("checksums", {}).items():
        entries = entry.items() if key == "cameras" else [(None, entry)]
        for plane, item in entries:
            if item:
                name = f"{key} {plane}" if plane else key
                rows.append([e(name), f"{e(item['path'])}<br><code>sha256 {item['sha256']}</code>"])
    for d in prov.get("drivers", []):
        serial = f", serial {e(d['serial'])}" if d.get("serial") else ""
        rows.append([e(d["role"]), e(str(d.get("label") or d.get("driver"))) + serial])
    if prov.get("seeds"):
        rows.append(["seeds", e(", ".join(f"{k} {v}" for k, v in prov["seeds"].items()))])
    return "<h2>Provenance</h2>" + _table(["", ""], rows)


def _verdict(setup: Any, protocol: Protocol, document: Mapping[str, Any]) -> str:
    e = html.escape
    tol = _tolerance(document)
    ok = document["converged"]
    status = "Calibrated: within tolerance" if ok else "NOT calibrated: outside tolerance"
    if ok and document.get("verdict") == "undecided":
        ok, status = False, "Undecided: this measurement cannot tell (see the uncertainty)"
    reason = document["stop_reason"]
    why = "" if reason == "within tolerance" else f" ({e(reason)})"
    maneuvers = ", ".join(f"{e(p)} {n}" for p, n in document["maneuvers"].items())
    return (
        f"<p class='verdict'><b class='{'ok' if ok else 'bad'}'>{status}</b>"
        f"{why}.<br>Target: the RCM {protocol.rcm_distance_mm:g} mm "
        f"from the needle tip, deviation 0 deg. Tolerance: +-{tol.position_mm:g} mm and "
        f"+-{tol.deviation_deg:g} deg in every plane.<br>Method {e(document['method'])}; "
        f"maneuvers per plane: {maneuvers}; needle {setup.needle_length_m * 1e3:g} mm "
        "(shoulder to tip).</p>"
    )


def _figure_sections(
    measurements: list, document: Mapping[str, Any], length_mm: float, target_mm: float
) -> list[str]:
    """The summary figure and one figure per plane, with their headings."""
    e = html.escape
    parts = []
    charts = _chart_svgs(measurements, document)
    if charts:
        parts += ["<h2>Before and after at a glance</h2>", charts["summary"]]
        parts += [
            "<h3>The deviation of each plane, before and after (deg)</h3>",
            charts["deviation"],
        ]
    figures = plane_figures(measurements, length_mm, target_mm, _tolerance(document))
    if figures:
        parts.append("<h2>The needle's centre lines around the target RCM</h2>")
        parts.append(
            "<p>Each panel shows one maneuver in its own frame: the target RCM at the centre, "
            "the needle pointing right. Calibrated, the lines cross on the target.</p>"
        )
        for plane, data in figures.items():
            parts.append(
                f"<h3>plane {e(plane)}: before, after and the RCM point, on one scale (mm)</h3>"
                + data
            )
    return parts


#: The joint lag's keys in a measurement's evaluation, with their units.
TRACKING_KEYS = (("tracking_error_max_deg", "deg"), ("tracking_error_max_mm", "mm"))


def _tracking_error(measurements: Any) -> list[str]:
    """The joint tracking error the robot driver measured (its read-back states against the
    commanded trajectory; degrees for revolute joints, mm for prismatic ones): the largest, and
    per maneuver; nothing when the driver reads back no states."""
    rows = []
    for i, m in enumerate(measurements, start=1):
        lag = {unit: m.evaluation[key] for key, unit in TRACKING_KEYS if key in m.evaluation}
        if lag:
            rows.append((i, m.plane, lag))
    if not rows:
        return []
    worst = {
        unit: max(lag[unit] for _, _, lag in rows if unit in lag)
        for _, unit in TRACKING_KEYS
        if any(unit in lag for _, _, lag in rows)
    }
    text = " and ".join(f"{v:.4g} {unit}" for unit, v in worst.items())
    cells = "".join(
        f"<tr><td>{i}</td><td>{html.escape(plane)}</td>"
        + "".join(f"<td>{lag[u]:.4g}</td>" if u in lag else "<td>-</td>" for u in worst)
        + "</tr>"
        for i, plane, lag in rows
    )
    head = "".join(f"<th>largest joint lag, {unit}</th>" for unit in worst)
    return [
        "<h2>Joint tracking error</h2>",
        f"<p>The robot's joints, read back during each maneuver, lagged the commanded "
        f"trajectory by at most {text} (revolute joints in degrees, prismatic in mm).</p>",
        f"<table><tr><th>#</th><th>plane</th>{head}</tr>{cells}</table>",
    ]


def render_report(
    setup: Any,
    protocol: Protocol,
    result: Any,
    document: Mapping[str, Any],
    title: str | None = None,
    rehearsal: bool = False,
) -> str:
    """The report page of a calibration: ``result`` (a ``CalibrationResult``) and its CLI
    ``document`` (the ``rcmcal calibrate --json`` content; mm and degrees).

    Args:
        title: the page's heading (default: "RCM calibration of ROBOT").
        rehearsal: a dry run: the title and a banner say so.
    """
    e = html.escape
    heading = title or f"RCM calibration of {setup.name}"
    if rehearsal:
        heading = f"Rehearsal (dry run): {heading}"
    length_mm, target = setup.needle_length_m * 1e3, protocol.rcm_distance_mm
    parts = [
        f"<!doctype html><html><head><meta charset='utf-8'><title>{e(heading)}</title>",
        f"<style>{STYLE}</style></head><body>",
        f"<h1>{e(heading)}</h1>",
    ]
    if rehearsal:
        parts.append(
            "<p class='rehearsal'><b>Rehearsal.</b> A dry run: the robot was simulated, no real "
            "robot moved, and the calibrated URDF is marked as a rehearsal.</p>"
        )
    parts += _tracking_error(result.measurements)
    parts.append(_verdict(setup, protocol, document))
    parts += _figure_sections(result.measurements, document, length_mm, target)
    parts += [
        "<h2>Result of the verifying maneuver</h2>",
        _final_table(document),
        *budget_section(document),
        "<h2>Parameters: before, after and change</h2>",
        _parameters_table(document),
        "<h2>Every maneuver</h2>",
        _iterations_table(document),
        *tracker_section(document),
        "<h2>Glossary</h2>",
        _glossary(protocol, document),
        _provenance(document.get("provenance")),
        f"<p><small>protocol for {e(protocol.robot)}, URDF structure "
        f"{e(protocol.urdf_checksum[:12])}; generated by rcmcal</small></p></body></html>",
    ]
    return "\n".join(parts)


def write_report(
    path: str | Path,
    setup: Any,
    protocol: Protocol,
    result: Any,
    document: Mapping[str, Any],
    title: str | None = None,
    rehearsal: bool = False,
) -> Path:
    """Write the report atomically (``title``, ``rehearsal``: see :func:`render_report`)."""
    page = render_report(setup, protocol, result, document, title, rehearsal)
    return atomic_write_text(path, page)
