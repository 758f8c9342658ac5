"""Synthetic camera frames: a needle with its plastic hub on a backlit background, checkerboards.

The needle is a metal cylinder (23G: 0.64 mm) lying in the camera's working plane, seen as a
dark, shaded silhouette with a specular highlight; the hub (shoulder) is a translucent plastic
body behind the shoulder point with its own colour or grey level; its front face at the
shoulder point is flat and perpendicular to the needle. The background is a backlight with a
linear gradient and vignetting. Sensor noise (read + shot) and defocus blur (Gaussian) are
added. Everything is deterministic for a given seed.

Speed: the background (and its noise) is computed once per renderer; each frame renders only
the needle's neighbourhood, in horizontal bands that hug the needle, with anti-aliased edges
computed analytically (exact coverage across the edge, so edges are sub-pixel accurate).

Geometry per frame: shoulder point and needle direction (hub -> tip) in plane coordinates
(metres) of a :class:`~rcmcal.geometry.plane.Plane`, the needle length (shoulder to tip), and the
camera (:func:`~rcmcal.vision.camera.plane_camera` gives the simulated rig).
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from rcmcal.errors import ArgumentError, RcmcalError
from rcmcal.geometry.plane import Plane
from rcmcal.vision.camera import Camera, CameraModelError, undistort_points

#: Outer diameters of common needle gauges, metres.
GAUGE_DIAMETER_M = {
    18: 1.27e-3,
    20: 0.908e-3,
    21: 0.819e-3,
    22: 0.718e-3,
    23: 0.642e-3,
    25: 0.514e-3,
    27: 0.413e-3,
    30: 0.311e-3,
}


@dataclass(frozen=True)
class Look:
    """How a frame looks. Levels are fractions of the full scale; colours are (B, G, R).

    Attributes:
        gauge: needle gauge (sets the diameter through :data:`GAUGE_DIAMETER_M`).
        needle_diameter_m: overrides the gauge when set.
        needle_level: needle brightness relative to the local background (dark metal).
        needle_highlight: strength of the specular stripe (relative to the background).
        highlight_offset: stripe position across the needle, in needle radii (-1..1).
        highlight_width: stripe width, in needle radii.
        tip_bevel_m: axial length of the bevelled tip cut (0: flat tip).
        hub_transmittance: hub colour as a per-channel transmittance of the backlight.
        hub_front_radius_m, hub_radius_m: hub radius at its front face and behind the taper.
        hub_taper_m, hub_length_m: taper length, total hub length (from the shoulder back).
        hub_edge_dark: darkening of the hub's silhouette edges (refraction), 0..1.
        needle_in_hub: visibility of the needle through the translucent hub, 0..1.
        background_level: mean backlight level.
        background_tint: backlight colour (multiplies the level per channel).
        gradient: relative brightness change across the image diagonal.
        gradient_angle_deg: direction of the gradient in the image.
        vignetting: relative brightness drop in the image corners.
        noise_std: read noise (standard deviation, fraction of full scale).
        shot_noise: shot-noise factor: variance grows by ``shot_noise * level``.
        blur_sigma_px: defocus blur, Gaussian sigma in pixels.
        color: three-channel (BGR) frames; else single-channel.
        bit_depth: 8 or 16 bits per sample.
    """

    gauge: int = 23
    needle_diameter_m: float | None = None
    needle_level: float = 0.12
    needle_highlight: float = 0.30
    highlight_offset: float = -0.3
    highlight_width: float = 0.15
    tip_bevel_m: float = 0.6e-3
    hub_transmittance: tuple[float, float, float] = (0.50, 0.50, 0.50)
    hub_front_radius_m: float = 0.9e-3
    hub_radius_m: float = 1.6e-3
    hub_taper_m: float = 1.5e-3
    hub_length_m: float = 9.0e-3
    hub_edge_dark: float = 0.5
    needle_in_hub: float = 0.4
    background_level: float = 0.82
    background_tint: tuple[float, float, float] = (1.0, 1.0, 1.0)
    gradient: float = 0.10
    gradient_angle_deg: float = 30.0
    vignetting: float = 0.25
    noise_std: float = 0.008
    shot_noise: float = 0.0002
    blur_sigma_px: float = 1.2
    color: bool = False
    bit_depth: int = 8

    @property
    def needle_radius_m(self) -> float:
        if self.needle_diameter_m is not None:
            return 0.5 * self.needle_diameter_m
        try:
            return 0.5 * GAUGE_DIAMETER_M[self.gauge]
        except KeyError:
            known = ", ".join(str(g) for g in sorted(GAUGE_DIAMETER_M))
            raise ArgumentError(
                "gauge", f"unknown needle gauge {self.gauge} (known: {known})"
            ) from None

    def with_(self, **changes: Any) -> Look:
        return replace(self, **changes)


#: A few deliberately different looks (for robustness tests and benchmarks).
LOOKS: dict[str, Look] = {
    "default": Look(),
    "color-orange-hub": Look(
        color=True, hub_transmittance=(0.15, 0.55, 0.95), background_tint=(1.0, 0.97, 0.92)
    ),
    "color-blue-hub": Look(
        color=True,
        hub_transmittance=(0.9, 0.55, 0.25),
        background_tint=(0.92, 1.0, 1.0),
        needle_level=0.2,
        needle_highlight=0.5,
    ),
    "dim-noisy": Look(
        background_level=0.35, noise_std=0.02, gradient=0.25, vignetting=0.45, needle_level=0.25
    ),
    "bright-blurry": Look(
        background_level=0.95, blur_sigma_px=3.0, needle_highlight=0.1, hub_transmittance=(0.7,) * 3
    ),
    "dark-hub": Look(hub_transmittance=(0.2, 0.2, 0.2), needle_in_hub=0.0, hub_edge_dark=0.2),
    "thin-27g": Look(gauge=27, needle_level=0.3, hub_front_radius_m=0.7e-3, blur_sigma_px=0.8),
}


def _smoothstep_coverage(dist_px: np.ndarray) -> np.ndarray:
    """Coverage of a pixel by a half-plane at signed distance ``dist_px`` (inside positive)."""
    return np.clip(dist_px + 0.5, 0.0, 1.0)


def _background(camera: Camera, look: Look) -> np.ndarray:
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


def _to_dtype(image: np.ndarray, bit_depth: int) -> np.ndarray:
    full = 255.0 if bit_depth == 8 else 65535.0
    out = np.clip(image * full + 0.5, 0, full)
    return out.astype(np.uint8 if bit_depth == 8 else np.uint16)


def _clip_polygon_rows(poly: np.ndarray, v0: float, v1: float) -> tuple[float, float] | None:
    """u-range of a convex polygon (pixels) within the row band v0 <= v <= v1."""
    pts = []
    n = len(poly)
    for i in range(n):
        p, q = poly[i], poly[(i + 1) % n]
        if v0 <= p[1] <= v1:
            pts.append(p[0])
        for vv in (v0, v1):
            if (p[1] - vv) * (q[1] - vv) < 0:
                f = (vv - p[1]) / (q[1] - p[1])
                pts.append(p[0] + f * (q[0] - p[0]))
    if not pts:
        return None
    return min(pts), max(pts)


class NeedleRenderer:
    """Renders needle frames for one camera, working plane and look (background cached).

    Args:
        camera: the camera; its distortion is applied exactly (each pixel traced back through
            the lens), and any pose (a tilted view gives perspective).
        plane: the working plane the needle lies in.
        look: appearance settings.
        seed: seeds the noise (and nothing else: geometry is given per frame).
        solids: draw the needle and the hub's front as cylinders (axis in the plane) seen in
            perspective, so an off-axis hub face is seen obliquely and its silhouette moves by
            about ``x r / Z`` towards the tip (:mod:`rcmcal.vision.thick_parts`); else flat
            silhouettes in the plane (the default, which the estimator's tests assume).
    """

    BAND_ROWS = 48

    def __init__(
        self,
        camera: Camera,
        plane: Plane,
        look: Look | None = None,
        seed: int = 0,
        solids: bool = False,
    ) -> None:
        if (look or Look()).bit_depth not in (8, 16):
            raise ArgumentError("bit_depth", "must be 8 or 16")
        self.solids = bool(solids)
        self.camera = camera
        self.base_plane = plane
        self.look = look or Look()
        self.seed = seed
        self._rng = np.random.default_rng(seed)
        self._depth: float | None = None
        self._at_depth(0.0)
        self._bg = _background(camera, self.look)
        channels = self._bg.shape[2]
        # a pool of unit-variance noise, sliced at random offsets per frame
        pool = camera.height * camera.width * channels + (1 << 20)
        self._noise = self._rng.standard_normal(pool, dtype=np.float32)
        noisy = self._bg + self._noise_std(self._bg) * self._noise[: self._bg.size].reshape(
            self._bg.shape
        )
        self._bg_frame = _to_dtype(noisy, self.look.bit_depth)

    def _at_depth(self, depth_m: float) -> None:
        """Draw the needle in the plane ``depth_m`` metres off ``base_plane`` along its normal
        (``plane``, and its homography)."""
        if depth_m == self._depth:
            return
        base = self.base_plane
        self.plane = Plane(base.origin + depth_m * base.normal, base.e1, base.e2, base.name)
        self._H = self.camera.plane_homography(self.plane)
        self._Hinv = np.linalg.inv(self._H)
        self._affine = abs(self._H[2, 0]) < 1e-12 * abs(self._H[2, 2]) and abs(
            self._H[2, 1]
        ) < 1e-12 * abs(self._H[2, 2])
        self._depth = depth_m

    def _noise_std(self, level: np.ndarray) -> np.ndarray:
        look = self.look
        var = np.maximum(level, 0.0) * np.float32(look.shot_noise) + np.float32(look.noise_std**2)
        return np.sqrt(var, out=var)

    def _pixel_polygon(
        self,
        t0: float,
        t1: float,
        r: float,
        origin: np.ndarray,
        d: np.ndarray,
        perp: np.ndarray,
    ) -> np.ndarray:
        """Image pixels of a needle-frame rectangle's outline (distorted when the lens is).

        The rectangle spans ``t0..t1`` along ``d`` and ``-r..r`` along ``perp`` from ``origin``
        (plane coordinates, m).
        """
        ring = np.linspace(0.0, 1.0, 9 if self.camera.has_distortion else 2)
        corners = [(t0, -r), (t1, -r), (t1, r), (t0, r), (t0, -r)]
        pts = []
        for (ta, sa), (tb, sb) in zip(corners[:-1], corners[1:]):
            for f in ring[:-1]:
                t, s = ta + f * (tb - ta), sa + f * (sb - sa)
                pts.append(origin + t * d + s * perp)
        h = self._H @ np.vstack([np.array(pts).T, np.ones(len(pts))])
        ideal = (h[:2] / h[2]).T
        if not self.camera.has_distortion:
            return ideal
        return _distort_ideal(self.camera, ideal)

    def _band_coords(
        self,
        uu: np.ndarray,
        vv: np.ndarray,
        S: np.ndarray,
        d: np.ndarray,
        perp: np.ndarray,
        px_m: float,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Needle-frame coordinates (t along, s across; pixels) of every pixel centre of a band."""
        Hi = self._Hinv / self._Hinv[2, 2]
        bu0, e0 = uu[0], vv[0]
        if self._affine and not self.camera.has_distortion:
            # plane coordinates relative to the shoulder, affine in (u, v)
            a0 = Hi[0, 0] * bu0 + Hi[0, 1] * e0 + Hi[0, 2] - S[0]
            c0 = Hi[1, 0] * bu0 + Hi[1, 1] * e0 + Hi[1, 2] - S[1]
            du, dv = uu - bu0, vv - e0
            t_u = (Hi[0, 0] * d[0] + Hi[1, 0] * d[1]) / px_m
            t_v = (Hi[0, 1] * d[0] + Hi[1, 1] * d[1]) / px_m
            s_u = (Hi[0, 0] * perp[0] + Hi[1, 0] * perp[1]) / px_m
            s_v = (Hi[0, 1] * perp[0] + Hi[1, 1] * perp[1]) / px_m
            t0c = (a0 * d[0] + c0 * d[1]) / px_m
            s0c = (a0 * perp[0] + c0 * perp[1]) / px_m
            t = (t0c + t_v * dv)[:, None].astype(np.float32) + (t_u * du)[None, :].astype(
                np.float32
            )
            s = (s0c + s_v * dv)[:, None].astype(np.float32) + (s_u * du)[None, :].astype(
                np.float32
            )
            return t, s
        if self.camera.has_distortion:
            xn_all, yn_all = _GRID.get(self.camera)
            rows = slice(int(vv[0]), int(vv[-1]) + 1)
            cols = slice(int(uu[0]), int(uu[-1]) + 1)
            K = self.camera.K
            xn, yn = xn_all[rows, cols], yn_all[rows, cols]
            U = K[0, 0] * xn + K[0, 1] * yn + K[0, 2]
            V = K[1, 1] * yn + K[1, 2]
        else:
            U, V = np.meshgrid(uu, vv)
        hw = self._Hinv @ np.stack([U.ravel(), V.ravel(), np.ones(U.size)])
        a = (hw[0] / hw[2]).reshape(U.shape) - S[0]
        c = (hw[1] / hw[2]).reshape(U.shape) - S[1]
        t = ((a * d[0] + c * d[1]) / px_m).astype(np.float32)
        s = ((a * perp[0] + c * perp[1]) / px_m).astype(np.float32)
        return t, s

    def _obliquity(
        self, uu: np.ndarray, vv: np.ndarray, d: np.ndarray, perp: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Per pixel: the ray's change of (t, s) per unit height above the plane (k_t, k_s)."""
        cam = self.camera
        if cam.has_distortion:
            xn_all, yn_all = _GRID.get(cam)
            rows = slice(int(vv[0]), int(vv[-1]) + 1)
            cols = slice(int(uu[0]), int(uu[-1]) + 1)
            xn, yn = xn_all[rows, cols], yn_all[rows, cols]
        else:
            Kinv = np.linalg.inv(cam.K)
            U, V = np.meshgrid(uu, vv)
            xn = Kinv[0, 0] * U + Kinv[0, 1] * V + Kinv[0, 2]
            yn = Kinv[1, 1] * V + Kinv[1, 2]
        p = self.plane
        axes = [cam.R @ (v[0] * p.e1 + v[1] * p.e2) for v in (d, perp)] + [cam.R @ p.normal]

        def dot(a: np.ndarray) -> np.ndarray:  # the ray (xn, yn, 1), camera axes, dotted with a
            return a[0] * xn + a[1] * yn + a[2]

        wn = dot(axes[2])
        return (dot(axes[0]) / wn).astype(np.float32), (dot(axes[1]) / wn).astype(np.float32)

    def _geometry(self, S: np.ndarray, d: np.ndarray, L: float) -> dict[str, Any]:
        """Per-frame sizes in pixels at the shoulder (``px_m``: m per pixel, ``r_h``: hub radius,
        m), and the hub's log transmittance."""
        look = self.look
        px_m = self.camera.pixel_size_at(self.plane, S)
        r_f, r_h = look.hub_front_radius_m, max(look.hub_radius_m, look.hub_front_radius_m)
        hub_t = np.asarray(look.hub_transmittance, np.float64)
        if not look.color:
            hub_t = np.array([hub_t.mean()])
        return {
            "px_m": px_m,
            "rn": look.needle_radius_m / px_m,
            "rf_px": r_f / px_m,
            "rh_px": r_h / px_m,
            "r_h": r_h,
            "taper_px": max(look.hub_taper_m, 1e-9) / px_m,
            "L_px": L / px_m,
            "bevel_px": look.tip_bevel_m / px_m,
            "hub_px": look.hub_length_m / px_m,
            "log_hub": np.log(np.clip(hub_t, 1e-6, 1.0)).astype(np.float32),
        }

    def render(
        self,
        shoulder_m: np.ndarray,
        direction: np.ndarray,
        needle_length_m: float,
        rng: np.random.Generator | None = None,
        depth_m: float = 0.0,
    ) -> np.ndarray:
        """One frame (uint8 or uint16; (H, W) mono or (H, W, 3) BGR).

        Args:
            shoulder_m: (2,) shoulder point, plane coordinates (m).
            direction: (2,) needle direction hub -> tip, plane coordinates.
            needle_length_m: shoulder-to-tip length (m).
            rng: noise generator for this frame (default: the renderer's own sequence).
            depth_m: the needle lies in the plane this far off the renderer's plane along its
                normal (m; the simulated cameras sit on the normal's side).
        """
        self._at_depth(float(depth_m))
        rng = rng or self._rng
        look, cam = self.look, self.camera
        S, d, perp = _needle_axes(shoulder_m, direction)
        L = float(needle_length_m)
        g = self._geometry(S, d, L)
        sigma = max(look.blur_sigma_px, 0.0)
        margin = int(np.ceil(4 * sigma)) + 3
        polys = [
            self._pixel_polygon(-1e-9, L, look.needle_radius_m, S, d, perp),
            self._pixel_polygon(-look.hub_length_m, 1e-9, g["r_h"], S, d, perp),
        ]
        u0, u1, v0, v1 = _extent(np.vstack(polys), margin, cam)
        out = self._bg_frame.copy()
        grow = margin + 1.0 + (2.0 if cam.has_distortion else 0.0)
        for b0 in range(v0, v1, self.BAND_ROWS) if (u1 > u0 and v1 > v0) else ():
            b1 = min(b0 + self.BAND_ROWS, v1)
            # rows computed: the band plus the blur margin (blurred, then only the band is kept)
            e0, e1 = max(b0 - margin, 0), min(b1 + margin, cam.height)
            columns = _band_columns(polys, e0 - grow, e1 - 1 + grow, grow, u0, u1)
            if columns is None:
                continue
            bu0, bu1 = columns
            uu = np.arange(bu0, bu1, dtype=np.float64)
            vv = np.arange(e0, e1, dtype=np.float64)
            img = self._band_image(uu, vv, S, d, perp, g, sigma)[b0 - e0 : b1 - e0]
            out[b0:b1, bu0:bu1] = self._with_noise(img, rng)
        return out if look.color else out[:, :, 0]

    def _band_image(
        self,
        uu: np.ndarray,
        vv: np.ndarray,
        S: np.ndarray,
        d: np.ndarray,
        perp: np.ndarray,
        g: dict[str, Any],
        sigma: float,
    ) -> np.ndarray:
        """The noise-free, blurred (``sigma`` px) image of the pixel columns ``uu`` and rows
        ``vv`` (float32, (rows, columns, channels))."""
        import cv2

        t, s = self._band_coords(uu, vv, S, d, perp, g["px_m"])
        k = self._obliquity(uu, vv, d, perp) if self.solids else None
        rows = slice(int(vv[0]), int(vv[-1]) + 1)
        cols = slice(int(uu[0]), int(uu[-1]) + 1)
        img = _shade(self.look, t, s, self._bg[rows, cols], g, k)
        if sigma > 0:
            img = cv2.GaussianBlur(img, (0, 0), sigma, borderType=cv2.BORDER_REPLICATE)
            if img.ndim == 2:
                img = img[:, :, None]
        return img

    def _with_noise(self, img: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """``img`` with sensor noise from a random slice of the pool, in the frame's dtype."""
        off = int(rng.integers(0, self._noise.size - img.size))
        noise = self._noise[off : off + img.size].reshape(img.shape)
        img += self._noise_std(img) * noise
        return _to_dtype(img, self.look.bit_depth)

    def masks(
        self,
        shoulder_m: np.ndarray,
        direction: np.ndarray,
        needle_length_m: float,
        stride: int = 1,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Ground-truth needle and hub masks of :meth:`render`'s geometry (for training and tests).

        Pixel centres are sampled every ``stride`` pixels (mask pixel (i, j) = image pixel
        (i * stride, j * stride)); a pixel belongs to a part when its centre lies inside it.
        """
        look = self.look
        S, d, perp = _needle_axes(shoulder_m, direction)
        u = np.arange(0, self.camera.width, stride, dtype=np.float64)
        v = np.arange(0, self.camera.height, stride, dtype=np.float64)
        U, V = np.meshgrid(u, v)
        if self.camera.has_distortion:  # trace each pixel back through the lens
            xn, yn = (g[::stride, ::stride] for g in _GRID.get(self.camera))
            K = self.camera.K
            U, V = K[0, 0] * xn + K[0, 1] * yn + K[0, 2], K[1, 1] * yn + K[1, 2]
        hw = self._Hinv @ np.stack([U.ravel(), V.ravel(), np.ones(U.size)])
        a = (hw[0] / hw[2]).reshape(U.shape) - S[0]
        c = (hw[1] / hw[2]).reshape(U.shape) - S[1]
        t = a * d[0] + c * d[1]
        s = a * perp[0] + c * perp[1]
        r_n = look.needle_radius_m
        x = np.clip(s / r_n, -1.0, 1.0)
        t_end = needle_length_m - look.tip_bevel_m * (1.0 - x) * 0.5
        needle = (np.abs(s) <= r_n) & (t >= 0) & (t <= t_end)
        r_f, r_h = look.hub_front_radius_m, max(look.hub_radius_m, look.hub_front_radius_m)
        r_t = r_f + (r_h - r_f) * np.clip(-t / max(look.hub_taper_m, 1e-9), 0.0, 1.0)
        hub = (np.abs(s) <= r_t) & (t < 0) & (t >= -look.hub_length_m)
        return needle, hub


def _needle_axes(
    shoulder_m: np.ndarray, direction: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Shoulder (m), unit direction and its left normal, plane coordinates."""
    S = np.asarray(shoulder_m, float)
    d = np.asarray(direction, float)
    d = d / np.linalg.norm(d)
    return S, d, np.array([-d[1], d[0]])


def _extent(points_px: np.ndarray, margin: int, camera: Camera) -> tuple[int, int, int, int]:
    """Pixel box ``u0, u1, v0, v1`` (end exclusive) of ``points_px`` plus ``margin``, clipped."""
    u0 = max(int(np.floor(points_px[:, 0].min())) - margin, 0)
    u1 = min(int(np.ceil(points_px[:, 0].max())) + margin + 1, camera.width)
    v0 = max(int(np.floor(points_px[:, 1].min())) - margin, 0)
    v1 = min(int(np.ceil(points_px[:, 1].max())) + margin + 1, camera.height)
    return u0, u1, v0, v1


def _band_columns(
    polys: list[np.ndarray], v0: float, v1: float, grow: float, u0: int, u1: int
) -> tuple[int, int] | None:
    """Columns ``bu0, bu1`` (end exclusive, within ``u0..u1``) the polygons cover in the rows
    ``v0..v1``, widened by ``grow`` pixels; None when they cover none."""
    spans = [_clip_polygon_rows(p, v0, v1) for p in polys]
    spans = [sp for sp in spans if sp is not None]
    if not spans:
        return None
    bu0 = max(int(np.floor(min(sp[0] for sp in spans) - grow)), u0)
    bu1 = min(int(np.ceil(max(sp[1] for sp in spans) + grow)) + 1, u1)
    return (bu0, bu1) if bu1 > bu0 else None


def _shade(
    look: Look,
    t: np.ndarray,
    s: np.ndarray,
    bg: np.ndarray,
    g: dict[str, Any],
    k: tuple[np.ndarray, np.ndarray] | None = None,
) -> np.ndarray:
    """The band's noise-free image from its needle-frame coordinates (lengths in pixels).

    ``g``: the frame's sizes (:meth:`NeedleRenderer._geometry`); ``k``: the rays' obliquity
    (solids only).
    """
    from rcmcal.vision.thick_parts import chord_offsets

    abs_s = np.abs(s)
    rn = g["rn"]
    x = np.clip(s * np.float32(1.0 / rn), -1.0, 1.0)
    in_needle = _smoothstep_coverage(rn - abs_s)
    # needle: flat at the shoulder (t = 0), bevelled tip (t = L at x = +1)
    t_end = (g["L_px"] - 0.5 * g["bevel_px"]) + np.float32(0.5 * g["bevel_px"]) * x
    lo_n = hi_n = 0.0
    if k is not None:  # a cylinder in perspective: the ray spans a chord of t values
        inside, lo_n, hi_n = chord_offsets(s, rn, *k)
        in_needle = _smoothstep_coverage(inside)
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
    cov_h = _smoothstep_coverage(r_t - abs_s) * np.clip(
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


def write_frames(
    folder: str | os.PathLike,
    frames: Iterable[np.ndarray],
    start: int = 0,
    ext: str = ".png",
) -> list[Path]:
    """Write frames as ``frame_0000.png ...`` (fast PNG compression). Returns the paths."""
    import cv2

    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    params = [cv2.IMWRITE_PNG_COMPRESSION, 1] if ext.lower() == ".png" else []
    paths = []
    for i, frame in enumerate(frames, start):
        p = out / f"frame_{i:04d}{ext}"
        if not cv2.imwrite(str(p), frame, params):
            raise RcmcalError(f"cannot write {p}")
        paths.append(p)
    return paths


# ---- checkerboards ----------------------------------------------------------------------------


def board_center(pattern: tuple[int, int] = (9, 7), square_m: float = 1e-3) -> np.ndarray:
    """Centre of the inner-corner grid, board coordinates (m)."""
    return np.array([(pattern[0] - 1) * square_m / 2, (pattern[1] - 1) * square_m / 2, 0.0])


def look_at_board(
    distance_m: float,
    tilt_deg: tuple[float, float, float] = (0.0, 0.0, 0.0),
    offset_m: tuple[float, float] = (0.0, 0.0),
    pattern: tuple[int, int] = (9, 7),
    square_m: float = 1e-3,
) -> tuple[np.ndarray, np.ndarray]:
    """Board pose in the camera frame (R, t: board -> camera) for a board facing the camera.

    The board centre sits at ``(offset, distance)`` in the camera frame; ``tilt_deg`` rotates
    the board about its own x, y and z axes.
    """
    import cv2

    rx, ry, rz = np.deg2rad(tilt_deg)
    R = (
        cv2.Rodrigues(np.array([rx, 0.0, 0.0]))[0]
        @ cv2.Rodrigues(np.array([0.0, ry, 0.0]))[0]
        @ cv2.Rodrigues(np.array([0.0, 0.0, rz]))[0]
    )
    c = board_center(pattern, square_m)
    t = np.array([offset_m[0], offset_m[1], distance_m]) - R @ c
    return R, t


class _IdealGridCache:
    def __init__(self) -> None:
        self.key = None
        self.grid = None

    def get(self, camera: Camera) -> tuple[np.ndarray, np.ndarray]:
        """Ideal normalized coordinates of every (distorted) pixel centre of ``camera``."""
        key = (camera.width, camera.height, camera.K.tobytes(), camera.dist.tobytes())
        if key != self.key:
            u, v = np.meshgrid(
                np.arange(camera.width, dtype=np.float32),
                np.arange(camera.height, dtype=np.float32),
            )
            pts = np.stack([u.ravel(), v.ravel()], 1).reshape(-1, 1, 2)
            if camera.has_distortion:
                xy = undistort_points(pts, camera.K, camera.dist).astype(np.float32)
            else:
                Kinv = np.linalg.inv(camera.K)
                xy = (pts.reshape(-1, 2) @ Kinv[:2, :2].T + Kinv[:2, 2]).astype(np.float32)
            self.grid = (
                xy[:, 0].reshape(camera.height, camera.width).astype(np.float64),
                xy[:, 1].reshape(camera.height, camera.width).astype(np.float64),
            )
            self.key = key
        return self.grid


_GRID = _IdealGridCache()


def _distort_ideal(camera: Camera, ideal_px: np.ndarray) -> np.ndarray:
    """Distorted pixel coordinates of ideal ones (same K)."""
    from rcmcal.vision.camera import distort_normalized

    Kinv = np.linalg.inv(camera.K)
    xn = np.asarray(ideal_px, float) @ Kinv[:2, :2].T + Kinv[:2, 2]
    xd, yd = distort_normalized(xn[:, 0], xn[:, 1], camera.dist)
    K = camera.K
    return np.stack([K[0, 0] * xd + K[0, 1] * yd + K[0, 2], K[1, 1] * yd + K[1, 2]], axis=1)


def render_checkerboard(
    camera: Camera,
    R_board: np.ndarray,
    t_board: np.ndarray,
    pattern: tuple[int, int] = (9, 7),
    square_m: float = 1e-3,
    noise_std: float = 0.01,
    blur_sigma_px: float = 0.8,
    seed: int = 0,
) -> np.ndarray:
    """A grey frame of a checkerboard (``pattern`` inner corners) at pose (R, t) board->camera.

    The camera's distortion is applied exactly (each pixel is traced back through it).
    """
    import cv2

    cols, rows = pattern
    Rb = np.asarray(R_board, float)
    tb = np.asarray(t_board, float)
    # only the pixels the board (with its paper border) covers are computed
    ring = np.linspace(0.0, 1.0, 16)
    x0, x1 = -2.5 * square_m, (cols + 1.5) * square_m
    y0, y1 = -2.5 * square_m, (rows + 1.5) * square_m
    outline = np.concatenate(
        [
            np.stack([x0 + (x1 - x0) * ring, np.full(16, y0)], 1),
            np.stack([x0 + (x1 - x0) * ring, np.full(16, y1)], 1),
            np.stack([np.full(16, x0), y0 + (y1 - y0) * ring], 1),
            np.stack([np.full(16, x1), y0 + (y1 - y0) * ring], 1),
        ]
    )
    outline_cam = np.hstack([outline, np.zeros((len(outline), 1))]) @ Rb.T + tb
    frame = np.full((camera.height, camera.width), 0.45, np.float32)
    if np.any(outline_cam[:, 2] <= 0):
        raise CameraModelError("the board is (partly) behind the camera")
    pix = Camera(camera.width, camera.height, camera.K, camera.dist).project(outline_cam)
    pad = int(np.ceil(4 * blur_sigma_px)) + 4
    u0 = int(np.clip(np.floor(pix[:, 0].min()) - pad, 0, camera.width))
    u1 = int(np.clip(np.ceil(pix[:, 0].max()) + pad + 1, 0, camera.width))
    v0 = int(np.clip(np.floor(pix[:, 1].min()) - pad, 0, camera.height))
    v1 = int(np.clip(np.ceil(pix[:, 1].max()) + pad + 1, 0, camera.height))
    if u1 > u0 and v1 > v0:
        xn_all, yn_all = _GRID.get(camera)
        xn, yn = xn_all[v0:v1, u0:u1], yn_all[v0:v1, u0:u1]
        # ray through each pixel meets the board plane z_b = 0:
        # X_b = Rt (lambda * ray - t), lambda = (Rt t)_z / (Rt ray)_z
        Rt = Rb.T
        rz = Rt[2, 0] * xn + Rt[2, 1] * yn + Rt[2, 2]
        lam = (Rt[2] @ tb) / rz
        bx = (Rt[0, 0] * xn + Rt[0, 1] * yn + Rt[0, 2]) * lam - Rt[0] @ tb
        by = (Rt[1, 0] * xn + Rt[1, 1] * yn + Rt[1, 2]) * lam - Rt[1] @ tb
        px = float(np.median(lam[::8, ::8])) / camera.K[0, 0]  # pixel footprint on the board
        frame[v0:v1, u0:u1] = _board_values(bx, by, lam, px, pattern, square_m)
    val = frame
    if blur_sigma_px > 0:
        val = cv2.GaussianBlur(val, (0, 0), blur_sigma_px)
    rng = np.random.default_rng(seed)
    val = val + noise_std * rng.standard_normal(val.shape, dtype=np.float32)
    return _to_dtype(val, 8)


def _board_values(
    bx: np.ndarray,
    by: np.ndarray,
    lam: np.ndarray,
    px: float,
    pattern: tuple[int, int],
    square_m: float,
) -> np.ndarray:
    """Board grey levels at board points ``(bx, by)`` (m) of rays of depth ``lam`` (m) and
    footprint ``px`` (m per pixel), anti-aliased; 0.45 where the ray misses the board."""
    cols, rows = pattern

    def wave(coord: np.ndarray) -> np.ndarray:
        q = coord / square_m
        m = np.floor(q)
        dist = np.minimum(q - m, m + 1 - q) * square_m
        sign = 1.0 - 2.0 * (np.mod(m, 2.0))
        return sign * np.clip(2.0 * dist / px, 0.0, 1.0)

    checker = 0.5 * (1.0 + wave(bx) * wave(by))  # 1 = white, 0 = black
    inside = (
        _smoothstep_coverage((bx + square_m) / px)
        * _smoothstep_coverage((cols * square_m - bx) / px)
        * _smoothstep_coverage((by + square_m) / px)
        * _smoothstep_coverage((rows * square_m - by) / px)
    )
    white, black, paper = 0.85, 0.08, 0.85
    val = paper * (1 - inside) + inside * (black + (white - black) * checker)
    border = (
        _smoothstep_coverage((bx + 2.5 * square_m) / px)
        * _smoothstep_coverage(((cols + 1.5) * square_m - bx) / px)
        * _smoothstep_coverage((by + 2.5 * square_m) / px)
        * _smoothstep_coverage(((rows + 1.5) * square_m - by) / px)
    )
    val = 0.45 * (1 - border) + border * val
    return np.where(lam > 0, val, 0.45).astype(np.float32)
