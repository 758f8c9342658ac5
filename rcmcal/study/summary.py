"""The study's figures from its rows: success rate with a Wilson interval, maneuvers and true
residuals per plane, failures by cause, the worst samples, and which tolerance drives failures.

Computed from columns (:class:`~rcmcal.study.store.StudyColumns`: float64 arrays read from
``samples.csv``), never from a dict per row, so memory grows by about 8 bytes a numeric cell;
the worst samples are ranked on the columns and only those few rows are read whole.

Units: mm and degrees, as in the rows.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from rcmcal.study.contributors import failure_causes
from rcmcal.study.runner import CAUSES
from rcmcal.study.store import StudyColumns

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


def _columns(rows: StudyColumns | Sequence[Mapping[str, Any]]) -> StudyColumns:
    return rows if isinstance(rows, StudyColumns) else StudyColumns.from_rows(rows)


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


def sensitivity(rows: StudyColumns | Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Per drawn parameter: success rate per quartile of |drawn error| and the first-order
    index of failure; sorted, the parameter that drives failures first."""
    columns = _columns(rows)
    success = columns.column("success")
    result = []
    for key in [k for k in (columns.names if len(columns) else []) if k.startswith("drawn_")]:
        name, unit = key[len("drawn_") :].rsplit("_", 1)
        x = columns.column(key)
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


def summarise(
    rows: StudyColumns | Sequence[Mapping[str, Any]],
    planes: Sequence[str],
    tolerance_mm: float,
    tolerance_deg: float,
) -> dict[str, Any]:
    """The summary document (SPEC.md ``rcmcal study`` keys and more), from the study's
    columns (or rows in memory, converted to columns)."""
    columns = _columns(rows)
    n = len(columns)
    success = columns.column("success")
    wins = int(np.nansum(success))
    low, high = wilson_interval(wins, n)
    maneuvers, residual = {}, {}
    for p in planes:
        m = _finite(columns.column(f"maneuvers_{p}"))
        values, counts = np.unique(m.astype(int), return_counts=True) if len(m) else ([], [])
        maneuvers[p] = {
            "mean": float(m.mean()) if len(m) else None,
            "max": int(m.max()) if len(m) else None,
            "histogram": {str(int(v)): int(c) for v, c in zip(values, counts)},
        }
        pos = columns.column(f"true_position_mm_{p}")
        dev = columns.column(f"true_deviation_deg_{p}")
        residual[p] = {
            "position_mm_p95": _p95(pos),
            "deviation_deg_p95": _p95(dev),
            "position_mm_max": float(np.max(np.abs(_finite(pos)))) if len(_finite(pos)) else None,
            "deviation_deg_max": float(np.max(np.abs(_finite(dev)))) if len(_finite(dev)) else None,
        }
    return {
        "samples": n,
        "successes": wins,
        "success_rate": wins / n if n else None,
        "success_ci": [low, high],
        "maneuvers": maneuvers,
        "residual": residual,
        "failures": failures_by_cause(columns),
        "failure_share": (n - wins) / n if n else None,
        "failure_causes": failure_causes(_cause_parameters(columns), n),
        "worst": worst_samples(columns, planes, tolerance_mm, tolerance_deg),
        "sensitivity": sensitivity(columns),
        "worker_samples_per_s": _rate(columns),
    }


def failures_by_cause(columns: StudyColumns) -> dict[str, int]:
    """Samples that failed, by cause: every cause of :data:`CAUSES` (0 when none), then any
    other cause in seed order of its first failure."""
    success = columns.column("success")
    failed = (success == 0) & (columns.cause != _code(columns, "none"))
    codes, first, counts = np.unique(columns.cause[failed], return_index=True, return_counts=True)
    failures = {c: 0 for c in CAUSES}
    for i in np.argsort(first, kind="stable"):
        name = columns.causes[codes[i]]
        failures[name] = failures.get(name, 0) + int(counts[i])
    return failures


def _cause_parameters(columns: StudyColumns) -> list[str]:
    """The failed rows' ``cause_parameter`` (``arm:NAME``; only those rows are read whole)."""
    failed = np.flatnonzero(columns.column("success") == 0)
    if not len(failed) or "cause_parameter" not in columns.names:
        return []
    return [str(r.get("cause_parameter") or "") for r in columns.rows(failed)]


def _code(columns: StudyColumns, cause: str) -> int:
    return columns.causes.index(cause) if cause in columns.causes else -1


def _norms(columns: StudyColumns, planes: Sequence[str], mm: float, deg: float) -> np.ndarray:
    """Per row: the largest finite |true residual| / tolerance over the planes (inf if none)."""
    parts = [np.zeros((len(columns), 0))]
    for p in planes:
        parts.append(np.abs(columns.column(f"true_position_mm_{p}"))[:, None] / mm)
        parts.append(np.abs(columns.column(f"true_deviation_deg_{p}"))[:, None] / deg)
    values = np.hstack(parts)
    finite = np.isfinite(values)
    largest = np.max(np.where(finite, values, -np.inf), axis=1, initial=-np.inf)
    return np.where(finite.any(axis=1), largest, np.inf)


def worst_samples(
    rows: StudyColumns | Sequence[Mapping[str, Any]],
    planes: Sequence[str],
    mm: float,
    deg: float,
    most: int = WORST,
) -> list[dict[str, Any]]:
    """The samples farthest from tolerance (true residual / tolerance, failures first; among
    equals, the lower seed first). Ranked on the columns; only these rows are read whole."""
    columns = _columns(rows)
    norms = _norms(columns, planes, mm, deg)
    succeeded = columns.column("success") != 0  # NaN counts as a success, as bool(nan)
    ranked = np.lexsort((np.arange(len(columns)), -norms, succeeded))[:most]
    out = []
    for i, r in zip(ranked, columns.rows(ranked)):
        entry = {
            "seed": int(r["seed"]),
            "success": bool(r.get("success")),
            "cause": r.get("cause"),
            "stop_reason": r.get("stop_reason"),
            "residual_over_tolerance": float(norms[i]),
        }
        entry["drawn"] = {k[len("drawn_") :]: r[k] for k in r if k.startswith("drawn_")}
        out.append(entry)
    return out


def _rate(columns: StudyColumns) -> float | None:
    """Samples per second per worker core, from each sample's own elapsed time (s; the
    workers warm up before their first sample, so none includes it)."""
    elapsed = _finite(columns.column("elapsed_s"))
    return float(len(elapsed) / elapsed.sum()) if len(elapsed) and elapsed.sum() > 0 else None
