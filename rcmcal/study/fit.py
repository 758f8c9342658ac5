"""Fitting the fast model's constants from rendered frames (``rcmcal study-fit-model``).

For each seeded assembly a whole calibration runs on rendered frames with the given camera
(the full image pipeline); each maneuver's measurement is compared with the estimator on the
exact geometry of the same maneuver. Per plane and quantity, the error (measured minus exact)
is regressed on the exact value (least squares: bias + gain * exact), and its residual gets a
one-way random-effects fit over the calibrations: sigma = the pooled standard deviation within
a calibration, sample_sigma = the standard deviation of the per-calibration means less the
within part (method of moments, >= 0). Units: mm and degrees.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from rcmcal.errors import RcmcalError
from rcmcal.study.fast_model import FastModel, PlaneNoise, mean_noise


def _line(x: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """Least-squares (intercept, slope) of y on x; slope 0 when x does not vary."""
    if np.ptp(x) < 1e-12:
        return float(y.mean()), 0.0
    slope, intercept = np.polyfit(x, y, 1)
    return float(intercept), float(slope)


def random_effects(groups: Sequence[np.ndarray]) -> tuple[float, float, float]:
    """(mean, within sigma, between sigma) of grouped values (method of moments)."""
    values = np.concatenate(groups)
    within = [g - g.mean() for g in groups if len(g) > 1]
    dof = sum(len(g) - 1 for g in groups if len(g) > 1)
    s2_within = float(sum((w**2).sum() for w in within) / dof) if dof else 0.0
    means = np.array([g.mean() for g in groups])
    sizes = np.array([len(g) for g in groups], float)
    s2_means = float(means.var(ddof=1)) if len(means) > 1 else 0.0
    s2_between = max(0.0, s2_means - s2_within * float(np.mean(1.0 / sizes)))
    return float(values.mean()), s2_within**0.5, s2_between**0.5


def fit_fast_model(
    residuals: Sequence[Mapping[str, Any]],
    camera: Mapping[str, float],
    fit: Mapping[str, Any],
    rcm_distance_mm: float = 20.0,
) -> FastModel:
    """The fast model of ``residuals`` (rows of :func:`rcmcal.study.runner.render_residuals`;
    rows without a ``seed`` count as one calibration each)."""
    planes: dict[str, PlaneNoise] = {}
    for plane in sorted({str(r["plane"]) for r in residuals}):
        mine = [r for r in residuals if r["plane"] == plane]
        if len(mine) < 2:
            raise RcmcalError(
                f"plane {plane}: fewer than 2 rendered maneuvers measured; more samples"
            )
        keys = [r.get("seed", i) for i, r in enumerate(mine)]
        fitted = {}
        for quantity in ("position_mm", "deviation_deg"):
            error = np.array([r[quantity] for r in mine], float)
            exact = np.array([r.get(f"exact_{quantity}", 0.0) for r in mine], float)
            bias, gain = _line(exact, error)
            rest = error - bias - gain * exact
            groups = [
                np.array([v for v, k in zip(rest, keys) if k == key], float)
                for key in dict.fromkeys(keys)
            ]
            _, within, between = random_effects(groups)
            fitted[quantity] = (gain, bias, within, between)
        (pg, pb, pw, ps), (dg, db, dw, ds) = fitted["position_mm"], fitted["deviation_deg"]
        planes[plane] = PlaneNoise(pg, dg, pb, pw, ps, db, dw, ds)
    if not planes:
        raise RcmcalError("no rendered maneuver could be measured; check the camera settings")
    counts = {p: sum(1 for r in residuals if r["plane"] == p) for p in planes}
    return FastModel(
        dict(camera), planes, mean_noise(list(planes.values())), {**fit, "maneuvers": counts}
    )


def write_residuals(path: Path, rows: Sequence[Mapping[str, Any]]) -> None:
    """The measured-minus-exact rows a fit used, for the record (CSV; mm, deg)."""
    from rcmcal.files import atomic_write_text

    if not rows:
        return
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=list(rows[0]), lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    atomic_write_text(path, buffer.getvalue())


def read_residuals(path: Path) -> list[dict[str, Any]]:
    """Rows written by :func:`write_residuals`. Raises RcmcalError."""
    from rcmcal.files import open_text_file
    from rcmcal.study.store import parse_value

    with open_text_file(path, "residuals file", RcmcalError) as handle:
        rows = [
            {k: parse_value(v) for k, v in row.items()}
            for row in csv.DictReader(handle)
            if None not in row and None not in row.values()  # a torn or ragged row
        ]
    if not rows or not {"plane", "position_mm", "deviation_deg"} <= set(rows[0]):
        raise RcmcalError(f"{path}: expected the residuals CSV of `rcmcal study-fit-model`")
    for row in rows:
        row["plane"] = str(row["plane"])
    return rows
