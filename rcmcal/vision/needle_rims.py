"""Light rims along a polished needle's silhouette: is its width readable at all?

Polished metal mirrors the bright surround at grazing angles, so a backlit steel needle's dark
core is flanked by light rims a few pixels wide inside its silhouette. The steepest gradient
then lies at the rims' inner edges, not at the silhouette: the width between the steepest points
(:func:`rcmcal.vision.needle_strips.silhouette_width`) reads the core (on 20 px needles: 15 px),
and the depth from it is wrong by tens of millimetres. A matte needle has no rims: its edge is
one blurred step, symmetric about its steepest point: it leaves the background (at 15 % of
its contrast) as far outside that point as it reaches the core (at 85 %) inside it.

:func:`rim_width` measures the asymmetry: the *rim*, pixels per side (about 0 for a blurred
step, negative for a matte cylinder's shading, about the rims' width on polished metal).
:func:`is_specular`: a rim wider than :data:`SPECULAR_RIM_PX` (and half a blur) marks a
specular profile, whose width the single camera cannot read (:mod:`rcmcal.vision.needle_depth`
then reports the depth as unknown, with a stated range).
"""

from __future__ import annotations

import numpy as np

from rcmcal.vision.robust_line import median_1d

#: Fractions of the edge's contrast (background to the darkest level) at which the profile
#: counts as having left the background (the foot) and as having reached the core.
FOOT_LEVEL = 0.15
CORE_LEVEL = 0.85
#: A rim wider than this (px per side), and than :data:`RIM_BLURS` edge blurs, marks a
#: specular profile.
SPECULAR_RIM_PX = 0.75
RIM_BLURS = 0.5
#: Rims are looked for only on needles wider than this many edge blurs (Gaussian sigmas): on
#: narrower, blurrier ones the profile has no core plateau and its shape is the blur's.
MIN_DIAMETER_BLURS = 5.0


def is_specular(rim_px: float, blur_px: float) -> bool:
    """Whether a (median) rim of ``rim_px`` marks a specular profile at edge blur ``blur_px``."""
    return bool(np.isfinite(rim_px) and rim_px > max(SPECULAR_RIM_PX, RIM_BLURS * blur_px))


def _crossings(band: np.ndarray, level: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Per column, the width (rows) between the first crossings of ``level`` from either end
    of the column into the dark needle; nan where there is none."""
    rows = band.shape[0]
    inside = band < level[None, :]
    idx = np.arange(band.shape[1])
    i_top = np.argmax(inside, axis=0)
    i_bot = rows - 1 - np.argmax(inside[::-1], axis=0)
    ok = valid & inside[i_top, idx] & (i_top > 0) & (i_bot < rows - 1)
    i_top, i_bot = np.clip(i_top, 1, rows - 2), np.clip(i_bot, 1, rows - 2)
    a0, a1 = band[i_top - 1, idx], band[i_top, idx]
    s_top = i_top - 1 + (a0 - level) / np.where(a0 == a1, 1e-9, a0 - a1)
    b0, b1 = band[i_bot, idx], band[i_bot + 1, idx]
    s_bot = i_bot + (b0 - level) / np.where(b0 == b1, 1e-9, b0 - b1)
    return np.where(ok, s_bot - s_top, np.nan)


def rim_width(
    gray: np.ndarray,
    top: np.ndarray,
    width: np.ndarray,
    valid: np.ndarray,
    blur: float,
    diameter_px: float,
) -> tuple[float, float]:
    """(The rim, the foot; px per side; nan: not measurable). The foot: how far outside the
    steepest point each edge leaves the background. The rim: how much farther outside the steepest
    point (``diameter_px`` wide) each edge leaves the background (at :data:`FOOT_LEVEL` of its
    contrast) than it reaches the core inside it (at :data:`CORE_LEVEL`).

    A blurred step is symmetric about its steepest point, whatever its blur: the rim is 0.
    Shading darker towards the silhouette (a matte cylinder) makes it negative; a light rim
    inside the silhouette, positive by about the rim's width. ``gray``: the strip (rows across
    the needle), ``top``, ``width``: the half-level edges per column (strip rows), ``valid``:
    their usable columns, ``blur``: their Gaussian sigma (px): a needle narrower than
    :data:`MIN_DIAMETER_BLURS` of it is not checked (nan), nor is a bright needle on a dark
    background.
    """
    import cv2

    nan = (float("nan"), float("nan"))
    if valid.sum() < 5 or not np.isfinite(diameter_px) or diameter_px < MIN_DIAMETER_BLURS * blur:
        return nan
    rows = gray.shape[0]
    nb = max(3, rows // 12)
    band = cv2.blur(
        np.ascontiguousarray(gray, np.float32), (15, 1), borderType=cv2.BORDER_REPLICATE
    )
    bg = 0.5 * (band[:nb].mean(axis=0) + band[-nb:].mean(axis=0))
    lo = int(max(np.floor(np.nanmin(top[valid])), 0))
    hi = int(min(np.ceil(np.nanmax(top[valid] + width[valid])) + 1, rows))
    if hi - lo < 3:
        return nan
    dark = band[lo:hi].min(axis=0)
    if median_1d(bg - dark) <= 0:
        return nan  # a bright needle
    foot = _crossings(band, bg - FOOT_LEVEL * (bg - dark), valid)
    core = _crossings(band, bg - CORE_LEVEL * (bg - dark), valid)
    ok = np.isfinite(foot) & np.isfinite(core)
    if ok.sum() < 5:
        return nan
    rim = median_1d(0.5 * (foot[ok] + core[ok]) - diameter_px)
    return rim, median_1d(0.5 * (foot[ok] - diameter_px))
