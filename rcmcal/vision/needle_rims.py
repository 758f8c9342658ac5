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

Rims are not the only sign. In a lab with both cameras' backlights lit, polished metal mirrors
the *other* backlight over the half of the needle that faces it: a light stripe (on the
physically based renders 155-160 of 240, over about 45 % of the width, against a core of 111),
and beside the far edge a light band where it mirrors its own backlight at angles of incidence
over about 50 degrees. Those rims are Fresnel ramps, not plateaus (:func:`rim_width` reads them
as about -5 px), yet they move the steepest points by 0.1 px: 0.8 mm of depth.
:func:`light_stripe` measures the lit part of the interior: the fraction of the silhouette's
width, a blur inside each edge, that lies more than :data:`STRIPE_LEVEL` of the contrast above
its darkest level. A matte needle's interior is its shading, darkest or brightest at the
centre, and at most a narrow highlight: on the project's renderer's looks (0.016-0.064 mm/px,
+-2 mm and in the plane) at most 0.21, on the physically based matte needle 0; on the polished
one 0.41-0.43. More than :data:`STRIPE_FRACTION` marks a specular profile (:func:`is_specular`).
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
#: A light stripe: interior levels more than this fraction of the contrast (background to the
#: darkest interior level) above the darkest level ...
STRIPE_LEVEL = 0.3
#: ... over more than this fraction of the interior marks a specular profile.
STRIPE_FRACTION = 0.3
#: Samples across the needle of the profile :func:`light_stripe` reads.
STRIPE_SAMPLES = 201


def is_specular(rim_px: float, blur_px: float, stripe_frac: float = float("nan")) -> bool:
    """Whether a (median) rim of ``rim_px`` at edge blur ``blur_px``, or a (median) lit part
    ``stripe_frac`` of the interior (:func:`light_stripe`), marks a specular profile."""
    rims = np.isfinite(rim_px) and rim_px > max(SPECULAR_RIM_PX, RIM_BLURS * blur_px)
    return bool(rims or (np.isfinite(stripe_frac) and stripe_frac > STRIPE_FRACTION))


def light_stripe(
    gray: np.ndarray, top: np.ndarray, width: np.ndarray, valid: np.ndarray, blur: float
) -> float:
    """The fraction (0..1) of the needle's interior that is lit: more than
    :data:`STRIPE_LEVEL` of the contrast above the darkest interior level; nan where the
    needle is narrower than :data:`MIN_DIAMETER_BLURS` blurs, or bright on a dark background.

    The strip's columns (smoothed over 15 along the needle) are resampled at the same
    fractions of their half-level width ``width`` about their centre (``top + width / 2``,
    strip rows) and their median profile is read; the interior is that profile without
    ``max(blur, 1)`` px at each edge (``blur``: the edges' Gaussian sigma, px), where the
    background's blur leaks in.
    """
    import cv2

    if valid.sum() < 5:
        return float("nan")
    w = float(median_1d(width[valid]))
    if not np.isfinite(w) or w < MIN_DIAMETER_BLURS * blur:
        return float("nan")
    rows = gray.shape[0]
    nb = max(3, rows // 12)
    band = cv2.blur(
        np.ascontiguousarray(gray, np.float32), (15, 1), borderType=cv2.BORDER_REPLICATE
    )
    cols = np.flatnonzero(valid)
    bg = float(median_1d(0.5 * (band[:nb, cols].mean(axis=0) + band[-nb:, cols].mean(axis=0))))
    inner = 0.5 - max(blur, 1.0) / w
    if inner <= 0.1:
        return float("nan")
    u = np.linspace(-inner, inner, STRIPE_SAMPLES)
    r = (top[cols] + 0.5 * width[cols])[None, :] + u[:, None] * width[cols][None, :]
    r = np.clip(r, 0.0, rows - 1.001)
    i = np.floor(r).astype(int)
    f = (r - i).astype(np.float32)
    at = band[:, cols]
    lo = np.take_along_axis(at, i, axis=0)
    hi = np.take_along_axis(at, i + 1, axis=0)
    profile = np.median(lo + f * (hi - lo), axis=1)
    dark = float(profile.min())
    if bg - dark <= 0:
        return float("nan")  # a bright needle
    return float(np.mean(profile > dark + STRIPE_LEVEL * (bg - dark)))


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
