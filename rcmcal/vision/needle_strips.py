"""Strips resampled along the needle, and the shaft's edges found in them (image pixels).

A strip is the image resampled on a grid aligned with the needle (columns along it, rows
across). Across the shaft, each strip column's two edges are found where the profile crosses
half-way between the local background and the shaft level (sub-pixel, by linear
interpolation); their midpoints are the center points :mod:`rcmcal.vision.observe` fits its
line through. :func:`silhouette_width` reads the silhouette's width between its edges'
steepest points instead, for the depth check (:mod:`rcmcal.vision.needle_depth`).
"""

from __future__ import annotations

import numpy as np

from rcmcal.vision.robust_line import median_1d


def warp_strip(
    image: np.ndarray,
    origin: np.ndarray,
    e_t: np.ndarray,
    e_s: np.ndarray,
    cols: int,
    rows: int,
) -> np.ndarray:
    """Resample ``image`` on the grid ``origin + x * e_t + y * e_s`` (x < cols, y < rows; all
    in pixels)."""
    import cv2

    M = np.array([[e_t[0], e_s[0], origin[0]], [e_t[1], e_s[1], origin[1]]], dtype=np.float64)
    out = cv2.warpAffine(
        image,
        M,
        (int(cols), int(rows)),
        flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
        borderMode=cv2.BORDER_REPLICATE,
    )
    out = out.astype(np.float32, copy=False)
    if out.ndim == 2:
        out = out[:, :, None]
    return out


def gray_of(strip: np.ndarray) -> np.ndarray:
    if strip.shape[2] == 1:
        return strip[:, :, 0]
    return strip[:, :, 0] * 0.114 + strip[:, :, 1] * 0.587 + strip[:, :, 2] * 0.299


def _smooth(x: np.ndarray, n: int) -> np.ndarray:
    import cv2

    n = max(1, min(int(n), x.size))
    if n <= 1:
        return x
    return cv2.blur(
        x.reshape(1, -1).astype(np.float32), (n, 1), borderType=cv2.BORDER_REPLICATE
    ).ravel()


def edge_centers(
    gray: np.ndarray, half: int, r0: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Sub-pixel edge pairs per strip column: (centre offset, width, valid mask) in pixels,
    and the edges' blur (Gaussian sigma, pixels)."""
    rows, cols = gray.shape
    nb = max(3, rows // 12)
    bg_top = _smooth(gray[:nb].mean(axis=0), 15)
    bg_bot = _smooth(gray[-nb:].mean(axis=0), 15)
    core = max(1, int(round(0.35 * r0)))
    level = _smooth(gray[half - core : half + core + 1].mean(axis=0), 15)
    # a bright needle is measured as the dark one of the negated strip; the strip itself is
    # not negated (-g < tau is g > -tau, exactly), only the levels and the picked samples
    flip = median_1d(level) > median_1d(0.5 * (bg_top + bg_bot))
    if flip:
        bg_top, bg_bot, level = -bg_top, -bg_bot, -level
    contrast = 0.5 * (bg_top + bg_bot) - level
    tau_top = 0.5 * (bg_top + level)
    tau_bot = 0.5 * (bg_bot + level)
    idx = np.arange(cols)
    if flip:
        dark_top = gray[: half + 1] > -tau_top[None, :]
        dark_bot = gray[half:][::-1] > -tau_bot[None, :]
    else:
        dark_top = gray[: half + 1] < tau_top[None, :]
        dark_bot = gray[half:][::-1] < tau_bot[None, :]
    sign = np.float32(-1.0 if flip else 1.0)
    i_top = np.argmax(dark_top, axis=0)
    ok_top = dark_top[i_top, idx] & (i_top > 0)
    i_top = np.maximum(i_top, 1)
    g1, g0 = sign * gray[i_top - 1, idx], sign * gray[i_top, idx]
    s_top = (i_top - 1) + (g1 - tau_top) / np.where(g1 - g0 == 0, 1e-9, g1 - g0)
    j = np.argmax(dark_bot, axis=0)
    i_bot = rows - 1 - j
    ok_bot = dark_bot[j, idx] & (i_bot < rows - 1)
    i_bot = np.minimum(i_bot, rows - 2)
    h0, h1 = sign * gray[i_bot, idx], sign * gray[i_bot + 1, idx]
    s_bot = i_bot + (tau_bot - h0) / np.where(h1 - h0 == 0, 1e-9, h1 - h0)
    width = s_bot - s_top
    center = 0.5 * (s_top + s_bot) - half
    noise = 1.4826 * median_1d(np.abs(np.diff(gray[:nb], axis=1)).ravel()) / np.sqrt(2) + 1e-6
    valid = ok_top & ok_bot & (contrast > 4 * noise) & (width > 0.5)
    if valid.sum() >= 5:
        med = median_1d(width[valid])
        valid &= np.abs(width - med) < 0.25 * med + 1.0
    # edge blur: a Gaussian-blurred step of height C has the peak slope C / (sigma sqrt(2 pi))
    slope = 0.5 * (np.abs(g1 - g0) + np.abs(h1 - h0))
    with np.errstate(divide="ignore", invalid="ignore"):
        sig = (0.5 * (bg_top + bg_bot) - level) / (np.sqrt(2 * np.pi) * slope)
    sig = sig[valid & np.isfinite(sig)]
    blur = median_1d(sig) if sig.size else 1.0
    return center, width, valid, blur


#: Below this edge blur (Gaussian sigma, px) the gradient peak is undersampled: its parabola's
#: vertex depends on the edge's sub-pixel phase, so the gradient's centroid is taken instead.
SHARP_BLUR_PX = 0.7


def _gradient_peaks(grad: np.ndarray, guess: np.ndarray, blur: float) -> np.ndarray:
    """Per column, the sub-pixel row of the largest ``grad`` (samples at rows ``i + 0.5``)
    within 3 rows of the span of ``guess``: the vertex of a parabola through the peak and its neighbours
    or, for edges sharper than :data:`SHARP_BLUR_PX`, the centroid of the positive gradient
    within ``1.5 * blur + 1`` rows of the peak."""
    rows, cols = grad.shape
    reach = int(np.ceil(1.5 * blur + 1)) if blur < SHARP_BLUR_PX else 1
    lo, hi = reach + 3, rows - reach - 4
    if hi < lo:
        return np.full(cols, np.nan)
    # one window of rows for all columns: the edge moves by less than a row along the strip
    i0 = np.clip(np.round(guess - 0.5).astype(int), lo, hi)
    first, last = max(int(i0.min()) - 3, reach), min(int(i0.max()) + 3, rows - reach - 1)
    peak = first + np.argmax(grad[first : last + 1], axis=0)

    def at(k: int) -> np.ndarray:
        return np.take_along_axis(grad, (peak + k)[None, :], axis=0)[0]

    if reach == 1:
        y0, y1, y2 = at(-1), at(0), at(1)
        den = y0 - 2.0 * y1 + y2
        off = 0.5 * (y0 - y2) / np.where(den < 0, den, -1.0)
        return np.where(den < 0, peak + 0.5 + off, np.nan)
    ks = np.arange(-reach, reach + 1)
    vals = np.maximum(np.stack([at(int(k)) for k in ks]), 0.0)
    total = vals.sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return peak + 0.5 + (ks[:, None] * vals).sum(axis=0) / total


def silhouette_width(
    gray: np.ndarray, top: np.ndarray, width: np.ndarray, valid: np.ndarray, blur: float
) -> float:
    """The needle's width (px) between its edges' steepest points, median over the columns.

    The half-level edges of :func:`edge_centers` sit where the profile crosses half-way to the
    needle's core level; shading and a specular stripe make the core brighter than the
    silhouette just inside its edge, which moves both edges outwards (on the renderer's 40 px
    needles: +0.5 px, 1.9 mm of depth). A blurred step is steepest at the step itself,
    whatever its levels, so the steepest point of each edge (the columns smoothed along the
    needle first, against noise) reads the silhouette; what biases it is only the needle's
    shading gradient within a blur width of its edge (``DIAMETER_BIAS_PX`` in
    :mod:`rcmcal.vision.needle_depth`). ``top``, ``width``: the half-level edges (strip rows),
    ``blur``: their Gaussian sigma (px).
    """
    if valid.sum() < 5:
        return float("nan")
    rows = gray.shape[0]
    nb = max(3, rows // 12)
    dark = float(gray[rows // 2].mean()) < 0.5 * float(gray[:nb].mean() + gray[-nb:].mean())
    # the top edge falls into a dark needle, the bottom one rises out of it
    e_top = _edge_band_peaks(gray, top, valid, blur, -1.0 if dark else 1.0)
    e_bot = _edge_band_peaks(gray, top + width, valid, blur, 1.0 if dark else -1.0)
    w = (e_bot - e_top)[valid]
    w = w[np.isfinite(w)]
    return median_1d(w) if w.size >= 5 else float("nan")


def _edge_band_peaks(
    gray: np.ndarray, guess: np.ndarray, valid: np.ndarray, blur: float, sign: float
) -> np.ndarray:
    """:func:`_gradient_peaks` of ``sign`` times the row gradient, computed only in the band of
    rows around one edge (``guess``: its rows per column), columns smoothed along the needle
    (15 columns) against noise."""
    import cv2

    reach = int(np.ceil(1.5 * blur + 1)) + 5
    lo = max(int(np.floor(guess[valid].min())) - reach, 0)
    hi = min(int(np.ceil(guess[valid].max())) + reach + 1, gray.shape[0])
    band = cv2.blur(
        np.ascontiguousarray(gray[lo:hi], dtype=np.float32),
        (15, 1),
        borderType=cv2.BORDER_REPLICATE,
    )
    grad = np.diff(band, axis=0)
    grad *= np.float32(sign)
    guess = np.clip(np.nan_to_num(guess - lo), 0, hi - lo - 1)
    return lo + _gradient_peaks(grad, guess, blur)
