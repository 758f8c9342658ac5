"""Control charts of a robot's history (numpy only): per plane, the RCM error and the deviation
of each ``calibrate`` and ``verify`` run, oldest first.

- **Individuals chart** (Shewhart's X chart for one value per run): centre line the mean,
  limits mean ± 3 σ̂ with σ̂ = (mean moving range) / d2, d2 = 1.128 for ranges of two; from
  the robot's own history, so it needs :data:`MIN_RUNS_FOR_LIMITS` runs.
- **EWMA** (exponentially weighted moving average) with weight :data:`EWMA_LAMBDA`, started at
  the first value: a slow drift shows before single runs leave the limits.
- **Trend**: a straight line through the last :data:`TREND_RUNS` runs; when it reaches the
  tolerance within :data:`WARN_WITHIN_RUNS` more runs, a warning says in how many.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

#: d2 of the moving range of two consecutive values (ASTM E2587).
D2 = 1.128
EWMA_LAMBDA = 0.2
MIN_RUNS_FOR_LIMITS = 3
MIN_RUNS_FOR_TREND = 3
TREND_RUNS = 10
#: A warning when the trend leaves the tolerance within this many further runs.
WARN_WITHIN_RUNS = 5
#: The two charted quantities: (result key, uncertainty key, tolerance key, unit, words).
QUANTITIES = (
    ("position_error_mm", "position_mm", "position_mm", "mm", "RCM error"),
    ("deviation_deg", "deviation_deg", "deviation_deg", "deg", "deviation"),
)
#: The runs whose results are charted.
CHARTED_KINDS = ("calibrate", "verify")


@dataclass(frozen=True)
class Series:
    """One quantity of one plane over a robot's runs, oldest first (mm or degrees)."""

    plane: str
    quantity: str  #: ``position_error_mm`` or ``deviation_deg``
    unit: str
    words: str
    run_ids: tuple[int, ...]
    utc: tuple[str, ...]
    kinds: tuple[str, ...]
    values: np.ndarray
    errors: np.ndarray  #: the error bars (NaN where a run has none)
    error_kind: str | None  #: ``expanded``, ``bootstrap_sigma`` or ``mixed``
    tolerance: float | None

    @property
    def limits(self) -> tuple[float, float, float] | None:
        """(lower limit, centre, upper limit) of the individuals chart, or None (too few)."""
        return individuals_limits(self.values)

    @property
    def ewma(self) -> np.ndarray:
        return ewma(self.values)

    @property
    def runs_to_tolerance(self) -> float | None:
        return runs_to_tolerance(self.values, self.tolerance)

    def warning(self) -> str | None:
        """The drift warning of this series, or None."""
        runs = self.runs_to_tolerance
        if runs is None or runs > WARN_WITHIN_RUNS:
            return None
        trend = f"plane {self.plane}: the {self.words} trend (last "
        trend += f"{min(len(self.values), TREND_RUNS)} runs)"
        tolerance = f"the tolerance of ±{self.tolerance:g} {self.unit}"
        if runs == 0:
            return f"{trend} is already beyond {tolerance}"
        count = math.ceil(runs)
        return f"{trend} leaves {tolerance} within {count} run{'s' if count != 1 else ''}"


def individuals_limits(values: np.ndarray) -> tuple[float, float, float] | None:
    """(centre − 3 σ̂, centre, centre + 3 σ̂) of an individuals chart; None below
    :data:`MIN_RUNS_FOR_LIMITS` values."""
    x = np.asarray(values, dtype=float)
    x = x[np.isfinite(x)]
    if len(x) < MIN_RUNS_FOR_LIMITS:
        return None
    centre = float(x.mean())
    sigma = float(np.abs(np.diff(x)).mean()) / D2
    return centre - 3 * sigma, centre, centre + 3 * sigma


def ewma(values: np.ndarray, weight: float = EWMA_LAMBDA) -> np.ndarray:
    """z_i = w x_i + (1 − w) z_{i−1}, z_0 = x_0."""
    x = np.asarray(values, dtype=float)
    out = np.empty_like(x)
    for i, value in enumerate(x):
        out[i] = value if i == 0 else weight * value + (1 - weight) * out[i - 1]
    return out


def runs_to_tolerance(values: np.ndarray, tolerance: float | None) -> float | None:
    """In how many further runs the least-squares line through the last :data:`TREND_RUNS`
    values reaches ±``tolerance``; 0 when its last point is already beyond; None when it
    moves away from both limits, or too few runs."""
    x = np.asarray(values, dtype=float)[-TREND_RUNS:]
    if tolerance is None or len(x) < MIN_RUNS_FOR_TREND or not np.all(np.isfinite(x)):
        return None
    n = np.arange(len(x), dtype=float)
    slope, intercept = np.polyfit(n, x, 1)
    now = intercept + slope * n[-1]
    if abs(now) >= tolerance:
        return 0.0
    if abs(slope) < 1e-12:
        return None
    limit = tolerance if slope > 0 else -tolerance
    return float((limit - now) / slope)


def robot_series(runs: Sequence[Mapping[str, Any]]) -> list[Series]:
    """Every plane's two series of one robot's ``runs`` (any order; charted oldest first)."""
    charted = [r for r in runs if r["kind"] in CHARTED_KINDS]
    charted.sort(key=lambda r: (r["utc"], r["id"]))
    planes = list(dict.fromkeys(p for r in charted for p, v in r["results"].items() if _rcm(v)))
    found = []
    for plane in planes:
        rows = [r for r in charted if _rcm(r["results"].get(plane))]
        for key, ukey, tkey, unit, words in QUANTITIES:
            results = [r["results"][plane] for r in rows]
            kinds = {(res.get("uncertainty") or {}).get("kind") for res in results} - {None}
            tolerances = [(res.get("tolerance") or {}).get(tkey) for res in results]
            found.append(
                Series(
                    plane,
                    key,
                    unit,
                    words,
                    tuple(r["id"] for r in rows),
                    tuple(r["utc"] for r in rows),
                    tuple(r["kind"] for r in rows),
                    np.array([_number(res.get(key)) for res in results]),
                    np.array(
                        [_number((res.get("uncertainty") or {}).get(ukey)) for res in results]
                    ),
                    kinds.pop() if len(kinds) == 1 else ("mixed" if kinds else None),
                    next((t for t in reversed(tolerances) if t is not None), None),
                )
            )
    return found


def _rcm(result: Any) -> bool:
    return isinstance(result, Mapping) and result.get("position_error_mm") is not None


def _number(value: Any) -> float:
    return float(value) if isinstance(value, int | float) else math.nan
