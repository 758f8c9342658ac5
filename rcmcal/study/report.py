"""The study report: one self-contained HTML page (figures embedded as PNG), in the style of
the calibration report (:mod:`rcmcal.report.html`), and the summary JSON beside it.

Sections: success rate with its Wilson interval, maneuvers per plane (histograms), final true
residuals per plane (histograms with the tolerance), failures by cause, the worst samples with
their seeds (``rcmcal study --replay SEED`` re-runs one), and which tolerance drives failures.
"""

from __future__ import annotations

import html
from collections.abc import Mapping, Sequence
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING, Any

import numpy as np

from rcmcal.files import atomic_write_text
from rcmcal.report.html import STYLE, figure_png
from rcmcal.study.store import StudyColumns

if TYPE_CHECKING:
    from matplotlib.figure import Figure


def _table(headers: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    head = "".join(f"<th>{html.escape(str(h))}</th>" for h in headers)
    body = "".join(
        "<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in row) + "</tr>" for row in rows
    )
    return f"<table><tr>{head}</tr>{body}</table>"


def _img(data: str, alt: str) -> str:
    return f"<img alt='{html.escape(alt)}' src='data:image/png;base64,{data}'>"


def _fmt(value: Any, digits: int = 3) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


def figures(
    rows: StudyColumns | Sequence[Mapping[str, Any]],
    planes: Sequence[str],
    summary: Mapping[str, Any],
    tol: Mapping,
) -> dict[str, str]:
    """PNG (base64) figures: maneuvers, residuals and sensitivity, from the study's columns
    (or rows in memory)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    columns = rows if isinstance(rows, StudyColumns) else StudyColumns.from_rows(rows)
    out = {
        "maneuvers": _maneuvers_figure(plt, columns, planes),
        "residuals": _residuals_figure(plt, columns, planes, tol),
    }
    sens = summary.get("sensitivity", [])[:6]
    if sens:
        out["sensitivity"] = _sensitivity_figure(plt, sens)
    return out


def _finite(columns: StudyColumns, key: str) -> np.ndarray:
    """A column's finite values."""
    v = columns.column(key)
    return v[np.isfinite(v)]


def _png(plt: ModuleType, fig: Figure) -> str:
    """The figure laid out, as base64 PNG, and closed."""
    fig.tight_layout()
    data = figure_png(fig)
    plt.close(fig)
    return data


def _maneuvers_figure(plt: ModuleType, columns: StudyColumns, planes: Sequence[str]) -> str:
    """Histograms of the maneuvers per calibration, one per plane."""
    fig, axes = plt.subplots(1, len(planes), figsize=(5 * len(planes), 3.2), squeeze=False)
    for ax, p in zip(axes[0], planes):
        m = _finite(columns, f"maneuvers_{p}").astype(int)
        if len(m):
            ax.hist(m, bins=np.arange(m.min() - 0.5, m.max() + 1.5), color="tab:blue", rwidth=0.8)
        ax.set_title(f"plane {p}: maneuvers per calibration")
        ax.set_xlabel("maneuvers")
        ax.set_ylabel("samples")
    return _png(plt, fig)


def _residuals_figure(
    plt: ModuleType, columns: StudyColumns, planes: Sequence[str], tol: Mapping
) -> str:
    """Histograms of the final true position error (mm) and deviation (deg) per plane, with
    the tolerance as dashed lines."""
    fig, axes = plt.subplots(2, len(planes), figsize=(5 * len(planes), 6), squeeze=False)
    for j, p in enumerate(planes):
        for i, (key, unit, limit) in enumerate(
            (
                ("true_position_mm", "mm", tol["position_mm"]),
                ("true_deviation_deg", "deg", tol["deviation_deg"]),
            )
        ):
            ax = axes[i][j]
            values = _finite(columns, f"{key}_{p}")
            if len(values):
                ax.hist(values, bins=30, color="tab:blue" if i == 0 else "tab:orange")
            for x in (-limit, limit):
                ax.axvline(x, color="tab:red", lw=1, ls="--")
            what = "position error" if i == 0 else "deviation"
            ax.set_title(f"plane {p}: final true {what}")
            ax.set_xlabel(unit)
            ax.set_ylabel("samples")
    return _png(plt, fig)


def _sensitivity_figure(plt: ModuleType, sens: Sequence[Mapping[str, Any]]) -> str:
    """Bars of the success rate by quartile of each parameter's |drawn error|."""
    fig, ax = plt.subplots(figsize=(8, 3.5))
    width = 0.8 / len(sens)
    for k, s in enumerate(sens):
        rates = [
            b["success_rate"] if b["success_rate"] is not None else np.nan
            for b in s["success_by_abs_error"]
        ]
        ax.bar(
            np.arange(len(rates)) + k * width,
            rates,
            width,
            label=f"{s['parameter']} ({s['unit']})",
        )
    ax.set_xticks(np.arange(len(rates)) + 0.4 - width / 2)
    ax.set_xticklabels([f"quartile {i + 1}" for i in range(len(rates))])
    ax.set_ylabel("success rate")
    ax.set_ylim(0, 1.05)
    ax.set_title("success rate by quartile of |drawn error|")
    ax.legend(fontsize=8, ncol=3, loc="lower left")
    return _png(plt, fig)


def render_report(
    meta: Mapping[str, Any],
    summary: Mapping[str, Any],
    rows: StudyColumns | Sequence[Mapping[str, Any]],
) -> str:
    """The self-contained HTML report of a study (figures embedded as PNG)."""
    e = html.escape
    tol = meta["settings"]["tolerance"]
    figs = figures(rows, list(summary["maneuvers"]), summary, tol)
    parts = _header(meta, summary)
    parts += _maneuvers_section(summary, figs)
    parts += _residuals_section(summary, figs)
    parts += _failures_section(summary)
    parts += _sensitivity_section(summary, figs)
    parts.append(
        f"<p><small>protocol {e(meta['protocol_digest'])}, URDF structure "
        f"{e(meta['urdf_checksum'][:12])}; generated by rcmcal study</small></p></body></html>"
    )
    return "\n".join(parts)


def _header(meta: Mapping[str, Any], summary: Mapping[str, Any]) -> list[str]:
    e = html.escape
    tol = meta["settings"]["tolerance"]
    low, high = summary["success_ci"]
    rate = summary["success_rate"]
    return [
        f"<!doctype html><html><head><meta charset='utf-8'><title>rcmcal study: {e(meta['robot'])}"
        f"</title><style>{STYLE}</style></head><body>",
        f"<h1>Tolerance study of {e(meta['robot'])}</h1>",
        f"<p>{summary['samples']} simulated assemblies, {e(meta['settings']['model'])} measurement "
        f"model, method {e(meta['settings']['method'])}, tolerance {tol['position_mm']:g} mm / "
        f"{tol['deviation_deg']:g} deg. Success: the loop converged and the hidden robot's final "
        "error is within tolerance in every plane.</p>",
        f"<h2>Success rate: {_fmt(100 * rate if rate is not None else None, 1)} % "
        f"(95 % Wilson interval {100 * low:.1f} - {100 * high:.1f} %)</h2>",
        "<h2>Tolerances drawn</h2>",
        _table(
            ["parameter", "distribution", "size"],
            [
                [n, t["distribution"], f"{t.get('sigma', t.get('half_width'))}"]
                for n, t in meta["tolerances"]["parameters"].items()
            ],
        ),
    ]


def _maneuvers_section(summary: Mapping[str, Any], figs: Mapping[str, str]) -> list[str]:
    rows = [
        [p, _fmt(m["mean"], 2), m["max"], ", ".join(f"{k}: {v}" for k, v in m["histogram"].items())]
        for p, m in summary["maneuvers"].items()
    ]
    return [
        "<h2>Maneuvers per plane</h2>",
        _table(["plane", "mean", "max", "histogram (maneuvers: samples)"], rows),
        _img(figs["maneuvers"], "maneuvers per plane"),
    ]


def _residuals_section(summary: Mapping[str, Any], figs: Mapping[str, str]) -> list[str]:
    headers = ["plane", "|position| p95 (mm)", "|position| max (mm)"]
    headers += ["|deviation| p95 (deg)", "|deviation| max (deg)"]
    rows = [
        [p]
        + [_fmt(r[k]) for k in ("position_mm_p95", "position_mm_max")]
        + [_fmt(r[k]) for k in ("deviation_deg_p95", "deviation_deg_max")]
        for p, r in summary["residual"].items()
    ]
    return [
        "<h2>Final true residuals</h2>",
        _table(headers, rows),
        _img(figs["residuals"], "final true residuals"),
    ]


def _failures_section(summary: Mapping[str, Any]) -> list[str]:
    worst = [
        [
            w["seed"],
            "yes" if w["success"] else "no",
            w["cause"],
            _fmt(w["residual_over_tolerance"], 2),
            ", ".join(f"{k} {v:+.3f}" for k, v in w["drawn"].items()),
        ]
        for w in summary["worst"]
    ]
    return [
        "<h2>Failures by cause</h2>",
        _table(["cause", "samples"], [[c, n] for c, n in summary["failures"].items()]),
        *failure_causes_section(summary),
        "<h2>Worst samples</h2><p>Re-run one with "
        "<code>rcmcal study ROBOT -o DIR --replay SEED</code>.</p>",
        _table(["seed", "success", "cause", "residual / tolerance", "drawn errors"], worst),
    ]


def failure_causes_section(summary: Mapping[str, Any]) -> list[str]:
    """The failures by what caused them (``summary["failure_causes"]``: the drawn error, an
    instrument or an arm parameter, that left the largest error the loop could not correct):
    one row per parameter with its failures, its share of the failures and of all samples (%),
    each source's total first."""
    causes = summary.get("failure_causes") or {}
    failed = sum(c["samples"] for c in causes.values())
    samples = summary.get("samples") or 0
    head = [
        "<h2>What caused the failures</h2>",
        "<p>Each failure's cause: the drawn error (an instrument or an arm parameter) whose "
        "effect left the largest share of the tolerance uncorrected.</p>",
    ]
    if not failed:
        return [*head, "<p>No failure to attribute.</p>"]

    def pct(count: int, total: int) -> str:
        return _fmt(100 * count / total, 1) if total else "-"

    rows = []
    for source, entry in causes.items():
        if not entry["samples"]:
            continue
        n = entry["samples"]
        rows.append([source, "(all)", n, pct(n, failed), pct(n, samples)])
        for name, count in entry["parameters"].items():
            rows.append([source, name, count, pct(count, failed), pct(count, samples)])
    headers = ["source", "parameter", "failures", "% of failures", "% of samples"]
    return [*head, _table(headers, rows)]


def _sensitivity_section(summary: Mapping[str, Any], figs: Mapping[str, str]) -> list[str]:
    headers = ["parameter", "unit", "failure index"]
    headers += [f"success, |error| quartile {i + 1}" for i in range(4)]
    rows = [
        [s["parameter"], s["unit"], _fmt(s["failure_index"])]
        + [_fmt(b["success_rate"], 2) for b in s["success_by_abs_error"]]
        for s in summary["sensitivity"]
    ]
    parts = [
        "<h2>Which tolerance drives failures</h2>",
        "<p>Failure index: the share of the failures' variance that the parameter's drawn error "
        "explains alone (a binned first-order Sobol index, 0 to 1).</p>",
        _table(headers, rows),
    ]
    if "sensitivity" in figs:
        parts.append(_img(figs["sensitivity"], "success rate by drawn error"))
    return parts


def write_report(
    path: str | Path,
    meta: Mapping[str, Any],
    summary: Mapping[str, Any],
    rows: StudyColumns | Sequence[Mapping],
) -> Path:
    return atomic_write_text(path, render_report(meta, summary, rows))
