"""The hub's front face and the shoulder point (steps 3 and 4 of :mod:`rcmcal.vision.observe`).

Beside the shaft, each row of a strip across the hub crosses the hub's front face; the face
edge is where the colour changes half-way from the background to the hub (projection on the
background-to-hub colour difference, so a hub that differs only in colour works as well as
one that differs in brightness). A line through these face points, intersected with the
center line, is the shoulder point. Image pixels; strip rows and columns.

Which rows (the rule in :mod:`rcmcal.uncertainty.face_size`): those clear of the shaft by its
blur, where the face gives enough of them on each side; on a face too small for that (a
coarse pixel size, a strong blur) the rows right beside the shaft. Their crossing is not
shifted by the shaft's blur, which runs along each row and moves both of its levels alike; the
corner rows alone, which a wide margin leaves on a small face, read the crossing behind the
face (0.74 px at 0.1 mm/px on the project's renderer; 0.09 px with the near rows). The near
rows are not the first choice because a polished shaft's optics beside the face read its
crossing 0.2-0.4 px forward on the physically based renders (tests/data/pbr).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rcmcal.uncertainty.face_size import MIN_FACE_ROWS, NEAR_MARGIN_PX, far_margin_px
from rcmcal.vision.needle_strips import warp_strip
from rcmcal.vision.observation import REASON_NO_FACE, CenterLine, CoarseNeedle, FrameRejected
from rcmcal.vision.robust_line import median_1d


@dataclass(frozen=True)
class _FaceStrip:
    """The strip across the hub face: samples, its frame, the first-pass crossings."""

    strip: np.ndarray  # (rows, cols, C)
    origin: np.ndarray
    rows_half: int
    r_fine: float  # the shaft's half-width at its half-level edges, px
    rows: np.ndarray  # strip rows with a crossing
    t: np.ndarray  # crossing column per row (sub-pixel)


def face_crossings(
    img: np.ndarray, line: CenterLine, co: CoarseNeedle, r0: float, margin_px: float
) -> _FaceStrip:
    """Section 3a: per strip row ``margin_px`` or more outside the shaft's edge, where the
    colour turns hub -> background."""
    p_line, e_line, k = line.p_line, line.e_line, co.k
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
    fstrip = warp_strip(img, f_origin, e_line, e_s, fcols, 2 * rows_half + 1)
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
    clear = np.abs(s_rows) > r_fine + margin_px  # beside the shaft
    distinct = np.sqrt(v2) > np.maximum(6 * noise, 0.03 * lum)
    rows_ok = np.flatnonzero(clear & distinct)
    if rows_ok.size < 3:
        raise FrameRejected(REASON_NO_FACE)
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
        raise FrameRejected(REASON_NO_FACE)
    return _FaceStrip(fstrip, f_origin, rows_half, r_fine, rows_ok[found], t_face[found])


def face_of(
    img: np.ndarray, line: CenterLine, co: CoarseNeedle, r0: float
) -> tuple[_FaceStrip, np.ndarray, bool]:
    """Sections 3a and 3b: the face strip, the indices of its face rows and whether they are
    the near ones. Rows clear of the shaft's blur where the face has :data:`MIN_FACE_ROWS` of
    them a side whose crossing is not behind the nearer rows' (rows on the taper behind a small
    face are), else the rows right beside the shaft (module docstring)."""
    face = face_crossings(img, line, co, r0, NEAR_MARGIN_PX)
    near = face_rows(face.rows, face.t, face.rows_half, line.blur)
    clear = face.r_fine + far_margin_px(line.blur)
    far = np.flatnonzero(np.abs(face.rows - face.rows_half) > clear)
    try:
        kept = far[face_rows(face.rows[far], face.t[far], face.rows_half, line.blur)]
    except FrameRejected:
        return face, near, True
    above = np.count_nonzero(face.rows[kept] > face.rows_half)
    behind = median_1d(face.t[near]) - median_1d(face.t[kept])
    if min(above, kept.size - above) >= MIN_FACE_ROWS and behind <= _level_tol(line.blur):
        return face, kept, False
    return face, near, True


def _level_tol(blur: float) -> float:
    """How far (px) a face row's crossing may stray from the rows before it and be level."""
    return 0.5 + 0.3 * max(blur, 0.0)


def face_rows(rows_f: np.ndarray, tf: np.ndarray, rows_half: int, blur: float) -> np.ndarray:
    """Section 3b: indices of the face rows, grown outwards from the shaft on each side.

    Rows are added while the crossing stays level with the rows before; growth stops at the
    hub's corner, where the crossing runs back along its side.
    """
    tol = _level_tol(blur)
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
        raise FrameRejected(REASON_NO_FACE)
    return np.array(sorted(keep))


def refine_crossings(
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
        raise FrameRejected(REASON_NO_FACE)
    return rows_f[good], tf[good]


def face_line_offset(ss: np.ndarray, tt: np.ndarray) -> float:
    """Where the face line ``t = a + b s`` (face points at (s, t) in the needle's frame) meets
    the center line ``s = 0``: ``a`` (the median t when the points are all on one side)."""
    if np.ptp(ss) > 1e-6 and (np.any(ss > 0) and np.any(ss < 0)):
        A = np.stack([np.ones_like(ss), ss], axis=1)
        coef, *_ = np.linalg.lstsq(A, tt, rcond=None)
        return float(coef[0])
    return float(np.median(tt))


def shoulder_on_line(face_pts: np.ndarray, c_fit: np.ndarray, d_fit: np.ndarray) -> np.ndarray:
    """Section 4: the face line meets the center line: the shoulder point."""
    n_fit = np.array([-d_fit[1], d_fit[0]])
    ss = (face_pts - c_fit) @ n_fit
    tt = (face_pts - c_fit) @ d_fit
    return c_fit + face_line_offset(ss, tt) * d_fit
