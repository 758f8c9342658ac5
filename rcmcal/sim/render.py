"""Synthetic needle frames: a needle with its plastic hub on a backlit background.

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

How the frame looks is a :class:`~rcmcal.sim.looks.Look` (:data:`~rcmcal.sim.looks.LOOKS`: a few
deliberately different ones); the pixels' values are :mod:`rcmcal.sim.shading`'s; checkerboards
are :mod:`rcmcal.sim.checkerboard`'s, frame files :mod:`rcmcal.sim.frame_files`'.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from rcmcal.errors import ArgumentError
from rcmcal.geometry.plane import Plane
from rcmcal.sim.looks import Look
from rcmcal.sim.raster import IDEAL_GRID, distort_ideal, to_samples
from rcmcal.sim.shading import background, shade
from rcmcal.vision.camera import Camera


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
        self._bg = background(camera, self.look)
        channels = self._bg.shape[2]
        # a pool of unit-variance noise, sliced at random offsets per frame
        pool = camera.height * camera.width * channels + (1 << 20)
        self._noise = self._rng.standard_normal(pool, dtype=np.float32)
        noisy = self._bg + self._noise_std(self._bg) * self._noise[: self._bg.size].reshape(
            self._bg.shape
        )
        self._bg_frame = to_samples(noisy, self.look.bit_depth)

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
        return distort_ideal(self.camera, ideal)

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
            xn_all, yn_all = IDEAL_GRID.get(self.camera)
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
            xn_all, yn_all = IDEAL_GRID.get(cam)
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
        img = shade(self.look, t, s, self._bg[rows, cols], g, k)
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
        return to_samples(img, self.look.bit_depth)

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
            xn, yn = (g[::stride, ::stride] for g in IDEAL_GRID.get(self.camera))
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
