"""Fitting the fast model's constants from rendered frames (``rcmcal study-fit-model``).

For each seeded assembly, the nominal first maneuver of each plane is rendered with the given
camera, segmented and estimated (the full image pipeline), and compared with the estimator on
the exact geometry. Per plane: bias = mean of measured minus true, sigma = its standard
deviation (ddof 1). Units: mm and degrees.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from rcmcal.errors import RcmcalError
from rcmcal.study.fast_model import FastModel, PlaneNoise, mean_noise


def fit_fast_model(
    residuals: Sequence[Mapping[str, Any]], camera: Mapping[str, float], fit: Mapping[str, Any]
) -> FastModel:
    """The fast model of ``residuals`` (rows of :func:`rcmcal.study.runner.render_residuals`)."""
    planes: dict[str, PlaneNoise] = {}
    for plane in sorted({str(r["plane"]) for r in residuals}):
        pos = np.array([r["position_mm"] for r in residuals if r["plane"] == plane], float)
        dev = np.array([r["deviation_deg"] for r in residuals if r["plane"] == plane], float)
        if len(pos) < 2:
            raise RcmcalError(
                f"plane {plane}: fewer than 2 rendered maneuvers measured; more samples"
            )
        planes[plane] = PlaneNoise(
            float(pos.mean()), float(pos.std(ddof=1)), float(dev.mean()), float(dev.std(ddof=1))
        )
    if not planes:
        raise RcmcalError("no rendered maneuver could be measured; check the camera settings")
    counts = {p: sum(1 for r in residuals if r["plane"] == p) for p in planes}
    return FastModel(
        dict(camera), planes, mean_noise(list(planes.values())), {**fit, "maneuvers": counts}
    )
