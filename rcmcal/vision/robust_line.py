"""Robust statistics of the per-frame measurement: a fast 1-D median, and the robust
orthogonal line fit (Huber M-estimator) the needle's center line is found with. Pixels in,
pixels out."""

from __future__ import annotations

import math

import numpy as np

#: Huber tuning constant (in robust standard deviations): 95 % efficiency on Gaussian noise.
HUBER_K = 1.345


def median_1d(x: np.ndarray) -> float:
    """``np.median`` of a 1-D array by one partition (no NaN check), as a float."""
    n = x.size
    m = n // 2
    if n % 2:
        return float(np.partition(x, m)[m])
    part = np.partition(x, (m - 1, m))
    return 0.5 * (float(part[m - 1]) + float(part[m]))


def huber_line_fit(
    points: np.ndarray, k: float = HUBER_K, iterations: int = 20
) -> tuple[np.ndarray, np.ndarray, float, np.ndarray]:
    """Robust orthogonal line fit (Huber M-estimator by iteratively reweighted PCA).

    Returns ``(centroid, unit direction, rms orthogonal residual of inliers, weights)``. The
    direction's sign is arbitrary. The principal axis of the weighted 2 x 2 scatter matrix
    is taken in closed form (half the angle of ``(sxx - syy, 2 sxy)``).
    """
    p = np.asarray(points, float)
    px, py = np.ascontiguousarray(p[:, 0]), np.ascontiguousarray(p[:, 1])
    w = np.ones(len(p))
    cx, cy, cos, sin = float(px.mean()), float(py.mean()), 1.0, 0.0
    for _ in range(iterations):  # scalars as Python floats: these arrays are short
        sw = float(w.sum())
        cx, cy = float(w @ px) / sw, float(w @ py) / sw
        x, y = px - cx, py - cy
        wx = w * x
        sxx, sxy, syy = float(wx @ x), float(wx @ y), float((w * y) @ y)
        theta = 0.5 * math.atan2(2.0 * sxy, sxx - syy)
        cos, sin = math.cos(theta), math.sin(theta)
        r = np.abs(y * cos - x * sin)
        scale = 1.4826 * median_1d(r) + 1e-9
        new_w = np.minimum(1.0, (k * scale) / np.maximum(r, 1e-12))
        done = float(np.max(np.abs(new_w - w))) < 1e-4
        w = new_w
        if done:
            break
    c, direction = np.array([cx, cy]), np.array([cos, sin])
    r = (py - cy) * cos - (px - cx) * sin
    inl = w >= 1.0
    rms = float(np.sqrt(np.mean(r[inl] ** 2))) if inl.any() else float("nan")
    return c, direction, rms, w
