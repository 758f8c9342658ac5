"""The report's words for a tracker-measured calibration: what measured, and the tracker's own
figures per maneuver (the 3-D RCM, its scatter, the out-of-plane deviation; mm and degrees, in
the tracker's frame), from the ``tracker`` entry of each iteration of ``calibrate --json``."""

from __future__ import annotations

import html
from collections.abc import Mapping
from typing import Any


def by_tracker(document: Mapping[str, Any]) -> bool:
    """True when the calibration was measured by a tracker, not the planes' cameras."""
    return any("tracker" in it for it in document.get("iterations", ()))


def source_words(document: Mapping[str, Any]) -> tuple[str, str]:
    """How the RCM was seen and who watched the maneuver: the glossary's words."""
    if by_tracker(document):
        return "measured by the tracker (its marker's poses on the needle holder)", (
            "the tracker follows the marker"
        )
    return "seen by the plane's camera", "a camera films it"


def tracker_section(document: Mapping[str, Any]) -> list[str]:
    """A table of the tracker's figures per maneuver (nothing for a camera-measured run)."""
    rows = [(i, it) for i, it in enumerate(document.get("iterations", ()), start=1)]
    rows = [(i, it) for i, it in rows if "tracker" in it]
    if not rows:
        return []
    cells = []
    for i, it in rows:
        t = it["tracker"]
        point = ", ".join(f"{v:.2f}" for v in t["rcm_point_mm"])
        cells.append(
            f"<tr><td>{i}</td><td>{html.escape(it['plane'])}</td><td>({point})</td>"
            f"<td>{t['rcm_scatter_mm']:.3f}</td><td>{t['out_of_plane_deviation_deg']:+.3f}</td>"
            f"<td>{t['out_of_plane_range_mm']:.3f}</td></tr>"
        )
    return [
        "<h2>What the tracker measured</h2>",
        "<p>Per maneuver, in the tracker's frame: the 3-D RCM point and its scatter (the RMS "
        "distance of the needle's lines from it), and the out-of-plane deviation (the needle's "
        "mean tilt out of the working plane) with the range of its out-of-plane offset.</p>",
        "<table><tr><th>#</th><th>plane</th><th>RCM point (mm)</th><th>RCM scatter (mm)</th>"
        "<th>out-of-plane deviation (deg)</th><th>out-of-plane range (mm)</th></tr>"
        + "".join(cells)
        + "</table>",
    ]
