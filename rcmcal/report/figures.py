"""The calibration report's figures (matplotlib, imported only when drawing); lengths in mm.

- :func:`plane_figure`: one plane's needle centre lines around the target RCM before and after,
  and the measured RCM point against its target, all three panels on one scale, one legend
  below them (none over the plot), each panel's measured errors in its title.

The before/after charts of every plane are in :mod:`rcmcal.report.charts`.

Each maneuver is drawn in its own frame: the origin is its target RCM (on the needle's centre
line at the middle of the pivot, the protocol's RCM-to-tip distance from the tip), ``along``
points from the RCM toward the tip, ``across`` is perpendicular in the image plane. So the
before and after maneuvers, commanded from different software models, share one picture.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from types import ModuleType
from typing import TYPE_CHECKING, Any

import numpy as np

from rcmcal.analysis.analyzer import Tolerance
from rcmcal.geometry.estimate import estimate_rcm, needle_angles, shoulder_fit, unit_rows

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

BEFORE, AFTER, TARGET = "#c0392b", "#1e8449", "#1f4e9c"  # red, green, blue
#: Every how many frames a centre line is drawn.
LINE_STRIDE = 2


@dataclass(frozen=True)
class Errors:
    """One plane's measured errors: RCM-to-tip minus target (mm), deviation (degrees)."""

    position_mm: float
    deviation_deg: float


@dataclass(frozen=True)
class ManeuverView:
    """One maneuver's observations in its target frame (mm): centre lines (shoulder, unit
    direction hub -> tip), the measured RCM point, its errors."""

    shoulders: np.ndarray  #: (N, 2) along, across
    directions: np.ndarray  #: (N, 2)
    rcm: np.ndarray  #: (2,) the measured RCM point
    rcm_to_tip_mm: float
    deviation_deg: float


def pyplot() -> ModuleType:
    """matplotlib's pyplot on the Agg backend (no display)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def maneuver_view(
    observations: Mapping[str, Any], needle_length_mm: float, target_mm: float
) -> ManeuverView:
    """The maneuver's observations (``shoulders_mm``, ``directions``) in its target frame."""
    shoulders = np.asarray(observations["shoulders_mm"], float)
    directions = unit_rows(np.asarray(observations["directions"], float))
    est = estimate_rcm(shoulders, directions, needle_length_mm)
    angles = needle_angles(directions)
    middle = 0.5 * (angles.max() + angles.min())
    shoulder_mid, _, _ = shoulder_fit(shoulders, angles, middle)
    axis = np.array([math.cos(middle), math.sin(middle)])
    target = shoulder_mid + (needle_length_mm - target_mm) * axis
    rotation = np.array([axis, [-axis[1], axis[0]]])  # rows: along, across
    return ManeuverView(
        (shoulders - target) @ rotation.T,
        directions @ rotation.T,
        rotation @ (est.rcm_point - target),
        est.rcm_to_tip,
        math.degrees(est.deviation_rad),
    )


def _half_width(views: Sequence[ManeuverView], tolerance: Tolerance) -> float:
    """Half the side (mm) of the square around the target that every panel shows."""
    reach = max(float(np.abs(v.rcm).max()) for v in views)
    return max(3.0 * tolerance.position_mm, 1.6 * reach, 0.5)


def _lines(ax: Axes, view: ManeuverView, colour: str, label: str, length_mm: float) -> None:
    """The centre lines, shoulder to tip (every :data:`LINE_STRIDE`-th frame)."""
    stride = slice(None, None, LINE_STRIDE)
    for k, (s, d) in enumerate(zip(view.shoulders[stride], view.directions[stride])):
        tip = s + length_mm * d
        ax.plot(
            [s[0], tip[0]],
            [s[1], tip[1]],
            color=colour,
            lw=0.7,
            alpha=0.55,
            label=label if k == 0 else None,
        )


def _target(ax: Axes, tolerance: Tolerance, target_mm: float, half: float) -> None:
    """The target point and the position tolerance band along the needle."""
    ax.axvspan(
        -tolerance.position_mm,
        tolerance.position_mm,
        color=TARGET,
        alpha=0.08,
        label=f"tolerance: RCM-to-tip within +-{tolerance.position_mm:g} mm",
    )
    ax.plot(
        0, 0, "+", color=TARGET, ms=16, mew=2.2, label=f"target RCM: {target_mm:g} mm from the tip"
    )
    ax.set_xlim(-half, half)
    ax.set_ylim(-half, half)
    ax.set_aspect("equal")
    ax.grid(True, lw=0.3)


def _rcm_label(name: str, view: ManeuverView, target_mm: float) -> str:
    error = round(view.rcm_to_tip_mm - target_mm, 3) + 0.0  # never -0.000
    deviation = round(view.deviation_deg, 2) + 0.0
    return f"{name}: RCM {error:+.3f} mm, deviation {deviation:+.2f} deg"


def _maneuver_panel(
    ax: Axes, view: ManeuverView, which: str, colour: str, scene: dict[str, Any]
) -> None:
    _lines(ax, view, colour, f"{which}: needle centre lines", scene["length_mm"])
    _target(ax, scene["tolerance"], scene["target_mm"], scene["half"])
    ax.plot(*view.rcm, "o", color=colour, mec="k", ms=8, label=f"{which}: measured RCM")
    ax.set_title(f"{_rcm_label(which, view, scene['target_mm'])}\nthe lines cross at the RCM")


def plane_figure(
    plane: str,
    before: ManeuverView,
    after: ManeuverView,
    tolerance: Tolerance,
    target_mm: float,
    length_mm: float,
) -> Figure:
    """One plane: before, after, and both RCM points against the target, on one scale; one
    legend for the three panels, below them."""
    from rcmcal.report.svg import MAX_WIDTH_IN

    plt = pyplot()
    half = _half_width([before, after], tolerance)
    scene = {"tolerance": tolerance, "target_mm": target_mm, "half": half, "length_mm": length_mm}
    fig, axes = plt.subplots(
        1, 3, figsize=(MAX_WIDTH_IN - 0.3, 5.4), sharex=True, sharey=True, layout="constrained"
    )
    _maneuver_panel(axes[0], before, "before", BEFORE, scene)
    _maneuver_panel(axes[1], after, "after", AFTER, scene)
    ax = axes[2]
    _target(ax, tolerance, target_mm, half)
    ax.annotate(
        "",
        xy=after.rcm,
        xytext=before.rcm,
        arrowprops={"arrowstyle": "->", "color": "0.3", "lw": 1.2},
    )
    ax.plot(*before.rcm, "o", color=BEFORE, mec="k", ms=9)
    ax.plot(*after.rcm, "o", color=AFTER, mec="k", ms=9)
    ax.set_title("the RCM point against its target\n(before to after)")
    axes[0].set_ylabel("across the needle (mm from the target)")
    axes[1].set_xlabel("along the needle, toward the tip (mm from the target)")
    handles, names = axes[0].get_legend_handles_labels()
    more, more_names = axes[1].get_legend_handles_labels()
    keep = [i for i, n in enumerate(more_names) if n.startswith("after")]
    legend = fig.legend(
        handles + [more[i] for i in keep],
        names + [more_names[i] for i in keep],
        loc="outside lower center",
        ncol=3,
        frameon=False,
    )
    legend.set_gid(f"plane-{plane}-legend")
    return fig
