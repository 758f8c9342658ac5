"""The report's uncertainty section: each plane's budget, its guard-banded verdict, the repeats.

Reads the ``rcmcal calibrate --json`` document's ``verification`` (see
:mod:`rcmcal.calibration.verdict`); mm and degrees, each component one standard uncertainty.
"""

from __future__ import annotations

import html
from collections.abc import Mapping
from typing import Any

_CLASS = {"within": "ok", "out": "bad", "undecided": "bad"}


def _rows(budget: Mapping[str, Any]) -> str:
    e = html.escape
    rows = [
        f"<tr><td>{e(name)}</td><td>{c['mm']:.4f}</td><td>{c['deg']:.4f}</td>"
        f"<td>{e(c.get('basis', ''))}</td></tr>"
        for name, c in budget["components"].items()
    ]
    rows.append(
        f"<tr><td><b>combined u</b></td><td>{budget['u_mm']:.4f}</td>"
        f"<td>{budget['u_deg']:.4f}</td><td>root sum of squares</td></tr>"
    )
    rows.append(
        f"<tr><td><b>expanded U</b></td><td>{budget['U_mm']:.4f}</td>"
        f"<td>{budget['U_deg']:.4f}</td><td>k = {budget['k']:g}</td></tr>"
    )
    head = "<tr><th>component</th><th>mm</th><th>deg</th><th>how</th></tr>"
    return f"<table>{head}{''.join(rows)}</table>"


def _repeats(repeats: list[Mapping[str, float]]) -> str:
    if len(repeats) < 2:
        return ""
    rows = "".join(
        f"<tr><td>{i + 1}</td><td>{r['position_error_mm']:+.4f}</td>"
        f"<td>{r['deviation_deg']:+.4f}</td></tr>"
        for i, r in enumerate(repeats)
    )
    return (
        "<p>Repeats of the verifying maneuver:</p><table><tr><th>#</th>"
        f"<th>position error (mm)</th><th>deviation (deg)</th></tr>{rows}</table>"
    )


def budget_section(document: Mapping[str, Any]) -> list[str]:
    """The section's HTML parts (none when the document has no verification)."""
    verification = document.get("verification")
    if not verification:
        return []
    e = html.escape
    rule = document.get("decision_rule", "guarded")
    parts = [
        "<h2>Uncertainty and verdict</h2>",
        f"<p>Decision rule: <b>{e(rule)}</b>"
        + (
            " (ISO 14253-1: within when |error| + U &le; tolerance, out when |error| - U &gt; "
            "tolerance, otherwise undecided)."
            if rule == "guarded"
            else " (the reading alone against the tolerance; the uncertainty is ignored)."
        )
        + "</p>",
    ]
    for plane, v in verification.items():
        u = v["uncertainty"]
        verdict = v["verdict"]
        parts.append(
            f"<h3>plane {e(plane)}: {v['position_error_mm']:+.3f} &plusmn; {u['U_mm']:.3f} mm, "
            f"{v['deviation_deg']:+.3f} &plusmn; {u['U_deg']:.3f} deg: "
            f"<span class='{_CLASS.get(verdict, 'bad')}'>{e(verdict)}</span></h3>"
        )
        parts.append(_rows(u))
        predicted = document.get("prediction", {}).get(plane)
        if predicted:
            parts.append(
                f"<p><small>Predicted before moving: u = {predicted['u_mm']:.4f} mm, "
                f"{predicted['u_deg']:.4f} deg (measured: {u['u_mm']:.4f} mm, "
                f"{u['u_deg']:.4f} deg).</small></p>"
            )
        for text in list(v.get("reasons", ())) + list(u.get("notes", ())):
            parts.append(f"<p><small>{e(text)}</small></p>")
        parts.append(_repeats(v.get("repeats", [])))
    if document.get("verdict_reason"):
        parts.append(f"<p class='verdict'>{e(document['verdict_reason'])}</p>")
    return parts
