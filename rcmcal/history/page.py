"""The history page (``rcmcal history --html``): one self-contained HTML file.

Per robot: the days since its last good calibration, the drift warnings, and per plane a
control chart of the RCM error and of the deviation: each run's value with its error bars
(the expanded uncertainty U where the result carries one, else the bootstrap sigma; the page
says which), the tolerance band, the individuals chart's centre line and limits from the
robot's own history, and the EWMA line. Then the runs, newest first. Figures are embedded as
PNG (the report's way: :func:`rcmcal.report.html.figure_png`).
"""

from __future__ import annotations

import html
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from rcmcal.files import atomic_write_text
from rcmcal.history.charts import EWMA_LAMBDA, Series, robot_series
from rcmcal.history.summary import by_robot, days_since_calibration
from rcmcal.report.figures import pyplot
from rcmcal.report.html import STYLE, figure_png

#: Colours: calibrate and verify runs, the tolerance, the limits, the EWMA line.
CALIBRATE, VERIFY, TOLERANCE, LIMITS, EWMA = "#1f4e9c", "#1e8449", "#c0392b", "#7f7f7f", "#e67e22"
ERROR_WORDS = {
    "expanded": "the expanded uncertainty U = k·u",
    "bootstrap_sigma": "one bootstrap standard deviation over the maneuver's frames",
    "mixed": "U where a run carries it, else one bootstrap standard deviation",
    None: "none recorded",
}


def plane_figure(plt: Any, pair: Sequence[Series]) -> Any:
    """One plane's two control charts side by side (RCM error in mm, deviation in degrees)."""
    fig, axes = plt.subplots(1, len(pair), figsize=(11, 3.8))
    for ax, series in zip(np.atleast_1d(axes), pair):
        _chart(ax, series)
    fig.suptitle(f"plane {pair[0].plane}")
    fig.tight_layout()
    return fig


def _chart(ax: Any, s: Series) -> None:
    n = np.arange(1, len(s.values) + 1)
    if s.tolerance is not None:
        ax.axhspan(-s.tolerance, s.tolerance, color=TOLERANCE, alpha=0.06)
        for sign in (-1, 1):
            ax.axhline(
                sign * s.tolerance, color=TOLERANCE, lw=2.2, label="tolerance" if sign > 0 else None
            )
    limits = s.limits
    if limits is not None:
        low, centre, high = limits
        ax.axhline(centre, color=LIMITS, lw=0.9, label="centre line")
        ax.axhline(low, color=LIMITS, lw=0.9, ls="--", label="control limits (3 sigma)")
        ax.axhline(high, color=LIMITS, lw=0.9, ls="--")
    ax.plot(n, s.ewma, color=EWMA, lw=1.6, label=f"EWMA (lambda {EWMA_LAMBDA:g})")
    errors = np.where(np.isfinite(s.errors), s.errors, 0.0)
    for kind, colour in (("calibrate", CALIBRATE), ("verify", VERIFY)):
        mask = np.array([k == kind for k in s.kinds])
        if mask.any():
            ax.errorbar(
                n[mask], s.values[mask], yerr=errors[mask], fmt="o", color=colour,
                ecolor=colour, elinewidth=2.0, capsize=4, ms=6, label=kind,
            )  # fmt: skip
    ax.set_xlabel("run (oldest first)")
    ax.set_ylabel(f"{s.words} ({s.unit})")
    ax.set_xticks(n)
    ax.grid(True, lw=0.3)
    ax.legend(fontsize=7, loc="best")


def render_page(
    runs: Sequence[Mapping[str, Any]], store: str, filters: str = "", now: Any = None
) -> str:
    """The page of ``runs`` (newest first, as :meth:`Store.runs` gives them)."""
    e = html.escape
    title = "Calibration history"
    parts = [
        f"<!doctype html><html><head><meta charset='utf-8'><title>{e(title)}</title>",
        f"<style>{STYLE}</style></head><body><h1>{e(title)}</h1>",
        f"<p>Store {e(store)}{e(filters)}: {len(runs)} run{'s' if len(runs) != 1 else ''}.</p>",
    ]
    plt = pyplot()
    for robot, mine in by_robot(runs).items():
        parts.append(f"<h2>{e(robot)}</h2>")
        days = days_since_calibration(mine, now)
        parts.append(
            "<p class='verdict'>"
            + (
                f"{days:.1f} days since the last calibration within tolerance."
                if days is not None
                else "No calibration within tolerance recorded."
            )
            + "</p>"
        )
        series = robot_series(mine)
        for text in (w for s in series if (w := s.warning())):
            parts.append(f"<p class='rehearsal'><b>Drift.</b> {e(text)}.</p>")
        kinds = {s.error_kind for s in series}
        if series:
            kind = kinds.pop() if len(kinds) == 1 else "mixed"
            parts.append(f"<p>Error bars: {e(ERROR_WORDS.get(kind, str(kind)))}.</p>")
        for index in range(0, len(series), 2):
            pair = series[index : index + 2]
            fig = plane_figure(plt, pair)
            parts.append(
                f"<img alt='plane {e(pair[0].plane)} control charts' "
                f"src='data:image/png;base64,{figure_png(fig)}'>"
            )
            plt.close(fig)
    parts.append("<h2>Runs, newest first</h2>")
    parts.append(_runs_table(runs))
    parts.append("<p><small>generated by rcmcal history</small></p></body></html>")
    return "\n".join(parts)


def _runs_table(runs: Sequence[Mapping[str, Any]]) -> str:
    e = html.escape
    head = ["id", "UTC", "kind", "robot", "instrument", "mode", "verdict", "results"]
    rows = []
    for r in runs:
        text = "; ".join(_result_words(name, v) for name, v in r["results"].items())
        cells = [r["id"], r["utc"], r["kind"], r["robot"] or "", r["instrument_id"] or ""]
        cells += [r["mode"], r["verdict"] or "", text]
        rows.append("<tr>" + "".join(f"<td>{e(str(c))}</td>" for c in cells) + "</tr>")
    header = "".join(f"<th>{h}</th>" for h in head)
    return f"<table><tr>{header}</tr>{''.join(rows)}</table>"


def _result_words(name: str, result: Mapping[str, Any]) -> str:
    if result.get("position_error_mm") is None:
        shown = [f"{k} {v:.4g}" for k, v in result.items() if isinstance(v, int | float)]
        return f"{name}: {', '.join(shown[:4])}"
    return f"{name} {result['position_error_mm']:+.3f} mm, {result['deviation_deg']:+.3f} deg"


def write_page(
    path: str | Path, runs: Sequence[Mapping[str, Any]], store: str, filters: str = ""
) -> Path:
    """Write the page atomically."""
    return atomic_write_text(path, render_page(runs, store, filters))
