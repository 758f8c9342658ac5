"""Figures of the analysis (matplotlib, imported only when plotting).

Per parameter, like the paper's Fig. 7 and 9: in each working plane, the band swept by the
needle of the perturbed physical robot against the ideal one, with the estimated RCM points.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING

from rcmcal.analysis.analyzer import Analysis, PlaneObservations, project_maneuver
from rcmcal.geometry.estimate import estimate_rcm
from rcmcal.units import user_scale

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name)


def plot_ablation(
    analysis: Analysis, directory: str | Path, names: list[str] | None = None
) -> list[Path]:
    """Write one PNG per parameter into ``directory``: the given ``names``, else the robot's
    named (aliased) and instrument parameters, else (a bare URDF) every one with an effect."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    setup = analysis.setup
    if names is None:
        names = _default_names(analysis)
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    ideal = {
        p.name: project_maneuver(setup.needle, analysis.maneuvers[p.name], p, setup.needle_length_m)
        for p in analysis.planes
    }
    written = []
    for name in names:
        fig = _parameter_figure(plt, analysis, name, ideal)
        path = out / f"{_safe(setup.display(name))}.png"
        fig.savefig(path, dpi=90)
        plt.close(fig)
        written.append(path)
    return written


def _default_names(analysis: Analysis) -> list[str]:
    """The robot's named (aliased) and instrument parameters, else every one with an effect."""
    setup = analysis.setup
    chosen = set(setup.instrument_parameters) | set(setup.aliases.values())
    return [n for n in analysis.parameters if n in chosen] or [
        n for n in analysis.parameters if any(e.cls != "none" for e in analysis.effects[n].values())
    ]


def _parameter_figure(
    plt: ModuleType, analysis: Analysis, name: str, ideal: Mapping[str, PlaneObservations]
) -> Figure:
    """One parameter's figure: per plane, the ideal needle against the one perturbed by the
    ablation's delta (mm or deg) of ``name``."""
    setup, model = analysis.setup, analysis.setup.model
    length = setup.needle_length_m
    param = model.parameter(name)
    delta_user = analysis.settings.delta_deg if param.is_angular else analysis.settings.delta_mm
    physical = setup.needle.on(model.with_deltas({name: delta_user * user_scale(model, name)}))
    label = f"{setup.display(name)} {delta_user:+g} {'deg' if param.is_angular else 'mm'}"
    fig, axes = plt.subplots(1, len(analysis.planes), figsize=(11, 4.8))
    for ax, plane in zip(axes, analysis.planes):
        perturbed = project_maneuver(physical, analysis.maneuvers[plane.name], plane, length)
        _plot_needle(ax, "ideal", ideal[plane.name], "0.55", length)
        _plot_needle(ax, label, perturbed, "tab:red", length)
        effect = analysis.effects[name][plane.name]
        ax.set_title(f"plane {plane.name}: {effect.cls}")
        ax.set_xlabel("along the needle at home (mm)")
        ax.set_ylabel("across (mm)")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(True, lw=0.3)
        ax.legend(fontsize=7, loc="best")
    fig.suptitle(f"{setup.name}: {setup.display(name)} ({name})")
    fig.tight_layout()
    return fig


def _plot_needle(
    ax: Axes, label: str, obs: PlaneObservations, colour: str, length_m: float
) -> None:
    """The band the needle sweeps (every third pose), the shoulder's path and the estimated
    RCM point, in mm."""
    shoulders, tips = obs.shoulders * 1e3, obs.tips * 1e3
    for s, t in zip(shoulders[::3], tips[::3]):
        ax.plot([s[0], t[0]], [s[1], t[1]], color=colour, lw=0.6, alpha=0.6)
    ax.plot(
        shoulders[:, 0],
        shoulders[:, 1],
        color=colour,
        lw=1.5,
        label=f"{label}: shoulder",
    )
    est = estimate_rcm(obs.shoulders, obs.directions, length_m)
    ax.plot(
        *(est.rcm_point * 1e3),
        "o",
        color=colour,
        ms=6,
        label=f"{label}: RCM {est.rcm_to_tip * 1e3:.2f} mm, {math.degrees(est.deviation_rad):+.2f} deg",
    )
