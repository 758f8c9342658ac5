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

The steps live beside this module: the strips and the shaft's edges in
:mod:`rcmcal.vision.needle_strips`, the hub face in :mod:`rcmcal.vision.hub_face`, the robust
line fit in :mod:`rcmcal.vision.robust_line`, the observation and its rejection reasons in
:mod:`rcmcal.vision.observation`.
"""

from __future__ import annotations

from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np

from rcmcal.vision.hub_face import face_of, refine_crossings, shoulder_on_line
from rcmcal.vision.needle_rims import light_stripe, rim_width
from rcmcal.vision.needle_strips import edge_centers, gray_of, silhouette_width, warp_strip
from rcmcal.vision.observation import (
    REASON_BORDER,
    REASON_HUB_DETACHED,
    REASON_NO_EDGES,
    REASON_NO_HUB,
    REASON_NO_NEEDLE,
    CenterLine,
    CoarseNeedle,
    FrameObservation,
    FrameRejected,
)
from rcmcal.vision.robust_line import huber_line_fit, median_1d
from rcmcal.vision.segment import Segmentation

if TYPE_CHECKING:
    from rcmcal.vision.camera import Camera
    from rcmcal.vision.camera_model import CameraModel


def _reject(reason: str) -> FrameObservation:
    return FrameObservation(ok=False, reason=reason)


def _as_image(image: np.ndarray) -> np.ndarray:
    img = np.asarray(image)
    if img.ndim == 3 and img.shape[2] == 4:
        img = img[:, :, :3]
    if img.dtype not in (np.uint8, np.uint16, np.float32):
        img = img.astype(np.float32)
    return img


def _coarse_needle(seg: Segmentation, W: int, H: int) -> CoarseNeedle:
    """Axis, hub end and tip end of the needle from the masks (section 0: locate)."""
    if seg.reason:
        raise FrameRejected(seg.reason)
    k = float(seg.scale)
    rc = np.argwhere(seg.needle_mask)
    if len(rc) < 8:
        raise FrameRejected(REASON_NO_NEEDLE)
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
        raise FrameRejected(REASON_NO_NEEDLE + " (no elongated object)")
    hub_rc = np.argwhere(seg.shoulder_mask)
    if len(hub_rc) < 4:
        raise FrameRejected(REASON_NO_HUB)
    hub = seg.to_image(hub_rc)
    if median_1d((hub - c) @ e) < 0:
        e_t, shoulder0, tip0 = e, c + t_min * e, c + t_max * e
    else:
        e_t, shoulder0, tip0 = -e, c + t_max * e, c + t_min * e
    dh = hub - shoulder0[None, :]
    gap = float(np.sqrt(np.min(dh[:, 0] ** 2 + dh[:, 1] ** 2)))
    if gap > max(3 * width0, 6 * k):
        raise FrameRejected(REASON_HUB_DETACHED)
    border = k + 1.0
    touches = (
        rc[:, 0].min() == 0
        or rc[:, 1].min() == 0
        or rc[:, 0].max() == mh - 1
        or rc[:, 1].max() == mw - 1
    )
    if touches or not (border <= tip0[0] <= W - 1 - border and border <= tip0[1] <= H - 1 - border):
        raise FrameRejected(REASON_BORDER)
    return CoarseNeedle(e_t, shoulder0, tip0, width0, k, hub)


def _center_line(img: np.ndarray, co: CoarseNeedle, r0: float) -> CenterLine:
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
            raise FrameRejected(REASON_NO_EDGES)
        origin = p_line + t0 * e_line - half * e_s
        strip = warp_strip(img, origin, e_line, e_s, cols, 2 * half + 1)
        gray = gray_of(strip)
        center, width, valid, blur = edge_centers(gray, half, r0)
        if valid.sum() < max(10, 0.3 * cols):
            raise FrameRejected(REASON_NO_EDGES)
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
        line = CenterLine(raw, cen, dirn, width[valid], blur, float("nan"), rms)
        edges = (gray, half + center - 0.5 * width, width, valid, blur)
        p_line, e_line = cen, dirn
        if drift < 1.0 and moved < 1.0:
            break
    assert line is not None
    diameter = silhouette_width(*edges)  # of the final strip only
    rim, foot = rim_width(*edges, diameter)
    return replace(line, diameter=diameter, rim=rim, foot=foot, stripe=light_stripe(*edges))


def _tip_point(img: np.ndarray, line: CenterLine, co: CoarseNeedle, r0: float) -> np.ndarray:
    """Section 2: the end of the shaft along the center line (image pixels)."""
    H, W = img.shape[:2]
    p_line, e_line = line.p_line, line.e_line
    e_s = np.array([-e_line[1], e_line[0]])
    t_tip0 = float((co.tip0 - p_line) @ e_line)
    ext = 2 * r0 + 3 * co.k + 10
    ta = t_tip0 - ext
    tip_strip = gray_of(
        warp_strip(img, p_line + ta * e_line - 2 * e_s, e_line, e_s, int(2 * ext), 5)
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
        raise FrameRejected(REASON_BORDER)
    return tip_px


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
        face, keep, near_shaft = face_of(img, line, co, r0)
        rows_f, tf = refine_crossings(face.strip, face.rows[keep], face.t[keep], line.blur)
    except FrameRejected as exc:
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
        shoulder_px=shoulder_on_line(face_pts, c_fit, d_fit),
        direction_px=d_fit,
        tip_px=undistort(tip_px[None, :])[0],
        width_px=median_1d(line.widths),
        diameter_px=line.diameter,
        rim_px=line.rim,
        foot_px=line.foot,
        stripe_frac=line.stripe,
        blur_px=line.blur,
        face_near_shaft=near_shaft,
        line_rms_px=rms,
        points=int(len(pts_u)),
        face_points=int(rows_f.size),
        face_px=face_pts,
        axis_px=c_fit,
    )
