"""Per-frame observation: the needle's center line, its shoulder point, which end is the tip.

The segmentation (any backend) only locates the needle and the hub coarsely. The measurement
is made at full resolution in the image, in strips resampled along the needle:

1. Center line. Across the needle, each strip column is a profile through the shaft; its two
   edges are found where the profile crosses half-way between the local background and the
   shaft level (linear interpolation between samples: sub-pixel). Their midpoints are center
   points; symmetric effects (blur, the threshold level, shading) cancel in the midpoint. A
   robust (Huber, IRLS) ORTHOGONAL line fit through the center points gives the center line:
   total least squares, so any orientation works (no y-on-x regression).
2. Shoulder point. Beside the shaft, each strip row crosses the hub's front face; the face
   edge is where the colour changes half-way from the background to the hub (projection on the
   background-to-hub colour difference, so a hub that differs only in colour works as well as
   one that differs in brightness). A line through these face points, intersected with the
   center line, is the shoulder point.
3. Tip. The end of the shaft away from the hub.

With a camera model, the measured points (center points, face points, tip) are undistorted
before the lines are fitted: the observation is in ideal pixels, and
:mod:`rcmcal.vision.evaluate` maps it into the plane. Frames that cannot be measured are
rejected with a reason; nothing is guessed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from rcmcal.vision.segment import Segmentation

if TYPE_CHECKING:
    from rcmcal.vision.camera import Camera
    from rcmcal.vision.camera_model import CameraModel

# rejection reasons (stable texts: they are counted and shown to users)
REASON_NO_NEEDLE = "no needle found"
REASON_BORDER = "needle cut by the image border"
REASON_NO_HUB = "no hub (shoulder) found"
REASON_HUB_DETACHED = "hub not at an end of the needle"
REASON_NO_EDGES = "needle edges not measurable"
REASON_NO_FACE = "shoulder face not measurable"

#: Huber tuning constant (in robust standard deviations): 95 % efficiency on Gaussian noise.
HUBER_K = 1.345


@dataclass(frozen=True)
class FrameObservation:
    """One frame's measurement, image pixel coordinates (undistorted when a camera is given).

    Attributes:
        ok: the frame gave a measurement.
        reason: why not, when ``ok`` is false.
        shoulder_px: (u, v) shoulder point.
        direction_px: unit needle direction hub -> tip, image axes (u right, v down).
        tip_px: approximate tip position (end of the shaft on the center line).
        width_px: measured needle width (edges at the half level: biased by blur and shading).
        diameter_px: the silhouette's width between its edges' steepest points
            (:func:`silhouette_width`), for the depth check.
        line_rms_px: RMS orthogonal residual of the center points about the fitted line.
        points: center points used in the line fit.
        face_points: face-edge points used for the shoulder.
        face_px: (N, 2) those face-edge points (for the thick-part model).
        axis_px: a point of the center line (with ``direction_px``, the line).
    """

    ok: bool
    reason: str | None = None
    shoulder_px: np.ndarray | None = None
    direction_px: np.ndarray | None = None
    tip_px: np.ndarray | None = None
    width_px: float = float("nan")
    diameter_px: float = float("nan")
    line_rms_px: float = float("nan")
    points: int = 0
    face_points: int = 0
    face_px: np.ndarray | None = None
    axis_px: np.ndarray | None = None


def _reject(reason: str) -> FrameObservation:
    return FrameObservation(ok=False, reason=reason)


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


def _warp_strip(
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


def _gray(strip: np.ndarray) -> np.ndarray:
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


def _edge_centers(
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

    The half-level edges of :func:`_edge_centers` sit where the profile crosses half-way to the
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


class _Rejected(Exception):
    """Internal: the frame cannot be measured, for ``reason``."""

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


@dataclass(frozen=True)
class _Coarse:
    """The segmentation's coarse needle: axis, ends and scale, image pixels."""

    e_t: np.ndarray  # unit axis hub -> tip
    shoulder0: np.ndarray
    tip0: np.ndarray
    width0: float  # coarse needle width
    k: float  # image pixels per mask pixel
    hub: np.ndarray  # hub pixel centres (N, 2)


@dataclass(frozen=True)
class _Line:
    """The sub-pixel center line: center points, the realigned axis, widths, edge blur."""

    points: np.ndarray
    p_line: np.ndarray
    e_line: np.ndarray
    widths: np.ndarray
    blur: float
    diameter: float  # silhouette width for the depth check (:func:`silhouette_width`)
    rms: float  # of the fit through ``points`` that gave ``p_line``, ``e_line``


def _as_image(image: np.ndarray) -> np.ndarray:
    img = np.asarray(image)
    if img.ndim == 3 and img.shape[2] == 4:
        img = img[:, :, :3]
    if img.dtype not in (np.uint8, np.uint16, np.float32):
        img = img.astype(np.float32)
    return img


def _coarse_needle(seg: Segmentation, W: int, H: int) -> _Coarse:
    """Axis, hub end and tip end of the needle from the masks (section 0: locate)."""
    if seg.reason:
        raise _Rejected(seg.reason)
    k = float(seg.scale)
    rc = np.argwhere(seg.needle_mask)
    if len(rc) < 8:
        raise _Rejected(REASON_NO_NEEDLE)
    mh, mw = seg.needle_mask.shape
    pts = seg.to_image(rc)
    c = pts.mean(axis=0)
    x = pts - c
    _, evecs = np.linalg.eigh(x.T @ x / len(x))
    e = evecs[:, 1]
    t = x @ e
    t_min, t_max = float(t.min()) - 0.5 * k, float(t.max()) + 0.5 * k
    length = t_max - t_min
    width0 = len(rc) * k * k / max(length, 1e-9)
    if length < 6 * width0 or length < 20:
        raise _Rejected(REASON_NO_NEEDLE + " (no elongated object)")
    hub_rc = np.argwhere(seg.shoulder_mask)
    if len(hub_rc) < 4:
        raise _Rejected(REASON_NO_HUB)
    hub = seg.to_image(hub_rc)
    if median_1d((hub - c) @ e) < 0:
        e_t, shoulder0, tip0 = e, c + t_min * e, c + t_max * e
    else:
        e_t, shoulder0, tip0 = -e, c + t_max * e, c + t_min * e
    dh = hub - shoulder0[None, :]
    gap = float(np.sqrt(np.min(dh[:, 0] ** 2 + dh[:, 1] ** 2)))
    if gap > max(3 * width0, 6 * k):
        raise _Rejected(REASON_HUB_DETACHED)
    border = k + 1.0
    touches = (
        rc[:, 0].min() == 0
        or rc[:, 1].min() == 0
        or rc[:, 0].max() == mh - 1
        or rc[:, 1].max() == mw - 1
    )
    if touches or not (border <= tip0[0] <= W - 1 - border and border <= tip0[1] <= H - 1 - border):
        raise _Rejected(REASON_BORDER)
    return _Coarse(e_t, shoulder0, tip0, width0, k, hub)


def _center_line(img: np.ndarray, co: _Coarse, r0: float) -> _Line:
    """Section 1: sub-pixel edge pairs at full resolution, strip realigned up to twice."""
    half = int(np.ceil(1.6 * r0 + 12))
    start = 1.2 * r0 + 2 * co.k + 6  # clear of the hub face
    stop = 1.2 * r0 + 2 * co.k + 6  # clear of the bevelled tip
    e_line, p_line = co.e_t, co.shoulder0
    line = None
    for _ in range(2):
        e_s = np.array([-e_line[1], e_line[0]])
        t0 = float((co.shoulder0 - p_line) @ e_line) + start
        t1 = float((co.tip0 - p_line) @ e_line) - stop
        cols = int(t1 - t0)
        if cols < 10:
            raise _Rejected(REASON_NO_EDGES)
        origin = p_line + t0 * e_line - half * e_s
        strip = _warp_strip(img, origin, e_line, e_s, cols, 2 * half + 1)
        gray = _gray(strip)
        center, width, valid, blur = _edge_centers(gray, half, r0)
        if valid.sum() < max(10, 0.3 * cols):
            raise _Rejected(REASON_NO_EDGES)
        xs = np.flatnonzero(valid).astype(float)
        raw = (origin + half * e_s)[None, :] + xs[:, None] * e_line[None, :]
        raw = raw + center[valid][:, None] * e_s[None, :]
        cen, dirn, rms, _ = huber_line_fit(raw)
        if dirn @ e_line < 0:
            dirn = -dirn
        # realign the strip when the coarse axis was off by more than a pixel at its ends
        off = np.abs((raw[[0, -1]] - cen) @ np.array([-e_line[1], e_line[0]]))
        drift = float(np.max(np.abs((raw[[0, -1]] - cen) @ np.array([-dirn[1], dirn[0]]) - off)))
        moved = float(np.abs((cen - p_line) @ e_s))
        line = _Line(raw, cen, dirn, width[valid], blur, float("nan"), rms)
        edges = (gray, half + center - 0.5 * width, width, valid, blur)
        p_line, e_line = cen, dirn
        if drift < 1.0 and moved < 1.0:
            break
    assert line is not None
    return replace(line, diameter=silhouette_width(*edges))  # of the final strip only


def _tip_point(img: np.ndarray, line: _Line, co: _Coarse, r0: float) -> np.ndarray:
    """Section 2: the end of the shaft along the center line (image pixels)."""
    H, W = img.shape[:2]
    p_line, e_line = line.p_line, line.e_line
    e_s = np.array([-e_line[1], e_line[0]])
    t_tip0 = float((co.tip0 - p_line) @ e_line)
    ext = 2 * r0 + 3 * co.k + 10
    ta = t_tip0 - ext
    tip_strip = _gray(
        _warp_strip(img, p_line + ta * e_line - 2 * e_s, e_line, e_s, int(2 * ext), 5)
    )
    prof = tip_strip.mean(axis=0)
    bg_level = prof[-3:].mean()
    sh_level = prof[:3].mean()
    half_level = 0.5 * (bg_level + sh_level)
    dark = (prof - half_level) * np.sign(bg_level - sh_level) < 0
    last = np.flatnonzero(dark)
    t_tip = ta + (float(last.max()) if last.size else ext)
    tip_px = p_line + t_tip * e_line
    margin = 2.0
    inside = margin <= tip_px[0] <= W - 1 - margin and margin <= tip_px[1] <= H - 1 - margin
    if not inside or (last.size and last.max() >= prof.size - 2):
        raise _Rejected(REASON_BORDER)
    return tip_px


@dataclass(frozen=True)
class _FaceStrip:
    """The strip across the hub face: samples, its frame, the first-pass crossings."""

    strip: np.ndarray  # (rows, cols, C)
    origin: np.ndarray
    rows_half: int
    rows: np.ndarray  # strip rows with a crossing
    t: np.ndarray  # crossing column per row (sub-pixel)


def _face_crossings(img: np.ndarray, line: _Line, co: _Coarse, r0: float) -> _FaceStrip:
    """Section 3a: per strip row beside the shaft, where the colour turns hub -> background."""
    p_line, e_line, k, blur = line.p_line, line.e_line, co.k, line.blur
    e_s = np.array([-e_line[1], e_line[0]])
    r_fine = 0.5 * median_1d(line.widths)
    hub_s = np.abs((co.hub - p_line) @ e_s)
    near = np.abs((co.hub - co.shoulder0) @ e_line) < 4 * r0 + 4 * k
    r_hub = float(np.max(hub_s[near])) if near.any() else float(np.max(hub_s))
    rows_half = int(np.ceil(min(r_hub + 2 * k + 6, 12 * r0 + 20)))
    reach = 2 * r0 + 4 * k + 20
    t_sh0 = float((co.shoulder0 - p_line) @ e_line)
    f_origin = p_line + (t_sh0 - reach) * e_line - rows_half * e_s
    fcols = int(2 * reach) + 1
    fstrip = _warp_strip(img, f_origin, e_line, e_s, fcols, 2 * rows_half + 1)
    gap_cols = int(np.ceil(2 * k + 10))
    back = fstrip[:, : max(int(reach) - gap_cols, 3)]
    front = fstrip[:, min(int(reach) + gap_cols, fcols - 3) :]
    bg_row = front.mean(axis=1)  # (rows, C)
    hub_row = back[:, -max(8, int(r0)) :].mean(axis=1)
    v = hub_row - bg_row
    v2 = np.sum(v * v, axis=1)
    lum = np.maximum(np.abs(bg_row.mean(axis=1)), 1e-6)
    noise = 1.2533 * np.abs(np.diff(front, axis=1)).mean(axis=(1, 2)) / np.sqrt(2) + 1e-6
    s_rows = np.arange(2 * rows_half + 1) - rows_half
    clear = np.abs(s_rows) > r_fine + 2.5 * max(blur, 0.5) + 2.0  # clear of the shaft
    distinct = np.sqrt(v2) > np.maximum(6 * noise, 0.03 * lum)
    rows_ok = np.flatnonzero(clear & distinct)
    if rows_ok.size < 3:
        raise _Rejected(REASON_NO_FACE)
    fs = fstrip[rows_ok] - bg_row[rows_ok][:, None, :]
    proj = np.einsum("rtc,rc->rt", fs, v[rows_ok]) / v2[rows_ok][:, None]  # 0 bg, 1 hub
    # scanning from the front (tip side) backwards: first column at the hub level
    rev = (proj >= 0.5)[:, ::-1]
    j = np.argmax(rev, axis=1)
    found = rev[np.arange(len(j)), j] & (j > 0)
    ci = np.clip(fcols - 1 - j, 0, fcols - 2)  # first hub column from the front; then bg
    pa = proj[np.arange(len(ci)), ci]
    pb = proj[np.arange(len(ci)), ci + 1]
    t_face = ci + (pa - 0.5) / np.where(pa - pb == 0, 1e-9, pa - pb)
    found &= (ci > 2) & (ci < fcols - 3)
    if found.sum() < 3:
        raise _Rejected(REASON_NO_FACE)
    return _FaceStrip(fstrip, f_origin, rows_half, rows_ok[found], t_face[found])


def _face_rows(rows_f: np.ndarray, tf: np.ndarray, rows_half: int, blur: float) -> np.ndarray:
    """Section 3b: indices of the face rows, grown outwards from the shaft on each side.

    Rows are added while the crossing stays level with the rows before; growth stops at the
    hub's corner, where the crossing runs back along its side.
    """
    tol = 0.5 + 0.3 * max(blur, 0.0)
    keep: list[int] = []
    for sign in (1, -1):
        side = np.flatnonzero(np.sign(rows_f - rows_half) == sign)
        side = side[np.argsort(np.abs(rows_f[side] - rows_half))]
        acc: list[int] = []
        total = 0.0
        for i in side:
            if acc and abs(int(rows_f[i]) - int(rows_f[acc[-1]])) != 1:
                break
            if acc and abs(tf[i] - total / len(acc)) > tol:
                break
            acc.append(int(i))
            total += float(tf[i])
        if len(acc) >= 3:
            acc = acc[:-1]  # the last row may already touch the corner
        keep.extend(acc)
    if len(keep) < 2:
        raise _Rejected(REASON_NO_FACE)
    return np.array(sorted(keep))


def _refine_crossings(
    fstrip: np.ndarray, rows_f: np.ndarray, tf: np.ndarray, blur: float
) -> tuple[np.ndarray, np.ndarray]:
    """Section 3c: each row's crossing again, levels taken right beside the first estimate.

    A hub whose look changes behind its face (taper, thickness) then does not bias the
    crossing. Rows whose crossing belongs to something else are dropped (median test).
    """
    fcols = fstrip.shape[1]
    off = 2.5 * max(blur, 0.5) + 1.5
    win = max(4.0, 1.5 * blur)
    cols_idx = np.arange(fcols)[None, :]
    sub = fstrip[rows_f]
    hub_win = (cols_idx >= (tf - off - win)[:, None]) & (cols_idx <= (tf - off)[:, None])
    bg_win = (cols_idx >= (tf + off)[:, None]) & (cols_idx <= (tf + off + win)[:, None])
    enough = (hub_win.sum(axis=1) >= 2) & (bg_win.sum(axis=1) >= 2)
    if enough.sum() >= 2:
        rows_f, tf, sub = rows_f[enough], tf[enough], sub[enough]
        hub_win, bg_win = hub_win[enough], bg_win[enough]
        hub_lv = np.einsum("rt,rtc->rc", hub_win, sub) / hub_win.sum(axis=1)[:, None]
        bg_lv = np.einsum("rt,rtc->rc", bg_win, sub) / bg_win.sum(axis=1)[:, None]
        vv = hub_lv - bg_lv
        vv2 = np.maximum(np.sum(vv * vv, axis=1), 1e-12)
        proj2 = np.einsum("rtc,rc->rt", sub - bg_lv[:, None, :], vv) / vv2[:, None]
        # the front-most hub-to-background crossing within +-off of the first estimate
        cross = (proj2[:, :-1] >= 0.5) & (proj2[:, 1:] < 0.5)
        near = np.abs(cols_idx[:, :-1] + 0.5 - tf[:, None]) <= off
        cand = (cross & near)[:, ::-1]
        has = cand.any(axis=1)
        lo = (fcols - 2) - np.argmax(cand, axis=1)
        rr = np.arange(len(rows_f))
        pa, pb = proj2[rr, lo], proj2[rr, lo + 1]
        t2 = lo + (pa - 0.5) / np.where(pa - pb == 0, 1e-9, pa - pb)
        tf = np.where(has, t2, tf)
    med = median_1d(tf)
    mad = 1.4826 * median_1d(np.abs(tf - med)) + 0.05
    good = np.abs(tf - med) < max(4 * mad, 2.0)
    if good.sum() < 2:
        raise _Rejected(REASON_NO_FACE)
    return rows_f[good], tf[good]


def face_line_offset(ss: np.ndarray, tt: np.ndarray) -> float:
    """Where the face line ``t = a + b s`` (face points at (s, t) in the needle's frame) meets
    the center line ``s = 0``: ``a`` (the median t when the points are all on one side)."""
    if np.ptp(ss) > 1e-6 and (np.any(ss > 0) and np.any(ss < 0)):
        A = np.stack([np.ones_like(ss), ss], axis=1)
        coef, *_ = np.linalg.lstsq(A, tt, rcond=None)
        return float(coef[0])
    return float(np.median(tt))


def _shoulder_on_line(face_pts: np.ndarray, c_fit: np.ndarray, d_fit: np.ndarray) -> np.ndarray:
    """Section 4: the face line meets the center line: the shoulder point."""
    n_fit = np.array([-d_fit[1], d_fit[0]])
    ss = (face_pts - c_fit) @ n_fit
    tt = (face_pts - c_fit) @ d_fit
    return c_fit + face_line_offset(ss, tt) * d_fit


def _identity(p: np.ndarray) -> np.ndarray:
    return p


def observe_frame(
    image: np.ndarray,
    segmentation: Segmentation,
    camera: Camera | CameraModel | None = None,
) -> FrameObservation:
    """Measure one frame from its segmentation (see the module docstring).

    Args:
        image: the frame, (H, W) grey or (H, W, 3) BGR (uint8, uint16 or float).
        segmentation: masks from any backend.
        camera: optional object with ``undistort_pixels((N, 2) px) -> (N, 2) px`` (a
            :class:`~rcmcal.vision.camera_model.CameraModel` or
            :class:`~rcmcal.vision.camera.Camera`): the measured points are undistorted
            before the lines are fitted, and the result is in ideal (undistorted) pixels.
    """
    img = _as_image(image)
    H, W = img.shape[:2]
    try:
        co = _coarse_needle(segmentation, W, H)
        r0 = max(0.5 * co.width0, 1.5)
        line = _center_line(img, co, r0)
        tip_px = _tip_point(img, line, co, r0)
        face = _face_crossings(img, line, co, r0)
        keep = _face_rows(face.rows, face.t, face.rows_half, line.blur)
        rows_f, tf = _refine_crossings(face.strip, face.rows[keep], face.t[keep], line.blur)
    except _Rejected as exc:
        return _reject(exc.reason)
    if camera is None:  # the center line's own fit is the fit of these points
        undistort = _identity
        pts_u = line.points
        c_fit, d_fit, rms = line.p_line, line.e_line, line.rms
    else:
        undistort = camera.undistort_pixels
        pts_u = undistort(line.points)
        c_fit, d_fit, rms, _ = huber_line_fit(pts_u)
        if d_fit @ line.e_line < 0:
            d_fit = -d_fit
    e_s = np.array([-line.e_line[1], line.e_line[0]])
    face_pts = face.origin[None, :] + tf[:, None] * line.e_line[None, :]
    face_pts = undistort(face_pts + rows_f[:, None] * e_s[None, :])
    return FrameObservation(
        ok=True,
        shoulder_px=_shoulder_on_line(face_pts, c_fit, d_fit),
        direction_px=d_fit,
        tip_px=undistort(tip_px[None, :])[0],
        width_px=median_1d(line.widths),
        diameter_px=line.diameter,
        line_rms_px=rms,
        points=int(len(pts_u)),
        face_points=int(rows_f.size),
        face_px=face_pts,
        axis_px=c_fit,
    )
