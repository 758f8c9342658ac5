"""The study's summary and report as they were computed before the columnar reader: from a
list of row dicts (``ResultStore.iter_rows``). Frozen here, unchanged but for this docstring
and the merged imports, so ``tests/test_study_summary.py`` can check that the columnar summary
and report give the same document and the same HTML for the same rows."""

# ruff: noqa

from __future__ import annotations

import html
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from rcmcal.files import atomic_write_text
from rcmcal.report.html import STYLE, figure_png
from rcmcal.study.report import failure_causes_section
from rcmcal.study.runner import CAUSES

#: z of the two-sided 95 % interval.
Z95 = 1.959963984540054
WORST = 5
#: Quantile bins of a drawn error for the success-rate table and the first-order index.
BINS = 4


def wilson_interval(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (fractions in [0, 1])."""
    if n <= 0:
        return (0.0, 1.0)
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    low = 0.0 if successes <= 0 else max(0.0, centre - half)
    high = 1.0 if successes >= n else min(1.0, centre + half)  # exact at the ends
    return (low, high)


def _column(rows: Sequence[Mapping[str, Any]], key: str) -> np.ndarray:
    return np.array([float(r.get(key, math.nan)) for r in rows], dtype=float)


def _finite(values: np.ndarray) -> np.ndarray:
    return values[np.isfinite(values)]


def _p95(values: np.ndarray) -> float | None:
    values = _finite(values)
    return float(np.percentile(np.abs(values), 95)) if len(values) else None


def first_order_index(x: np.ndarray, y: np.ndarray, bins: int = BINS) -> float:
    """Var(E[y | bin of x]) / Var(y): the share of y's variance one input explains alone
    (a binned first-order Sobol index; 0 when y does not vary)."""
    keep = np.isfinite(x)
    x, y = x[keep], y[keep]
    if len(y) < 2 * bins or np.var(y) == 0:
        return 0.0
    edges = np.quantile(x, np.linspace(0, 1, bins + 1))
    which = np.clip(np.searchsorted(edges, x, side="right") - 1, 0, bins - 1)
    means = np.array(
        [y[which == b].mean() if np.any(which == b) else y.mean() for b in range(bins)]
    )
    weights = np.array([np.mean(which == b) for b in range(bins)])
    return float(np.sum(weights * (means - y.mean()) ** 2) / np.var(y))


def sensitivity(rows: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Per drawn parameter: success rate per quartile of |drawn error| and the first-order
    index of failure; sorted, the parameter that drives failures first."""
    success = _column(rows, "success")
    result = []
    for key in [k for k in (rows[0] if rows else {}) if k.startswith("drawn_")]:
        name, unit = key[len("drawn_") :].rsplit("_", 1)
        x = _column(rows, key)
        size = np.abs(x)
        edges = np.quantile(size, np.linspace(0, 1, BINS + 1)) if len(size) else np.zeros(BINS + 1)
        which = np.clip(np.searchsorted(edges, size, side="right") - 1, 0, BINS - 1)
        table = []
        for b in range(BINS):
            mask = which == b
            table.append(
                {
                    "abs_error_from": float(edges[b]),
                    "abs_error_to": float(edges[b + 1]),
                    "samples": int(mask.sum()),
                    "success_rate": float(success[mask].mean()) if mask.any() else None,
                }
            )
        result.append(
            {
                "parameter": name,
                "unit": unit,
                "failure_index": first_order_index(x, 1.0 - success),
                "success_by_abs_error": table,
            }
        )
    return sorted(result, key=lambda r: -r["failure_index"])


def _failure_causes(rows: Sequence[Mapping[str, Any]], n: int) -> dict[str, Any]:
    """The failed rows' ``cause_parameter`` (``arm:NAME``) by source, then by name (most first)."""
    out: dict[str, Any] = {}
    for source in ("instrument", "arm"):
        names = [
            str(r.get("cause_parameter") or "")[len(source) + 1 :]
            for r in rows
            if r.get("success") == 0
            and str(r.get("cause_parameter") or "").startswith(f"{source}:")
        ]
        counts = {name: names.count(name) for name in dict.fromkeys(names)}
        out[source] = {
            "samples": len(names),
            "share": len(names) / n if n else 0.0,
            "parameters": dict(sorted(counts.items(), key=lambda kv: -kv[1])),
        }
    return out


def summarise(
    rows: Sequence[Mapping[str, Any]],
    planes: Sequence[str],
    tolerance_mm: float,
    tolerance_deg: float,
) -> dict[str, Any]:
    """The summary document (SPEC.md ``rcmcal study`` keys and more)."""
    n = len(rows)
    success = _column(rows, "success")
    wins = int(np.nansum(success))
    low, high = wilson_interval(wins, n)
    maneuvers, residual = {}, {}
    for p in planes:
        m = _finite(_column(rows, f"maneuvers_{p}"))
        values, counts = np.unique(m.astype(int), return_counts=True) if len(m) else ([], [])
        maneuvers[p] = {
            "mean": float(m.mean()) if len(m) else None,
            "max": int(m.max()) if len(m) else None,
            "histogram": {str(int(v)): int(c) for v, c in zip(values, counts)},
        }
        pos, dev = _column(rows, f"true_position_mm_{p}"), _column(rows, f"true_deviation_deg_{p}")
        residual[p] = {
            "position_mm_p95": _p95(pos),
            "deviation_deg_p95": _p95(dev),
            "position_mm_max": float(np.max(np.abs(_finite(pos)))) if len(_finite(pos)) else None,
            "deviation_deg_max": float(np.max(np.abs(_finite(dev)))) if len(_finite(dev)) else None,
        }
    failures = {c: 0 for c in CAUSES}
    for r in rows:
        if not r.get("success") and r.get("cause") != "none":
            failures[str(r.get("cause"))] = failures.get(str(r.get("cause")), 0) + 1
    return {
        "samples": n,
        "successes": wins,
        "success_rate": wins / n if n else None,
        "success_ci": [low, high],
        "maneuvers": maneuvers,
        "residual": residual,
        "failures": failures,
        "failure_share": (n - wins) / n if n else None,
        "failure_causes": _failure_causes(rows, n),
        "worst": worst_samples(rows, planes, tolerance_mm, tolerance_deg),
        "sensitivity": sensitivity(rows),
        "worker_samples_per_s": _rate(rows),
    }


def _norm(row: Mapping[str, Any], planes: Sequence[str], mm: float, deg: float) -> float:
    values = []
    for p in planes:
        values.append(abs(float(row.get(f"true_position_mm_{p}", math.nan))) / mm)
        values.append(abs(float(row.get(f"true_deviation_deg_{p}", math.nan))) / deg)
    values = [v for v in values if math.isfinite(v)]
    return max(values) if values else math.inf


def worst_samples(
    rows: Sequence[Mapping[str, Any]],
    planes: Sequence[str],
    mm: float,
    deg: float,
    most: int = WORST,
) -> list[dict[str, Any]]:
    """The samples farthest from tolerance (true residual / tolerance, failures first)."""
    ranked = sorted(rows, key=lambda r: (bool(r.get("success")), -_norm(r, planes, mm, deg)))
    out = []
    for r in ranked[:most]:
        entry = {
            "seed": int(r["seed"]),
            "success": bool(r.get("success")),
            "cause": r.get("cause"),
            "stop_reason": r.get("stop_reason"),
            "residual_over_tolerance": _norm(r, planes, mm, deg),
        }
        entry["drawn"] = {k[len("drawn_") :]: r[k] for k in r if k.startswith("drawn_")}
        out.append(entry)
    return out


def _rate(rows: Sequence[Mapping[str, Any]]) -> float | None:
    """Samples per second per worker core, from each sample's own elapsed time (s; a
    worker's first sample includes its warm-up)."""
    elapsed = _finite(_column(rows, "elapsed_s"))
    return float(len(elapsed) / elapsed.sum()) if len(elapsed) and elapsed.sum() > 0 else None


# -- report.py --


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
    rows: Sequence[Mapping[str, Any]],
    planes: Sequence[str],
    summary: Mapping[str, Any],
    tol: Mapping,
) -> dict[str, str]:
    """PNG (base64) figures: maneuvers, residuals and sensitivity."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    def col(key: str) -> np.ndarray:
        v = np.array([float(r.get(key, np.nan)) for r in rows], float)
        return v[np.isfinite(v)]

    out = {}
    fig, axes = plt.subplots(1, len(planes), figsize=(5 * len(planes), 3.2), squeeze=False)
    for ax, p in zip(axes[0], planes):
        m = col(f"maneuvers_{p}").astype(int)
        if len(m):
            ax.hist(m, bins=np.arange(m.min() - 0.5, m.max() + 1.5), color="tab:blue", rwidth=0.8)
        ax.set_title(f"plane {p}: maneuvers per calibration")
        ax.set_xlabel("maneuvers")
        ax.set_ylabel("samples")
    fig.tight_layout()
    out["maneuvers"] = figure_png(fig)
    plt.close(fig)

    fig, axes = plt.subplots(2, len(planes), figsize=(5 * len(planes), 6), squeeze=False)
    for j, p in enumerate(planes):
        for i, (key, unit, limit) in enumerate(
            (
                ("true_position_mm", "mm", tol["position_mm"]),
                ("true_deviation_deg", "deg", tol["deviation_deg"]),
            )
        ):
            ax = axes[i][j]
            values = col(f"{key}_{p}")
            if len(values):
                ax.hist(values, bins=30, color="tab:blue" if i == 0 else "tab:orange")
            for x in (-limit, limit):
                ax.axvline(x, color="tab:red", lw=1, ls="--")
            what = "position error" if i == 0 else "deviation"
            ax.set_title(f"plane {p}: final true {what}")
            ax.set_xlabel(unit)
            ax.set_ylabel("samples")
    fig.tight_layout()
    out["residuals"] = figure_png(fig)
    plt.close(fig)

    sens = summary.get("sensitivity", [])[:6]
    if sens:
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
        fig.tight_layout()
        out["sensitivity"] = figure_png(fig)
        plt.close(fig)
    return out


def render_report(
    meta: Mapping[str, Any], summary: Mapping[str, Any], rows: Sequence[Mapping[str, Any]]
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
        *failure_causes_section(summary),  # the summary's table: the same code
        "<h2>Worst samples</h2><p>Re-run one with "
        "<code>rcmcal study ROBOT -o DIR --replay SEED</code>.</p>",
        _table(["seed", "success", "cause", "residual / tolerance", "drawn errors"], worst),
    ]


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
    path: str | Path, meta: Mapping[str, Any], summary: Mapping[str, Any], rows: Sequence[Mapping]
) -> Path:
    return atomic_write_text(path, render_report(meta, summary, rows))
