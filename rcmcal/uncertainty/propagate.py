"""Propagating input uncertainties to the RCM (linearised, GUM clause 5).

:func:`linearised` differentiates any function of named inputs by central differences, each
input stepped by its own sigma: the output's change is that input's contribution. The camera
intrinsics go through the plane mapping this way (:mod:`rcmcal.vision.measurement_budget`).

:func:`scale_mm`: a relative error ``r`` of every length in the plane (a pixel size, the
needle off the calibrated plane) moves the RCM's distance from the tip by ``r`` times the
shoulder-to-RCM distance (the needle length is known; what is measured is the distance from
the shoulder) and leaves every angle, hence the deviation, unchanged.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping

import numpy as np


def linearised(
    f: Callable[[Mapping[str, float]], np.ndarray],
    sigmas: Mapping[str, float],
) -> dict[str, np.ndarray]:
    """Each input's contribution ``|df/dx_i| sigma_i`` to the outputs of ``f``.

    ``f(deltas)`` returns the outputs (a vector) with the named inputs changed by ``deltas``
    (inputs not named: unchanged). Central differences with a step of one sigma: exact for
    an ``f`` that is linear over +-1 sigma, which the RCM is for sigmas of a few 0.1 %.
    Inputs with a zero sigma contribute zeros.
    """
    base = np.asarray(f({}), float)
    out: dict[str, np.ndarray] = {}
    for name, sigma in sigmas.items():
        if not math.isfinite(sigma) or sigma <= 0:
            out[name] = np.zeros_like(base)
            continue
        plus = np.asarray(f({name: sigma}), float)
        minus = np.asarray(f({name: -sigma}), float)
        out[name] = np.abs(plus - minus) / 2.0
    return out


def root_sum_square(contributions: Mapping[str, np.ndarray]) -> np.ndarray:
    """The combined contribution of independent inputs."""
    if not contributions:
        return np.zeros(0)
    stacked = np.array(list(contributions.values()), float)
    return np.sqrt(np.sum(stacked**2, axis=0))


def scale_mm(shoulder_to_rcm_mm: float, relative_sigma: float) -> float:
    """The RCM-to-tip uncertainty (mm) of a relative length-scale uncertainty."""
    return abs(float(shoulder_to_rcm_mm)) * abs(float(relative_sigma))


def rectangular(bound: float) -> float:
    """The standard uncertainty of a quantity known only to lie within +-``bound``."""
    return abs(float(bound)) / math.sqrt(3.0)


def spread(values: list[float]) -> float:
    """The sample standard deviation of repeated readings (0 for fewer than two)."""
    if len(values) < 2:
        return 0.0
    return float(np.std(np.asarray(values, float), ddof=1))
