"""The report's before/after charts (matplotlib, imported only when drawing).

- :func:`summary_figure`: every plane's |position error| and |deviation| before and after, as
  multiples of the tolerance, as bars on one axis. A bar longer than :data:`CUT_AT` tolerances
  (or than the axis, whichever is longer) is cut, with a break mark, its label giving the
  value; the legend sits above the plot, so no bar runs under it.
- :func:`deviation_figure`: every plane's deviation (degrees) before and after calibration,
  an arrow from one to the other across the tolerance band: the change, drawn.

Every bar, label and legend carries an SVG id (``summary-bar-before-0``, ``...-label-...``,
``...-legend``) so that the browser test finds and measures them.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING

import numpy as np

from rcmcal.analysis.analyzer import Tolerance
from rcmcal.report.figures import AFTER, BEFORE, TARGET, Errors, pyplot
from rcmcal.report.svg import MAX_WIDTH_IN

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

#: Bars beyond this many tolerances are cut (the axis shows at least 1.5 tolerances).
CUT_AT = 6.0
#: Room right of the longest bar shown, for its label (a fraction of that bar's length).
LABEL_ROOM = 0.7
#: A white box behind each label: the dashed tolerance line passes behind it.
LABEL_BOX = {
    "boxstyle": "square,pad=0.15",
    "facecolor": "white",
    "edgecolor": "none",
    "alpha": 0.85,
}


def _number(value: float, unit: str, digits: int = 3) -> str:
    """``+1.234 mm``, never ``-0.000``."""
    return f"{round(value, digits) + 0.0:+.{digits}f} {unit}"


def _rows(
    before: Mapping[str, Errors], after: Mapping[str, Errors], tolerance: Tolerance
) -> list[tuple[str, float, float, str, str]]:
    """(label, before and after in tolerances, before and after as text) per plane and error."""
    return [
        (
            f"{plane}: {what}",
            abs(getattr(before[plane], key)) / limit,
            abs(getattr(after[plane], key)) / limit,
            _number(getattr(before[plane], key), unit),
            _number(getattr(after[plane], key), unit),
        )
        for plane in before
        if plane in after
        for what, key, limit, unit in (
            ("RCM-to-tip error", "position_mm", tolerance.position_mm, "mm"),
            ("deviation", "deviation_deg", tolerance.deviation_deg, "deg"),
        )
    ]


def _bar(ax: Axes, y: float, value: float, reach: float, which: str, k: int, text: str) -> None:
    """One bar, cut at ``reach`` with a break mark, and its label after its end."""
    colour = BEFORE if which == "before" else AFTER
    shown = min(value, reach)
    (bar,) = ax.barh([y], [shown], 0.34, color=colour)
    bar.set_gid(f"summary-bar-{which}-{k}")
    if value > reach:  # the break: two white slashes across the bar's end
        for dx in (-0.035, -0.02):
            x = reach * (1 + dx)
            ax.plot([x - 0.01 * reach, x + 0.01 * reach], [y - 0.2, y + 0.2], color="white", lw=2.2)
        text += f" ({value:.1f} tolerances, bar cut)"
    label = ax.annotate(
        f"{which} {text}",
        xy=(shown, y),
        xytext=(4, 0),
        textcoords="offset points",
        va="center",
        color=colour,
        bbox=LABEL_BOX,
    )
    label.set_gid(f"summary-label-{which}-{k}")


def summary_figure(
    before: Mapping[str, Errors], after: Mapping[str, Errors], tolerance: Tolerance
) -> Figure:
    """Per plane, |position error| and |deviation| before and after in tolerance units."""
    plt = pyplot()
    rows = _rows(before, after, tolerance)
    longest = max(max(r[1], r[2]) for r in rows)
    reach = max(1.5, min(longest, CUT_AT) * 1.05)
    fig, ax = plt.subplots(figsize=(MAX_WIDTH_IN - 0.3, 1.4 + 0.8 * len(rows)))
    y = np.arange(len(rows))[::-1].astype(float)
    for k, (yy, row) in enumerate(zip(y, rows)):
        _bar(ax, yy + 0.19, row[1], reach, "before", k, row[3])
        _bar(ax, yy - 0.19, row[2], reach, "after", k, row[4])
    ax.axvline(1.0, color=TARGET, ls="--", lw=1.5, zorder=0.5)
    ax.set_yticks(y, [r[0] for r in rows])
    ax.set_ylim(-0.6, len(rows) - 0.4)
    ticks = np.arange(0.0, reach + 1e-9, 0.5 if reach <= 3 else 1.0)
    ax.set_xticks(ticks, [f"{t:g}" for t in ticks])
    ax.set_xlim(0, reach * (1 + LABEL_ROOM))
    ax.set_xlabel("error as a multiple of its tolerance (left of the dashed line: within)")
    ax.grid(True, axis="x", lw=0.3)
    handles = [
        plt.Rectangle((0, 0), 1, 1, color=BEFORE),
        plt.Rectangle((0, 0), 1, 1, color=AFTER),
        plt.Line2D([], [], color=TARGET, ls="--", lw=1.5),
    ]
    names = [
        "before calibration",
        "after calibration",
        f"tolerance ({tolerance.position_mm:g} mm, {tolerance.deviation_deg:g} deg)",
    ]
    legend = ax.legend(
        handles, names, loc="lower left", bbox_to_anchor=(0.0, 1.01), ncol=3, frameon=False
    )
    legend.set_gid("summary-legend")
    fig.tight_layout()
    return fig


def deviation_figure(
    before: Mapping[str, Errors], after: Mapping[str, Errors], tolerance: Tolerance
) -> Figure:
    """Per plane, the deviation (degrees) before and after, an arrow between them, against
    the band within tolerance."""
    plt = pyplot()
    planes = [p for p in before if p in after]
    values = [before[p].deviation_deg for p in planes] + [after[p].deviation_deg for p in planes]
    tol = tolerance.deviation_deg
    low, high = min(*values, -tol), max(*values, tol)
    margin = 0.14 * (high - low)
    fig, ax = plt.subplots(figsize=(MAX_WIDTH_IN - 0.3, 1.5 + 0.95 * len(planes)))
    ax.axvspan(-tol, tol, color=TARGET, alpha=0.12, lw=0)
    ax.axvline(0.0, color=TARGET, lw=1.0)
    y = np.arange(len(planes))[::-1].astype(float)
    for k, (yy, plane) in enumerate(zip(y, planes)):
        b, a = before[plane].deviation_deg, after[plane].deviation_deg
        if abs(a - b) > 1e-3 * (high - low):
            ax.annotate(
                "",
                xy=(a, yy),
                xytext=(b, yy),
                arrowprops={
                    "arrowstyle": "-|>",
                    "color": "0.35",
                    "lw": 1.4,
                    "shrinkA": 6,
                    "shrinkB": 6,
                },
            )
        ax.plot(b, yy, "o", color=BEFORE, mec="k", ms=9, zorder=3)
        ax.plot(a, yy, "o", color=AFTER, mec="k", ms=9, zorder=3)
        for which, value, dy, va in (("before", b, 8, "bottom"), ("after", a, -8, "top")):
            label = ax.annotate(
                f"{which} {_number(value, 'deg', 2)}",
                xy=(value, yy),
                xytext=(0, dy),
                textcoords="offset points",
                ha="center",
                va=va,
                color=BEFORE if which == "before" else AFTER,
            )
            label.set_gid(f"deviation-label-{which}-{k}")
    ax.set_yticks(y, [f"plane {p}" for p in planes])
    ax.set_ylim(-0.75, len(planes) - 0.25)
    ax.set_xlim(low - margin, high + margin)
    ax.set_xlabel("deviation (deg); 0 is a perfect pivot")
    ax.grid(True, axis="x", lw=0.3)
    handles = [
        plt.Line2D([], [], marker="o", color=BEFORE, mec="k", ls="", ms=8),
        plt.Line2D([], [], marker="o", color=AFTER, mec="k", ls="", ms=8),
        plt.Rectangle((0, 0), 1, 1, color=TARGET, alpha=0.12),
    ]
    names = ["before calibration", "after calibration", f"within tolerance (+-{tol:g} deg)"]
    legend = ax.legend(
        handles, names, loc="lower left", bbox_to_anchor=(0.0, 1.01), ncol=3, frameon=False
    )
    legend.set_gid("deviation-legend")
    fig.tight_layout()
    return fig
