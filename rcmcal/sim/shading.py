"""What a needle frame holds at each pixel, before noise: the backlight, and the needle's and
the hub's absorption of it.

The backlight has a linear gradient and vignetting. The needle is a shaded metal cylinder with
a specular stripe, flat at the shoulder and bevelled at the tip; the hub is a translucent body
behind the shoulder, a flat front face, a conical taper, then a cylinder, darker at its edges.
Lengths of :func:`shade` are in pixels of the needle's frame (t along, s across).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from rcmcal.sim.looks import Look
from rcmcal.sim.raster import coverage
from rcmcal.vision.camera import Camera


def background(camera: Camera, look: Look) -> np.ndarray:
    """Noise-free backlight image, float32 (H, W, C)."""
    h, w = camera.height, camera.width
    u = (np.arange(w, dtype=np.float32) - (w - 1) / 2) / max(w, h)
    v = (np.arange(h, dtype=np.float32) - (h - 1) / 2) / max(w, h)
    ang = np.deg2rad(look.gradient_angle_deg)
    grad = 1.0 + look.gradient * (np.cos(ang) * u[None, :] + np.sin(ang) * v[:, None]) * 1.4
    rmax2 = float(u[-1] ** 2 + v[-1] ** 2)
    vig = 1.0 - look.vignetting * (u[None, :] ** 2 + v[:, None] ** 2) / rmax2
    base = (look.background_level * grad * vig).astype(np.float32)
    tint = np.asarray(look.background_tint, np.float32)
    if look.color:
        return base[:, :, None] * tint[None, None, :]
    return (base * float(tint.mean()))[:, :, None]


def shade(
    look: Look,
    t: np.ndarray,
    s: np.ndarray,
    bg: np.ndarray,
    g: dict[str, Any],
    k: tuple[np.ndarray, np.ndarray] | None = None,
) -> np.ndarray:
    """The band's noise-free image from its needle-frame coordinates (lengths in pixels).

    ``g``: the frame's sizes (:meth:`rcmcal.sim.render.NeedleRenderer._geometry`); ``k``: the rays' obliquity
    (solids only).
    """
    from rcmcal.vision.thick_parts import chord_offsets

    abs_s = np.abs(s)
    rn = g["rn"]
    x = np.clip(s * np.float32(1.0 / rn), -1.0, 1.0)
    in_needle = coverage(rn - abs_s)
    # needle: flat at the shoulder (t = 0), bevelled tip (t = L at x = +1)
    t_end = (g["L_px"] - 0.5 * g["bevel_px"]) + np.float32(0.5 * g["bevel_px"]) * x
    lo_n = hi_n = 0.0
    if k is not None:  # a cylinder in perspective: the ray spans a chord of t values
        inside, lo_n, hi_n = chord_offsets(s, rn, *k)
        in_needle = coverage(inside)
    cov_n = in_needle * np.clip(np.minimum(t + hi_n, t_end - t - lo_n) + 0.5, 0.0, 1.0)
    shade = np.sqrt(np.maximum(1.0 - x * x, 0.0))
    shade *= np.float32(0.45 * look.needle_level)
    shade += np.float32(0.55 * look.needle_level)
    hl = (x - np.float32(look.highlight_offset)) * np.float32(1.0 / look.highlight_width)
    shade += np.float32(look.needle_highlight) * np.exp(-0.5 * hl * hl)
    absorb_n = cov_n * (1.0 - shade)
    # hub: flat front face at t = 0, conical taper to r_h, then cylindrical
    rf_px, rh_px = g["rf_px"], g["rh_px"]
    r_t = rf_px + (rh_px - rf_px) * np.clip(t * np.float32(-1.0 / g["taper_px"]), 0.0, 1.0)
    face = -t  # distance behind the flat front face
    if k is not None:  # the front face (radius r_f) seen obliquely: chord's nearest t
        inside_f, lo_f, _ = chord_offsets(s, rf_px, *k)
        face = np.where(inside_f > 0, -(t + lo_f), face)
    cov_h = coverage(r_t - abs_s) * np.clip(
        np.minimum(face, t + np.float32(g["hub_px"])) + 0.5, 0.0, 1.0
    )
    xh = np.minimum(abs_s / r_t, 1.0)
    thick = 0.35 + np.sqrt(1.0 - xh * xh)
    xh3 = xh * xh * xh
    common = (1.0 - np.float32(look.hub_edge_dark) * xh3 * xh3) * (
        1.0 - np.float32(look.needle_in_hub * (1.0 - look.needle_level)) * in_needle
    )
    img = np.empty(bg.shape, np.float32)
    for ch in range(bg.shape[2]):
        hub_val = np.exp(thick * g["log_hub"][ch]) * common
        img[:, :, ch] = bg[:, :, ch] * (1.0 - absorb_n - cov_h * (1.0 - hub_val))
    return img
