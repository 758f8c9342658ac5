"""The calibration report: one self-contained HTML page (figures embedded as PNG data).

It holds the iterations table, the before/after figures of each plane in the paper's Fig. 4c
style (center lines, RCM point, shoulder trajectory and its tangent), the parameter table
nominal vs calibrated (the paper's Table 3/4 layout) and the verifying maneuver's result.
"""

from __future__ import annotations

import base64
import html
import io
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from rcmcal.analysis.protocol import Protocol
from rcmcal.geometry.estimate import estimate_rcm, needle_angles, shoulder_fit, unit_rows
from rcmcal.io import atomic_write_text

STYLE = """
body{font-family:system-ui,sans-serif;margin:2em auto;max-width:1100px;color:#222}
table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #bbb;padding:4px 10px;text-align:right}
th{background:#eee}td:first-child,th:first-child{text-align:left}.ok{color:#080}.bad{color:#b00}
img{max-width:100%}
"""


def figure_png(fig: Any) -> str:
    """A matplotlib figure as base64 PNG text (for an ``<img src="data:...">``)."""
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=90)
    return base64.b64encode(buffer.getvalue()).decode("ascii")


def _draw(ax: Any, observations: Mapping[str, Any], needle_length_mm: float, title: str) -> None:
    shoulders = np.asarray(observations["shoulders_mm"], float)
    directions = unit_rows(np.asarray(observations["directions"], float))
    est = estimate_rcm(shoulders, directions, needle_length_mm)
    for s, d in zip(shoulders[::2], directions[::2]):
        tip = s + needle_length_mm * d
        ax.plot([s[0], tip[0]], [s[1], tip[1]], color="tab:red", lw=0.5, alpha=0.5)
    ax.plot(shoulders[:, 0], shoulders[:, 1], ".", color="tab:blue", ms=3, label="shoulder points")
    angles = needle_angles(directions)
    middle = 0.5 * (angles.max() + angles.min())
    mid, tangent, coeff = shoulder_fit(shoulders, angles, middle)
    phi = np.linspace(angles.min() - middle, angles.max() - middle, 50)
    curve = np.vander(phi, len(coeff), increasing=True) @ coeff
    ax.plot(curve[:, 0], curve[:, 1], color="tab:blue", lw=1, label="fitted trajectory")
    t = tangent / np.linalg.norm(tangent) * 3.0
    ax.plot(
        [mid[0] - t[0], mid[0] + t[0]],
        [mid[1] - t[1], mid[1] + t[1]],
        color="k",
        lw=1.2,
        label="tangent at theta = 0",
    )
    ax.plot([mid[0], est.rcm_point[0]], [mid[1], est.rcm_point[1]], "--", color="0.4", lw=1)
    ax.plot(
        *est.rcm_point,
        "o",
        color="tab:green",
        ms=6,
        label=f"RCM: {est.rcm_to_tip:.3f} mm from tip, {np.degrees(est.deviation_rad):+.2f} deg",
    )
    ax.set_title(title)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("image u (mm)")
    ax.set_ylabel("image -v (mm)")
    ax.grid(True, lw=0.3)
    ax.legend(fontsize=7)


def plane_figures(measurements: list, needle_length_mm: float) -> dict[str, str]:
    """Base64 PNG per plane: first (before) and last (after) maneuver side by side."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figures = {}
    planes = list(dict.fromkeys(m.plane for m in measurements))
    for plane in planes:
        runs = [m for m in measurements if m.plane == plane and "observations" in m.evaluation]
        if not runs:
            continue
        fig, axes = plt.subplots(1, 2, figsize=(11, 4.6))
        _draw(axes[0], runs[0].evaluation["observations"], needle_length_mm, f"{plane}: before")
        _draw(
            axes[1],
            runs[-1].evaluation["observations"],
            needle_length_mm,
            f"{plane}: after (verifying maneuver)",
        )
        fig.tight_layout()
        figures[plane] = figure_png(fig)
        plt.close(fig)
    return figures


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
    """Nominal vs calibrated parameters (mm, degrees), the paper's Table 4 layout."""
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
    headers = ["parameter", "unit", "nominal", "calibrated", "change"]
    return _table(headers + (["true (simulation)"] if sim else []), prow)


def render_report(
    setup: Any,
    protocol: Protocol,
    result: Any,
    document: Mapping[str, Any],
    title: str | None = None,
) -> str:
    """The report page of a calibration: ``result`` (a ``CalibrationResult``) and its CLI
    ``document`` (the ``rcmcal calibrate --json`` content; mm and degrees)."""
    e = html.escape
    status = "converged" if document["converged"] else "NOT converged"
    parts = [
        f"<!doctype html><html><head><meta charset='utf-8'><title>rcmcal report: {e(title or setup.name)}</title>",
        f"<style>{STYLE}</style></head><body>",
        f"<h1>{e(title or f'RCM calibration of {setup.name}')}</h1>",
        f"<p class='{'ok' if document['converged'] else 'bad'}'><b>{status}</b> ({e(document['stop_reason'])}); "
        f"method {e(document['method'])}; tolerance {document['tolerance']['position_mm']:g} mm / "
        f"{document['tolerance']['deviation_deg']:g} deg; maneuvers per plane: "
        + ", ".join(f"{e(p)} {n}" for p, n in document["maneuvers"].items())
        + "</p>",
        "<h2>Iterations</h2>",
        _table(
            ["#", "plane", "position error (mm)", "deviation (deg)", "updates"],
            [
                [
                    i + 1,
                    e(it["plane"]),
                    f"{it['position_error_mm']:+.3f}",
                    f"{it['deviation_deg']:+.3f}",
                    e(", ".join(f"{n} {v:+.3f}" for n, v in it["updates"].items()) or "-"),
                ]
                for i, it in enumerate(document["iterations"])
            ],
        ),
        "<h2>Verifying maneuver</h2>",
    ]
    parts.append(_final_table(document))
    parts.append("<h2>Parameters (Table 4 layout)</h2>")
    parts.append(_parameters_table(document))
    figures = plane_figures(result.measurements, setup.needle_length_m * 1e3)
    if figures:
        parts.append("<h2>Before and after (Fig. 4c style)</h2>")
        for plane, data in figures.items():
            parts.append(
                f"<h3>plane {e(plane)}</h3><img alt='plane {e(plane)}' src='data:image/png;base64,{data}'>"
            )
    parts.append(
        f"<p><small>protocol for {e(protocol.robot)}, URDF structure "
        f"{e(protocol.urdf_checksum[:12])}; generated by rcmcal</small></p></body></html>"
    )
    return "\n".join(parts)


def write_report(
    path: str | Path,
    setup: Any,
    protocol: Protocol,
    result: Any,
    document: Mapping[str, Any],
    title: str | None = None,
) -> Path:
    """Write the report atomically; ``title``: the heading (default: the calibration's)."""
    return atomic_write_text(path, render_report(setup, protocol, result, document, title))
