"""The builtin OpenCV segmentation backend (``--segmenter opencv``).

No training and no per-dataset tuning; it relies only on what a backlit side view guarantees:

1. The background is a smooth backlight: a robust low-order polynomial fit per channel
   (objects excluded by iterated outlier rejection) gives it, vignetting and gradients included.
2. Needle and hub differ from it: the colour difference relative to the local background
   level, thresholded from the measured noise (MAD), finds them whatever their colour or
   brightness.
3. The needle is a long thin body of constant width, the hub is wider: a morphological opening
   sized from the needle's own width (distance-transform ridge) separates them.

It works on a strided subsample of the frame (about 1000 px across), so it is fast; the
sub-pixel measurement is done later at full resolution (:mod:`rcmcal.vision.observe`).
"""

from __future__ import annotations

import functools

import numpy as np

from rcmcal.plugin import Segmentation, SegmentationError, SegmenterSpec, hookimpl

#: Target size of the working subsample (longest side, pixels).
WORK_SIZE_PX = 600
#: Relative colour difference below which nothing is foreground, whatever the noise.
MIN_CONTRAST = 0.06
#: Foreground threshold in noise standard deviations.
NOISE_SIGMAS = 6.0
#: Hub must be at least this much wider than the needle (ratio of half-widths).
HUB_WIDTH_RATIO = 1.7
#: A window reuses an earlier frame's threshold while the noise term stays below this fraction
#: of the contrast floor (the noise estimate varies by about 2 % between frames).
REUSE_MARGIN = 0.8


def _poly_terms(x: np.ndarray, y: np.ndarray, degree: int) -> np.ndarray:
    cols = [x**i * y**j for i in range(degree + 1) for j in range(degree + 1 - i)]
    return np.stack(cols, axis=-1)


def fit_background(small: np.ndarray, degree: int = 4, grid_step: int = 8) -> tuple:
    """Robust smooth background of a (h, w, C) float image: (background, median inlier level).

    The fit runs on a coarse grid; the result is upsampled bilinearly.
    """
    h, w, _ = small.shape
    half = grid_step // 2
    coef, shape, level = fit_background_grid(small[half::grid_step, half::grid_step], degree)
    return upsample(coef, shape, h, w), level


@functools.lru_cache(maxsize=16)
def _grid_terms(ch: int, cw: int, degree: int) -> tuple[np.ndarray, np.ndarray]:
    """The polynomial design matrix of a (ch, cw) grid on [-1, 1]^2 and its Gram matrix
    (read-only, cached: every frame of a camera has the same grid)."""
    yy, xx = np.mgrid[0:ch, 0:cw]
    x = (xx.ravel() / max(cw - 1, 1)) * 2 - 1
    y = (yy.ravel() / max(ch - 1, 1)) * 2 - 1
    A = np.ascontiguousarray(_poly_terms(x, y, degree))
    gram = A.T @ A + 1e-9 * np.eye(A.shape[1])
    A.flags.writeable = False
    gram.flags.writeable = False
    return A, gram


def fit_background_grid(coarse: np.ndarray, degree: int = 4) -> tuple:
    """The background on its coarse grid samples (ch, cw, C): (grid values, grid shape,
    median inlier level); :func:`upsample` turns the values into the working grid.

    Least squares over the inliers: their normal equations are the whole grid's (cached) less
    the rejected samples' (few: the needle covers a small part of the frame).
    """
    from rcmcal.vision.robust_line import median_1d

    ch, cw, c = coarse.shape
    A, gram = _grid_terms(ch, cw, degree)
    vals = coarse.reshape(-1, c).astype(np.float64)
    rhs = A.T @ vals
    lum = vals.mean(axis=1)
    keep = np.ones(len(lum), bool)
    coef = None
    for _ in range(4):
        out = np.flatnonzero(~keep)
        if out.size:
            Ao = A[out]
            coef = np.linalg.solve(gram - Ao.T @ Ao, rhs - Ao.T @ vals[out])
        else:
            coef = np.linalg.solve(gram, rhs)
        fit = A @ coef
        dev = np.abs(vals[:, 0] - fit[:, 0]) if c == 1 else np.linalg.norm(vals - fit, axis=1)
        res = dev / np.maximum(np.abs(fit.mean(axis=1)), 1e-6)
        scale = 1.4826 * median_1d(res[keep]) + 1e-6
        new_keep = res < max(4.0 * scale, 0.5 * MIN_CONTRAST)
        if new_keep.sum() < A.shape[1] * 4 or np.array_equal(new_keep, keep):
            break
        keep = new_keep
    bg_coarse = (A @ coef).reshape(ch, cw, c).astype(np.float32)
    return bg_coarse, (ch, cw), median_1d(lum[keep]) if keep.any() else 0.0


def _linear_taps(n_src: int, n_dst: int, lo: int, hi: int) -> tuple:
    """Bilinear taps of destination samples ``lo..hi-1`` (pixel centres aligned, edges
    clamped): source indices i0, i1 and the weight of i1 (float32)."""
    f = (np.arange(lo, hi) + 0.5) * (n_src / n_dst) - 0.5
    f = np.clip(f, 0.0, n_src - 1)
    i0 = np.minimum(np.floor(f).astype(np.intp), max(n_src - 2, 0))
    i1 = np.minimum(i0 + 1, n_src - 1)
    return i0, i1, (f - i0).astype(np.float32)[:, None]


def upsample(
    bg_coarse: np.ndarray,
    shape: tuple[int, int],
    h: int,
    w: int,
    rows: tuple[int, int] | None = None,
    cols: tuple[int, int] | None = None,
) -> np.ndarray:
    """The coarse background bilinearly upsampled to (h, w), or only its ``rows`` x ``cols``
    window: each sample is computed by the same operations either way, so a window is the
    full upsampling's window to the last bit."""
    ch, cw = shape
    r0, r1 = rows or (0, h)
    c0, c1 = cols or (0, w)
    y0, y1, fy = _linear_taps(ch, h, r0, r1)
    x0, x1, fx = _linear_taps(cw, w, c0, c1)
    # vertical on the coarse grid (few columns), then horizontal: (ch) -> (r1 - r0) rows,
    # then (cw) -> (c1 - c0) columns
    down = bg_coarse[y0] * (np.float32(1) - fy)[:, :, None] + bg_coarse[y1] * fy[:, :, None]
    return down[:, x0] * (np.float32(1) - fx) + down[:, x1] * fx


def _checked(image: np.ndarray) -> tuple[np.ndarray, float]:
    """The frame as (H, W) or (H, W, C) with C in (1, 3), and its full-scale value."""
    arr = np.asarray(image)
    if arr.ndim == 3 and arr.shape[2] == 4:
        arr = arr[:, :, :3]
    if arr.ndim not in (2, 3) or (arr.ndim == 3 and arr.shape[2] not in (1, 3)):
        raise SegmentationError(f"unsupported image shape {arr.shape}")
    full = 65535.0 if arr.dtype == np.uint16 else (255.0 if arr.dtype == np.uint8 else 1.0)
    return arr, full


def work_stride(shape: tuple[int, ...], work_size_px: float = WORK_SIZE_PX) -> int:
    """Image pixels per working-grid pixel (the subsampling step k) for a frame shape."""
    return max(1, int(round(max(shape[0], shape[1]) / work_size_px)))


def _as_work(samples: np.ndarray, full: float) -> np.ndarray:
    out = samples.astype(np.float32)
    out *= np.float32(1.0 / full)
    return out if out.ndim == 3 else out[:, :, None]


def _reduced(image: np.ndarray, work_size_px: int) -> tuple[np.ndarray, int]:
    """The frame at the working resolution, float32 (h, w, c) in [0, 1], and its step k."""
    arr, full = _checked(image)
    H, W = arr.shape[:2]
    k = work_stride(arr.shape, work_size_px)
    small = _as_work(arr[::k, ::k], full)
    if small.shape[0] < 16 or small.shape[1] < 16:
        raise SegmentationError(f"image too small: {W}x{H}")
    return small, k


def _contrast(small: np.ndarray, bg: np.ndarray) -> np.ndarray:
    """Colour difference from the background relative to its level, 3 x 3 averaged."""
    import cv2

    c = small.shape[2]
    lum = bg[:, :, 0].copy()
    for ch in range(1, c):
        lum += bg[:, :, ch]
    inv_lum = 1.0 / np.maximum(lum * np.float32(1.0 / c), 1e-3)
    diff = small - bg
    diff = cv2.blur(diff, (3, 3))  # noise down by 3, edges barely moved at this scale
    if diff.ndim == 2:
        diff = diff[:, :, None]
    sq = diff[:, :, 0] * diff[:, :, 0]
    for ch in range(1, c):
        sq += diff[:, :, ch] * diff[:, :, ch]
    return np.sqrt(sq) * inv_lum * np.float32(1.0 / np.sqrt(c))


def _foreground(small: np.ndarray, bg: np.ndarray) -> tuple[np.ndarray, float, float]:
    """Pixels that differ from the background model: (mask uint8, noise sigma, threshold)."""
    contrast = _contrast(small, bg)
    # noise of the contrast on the background: median of a chi(c)/sqrt(c) variable
    chi_median = {1: 0.6745, 3: 0.8880}[small.shape[2]]
    sigma = float(np.median(contrast[::3, ::3])) / chi_median + 1e-4
    thr = max(MIN_CONTRAST, NOISE_SIGMAS * sigma)
    return (contrast > thr).astype(np.uint8), sigma, thr


def _dilate_sparse(mask: np.ndarray, ksize: int) -> tuple[np.ndarray, tuple[int, int, int, int]]:
    """``cv2.dilate(mask, ellipse(ksize))``, computed only around the mask's set pixels, and
    the box (y0, y1, x0, x1) outside which the result is empty.

    The same pixels (dilation is local, and outside the image nothing is set); a large
    elliptic kernel costs per pixel, and the hub's core is a small part of the object crop.
    """
    import cv2

    out = np.zeros_like(mask)
    rows = np.flatnonzero(mask.any(axis=1))
    if rows.size == 0:
        return out, (0, 0, 0, 0)
    cols = np.flatnonzero(mask.any(axis=0))
    r = ksize // 2
    y0, y1 = max(0, rows[0] - r), min(mask.shape[0], rows[-1] + r + 1)
    x0, x1 = max(0, cols[0] - r), min(mask.shape[1], cols[-1] + r + 1)
    disk = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (ksize, ksize))
    out[y0:y1, x0:x1] = cv2.dilate(mask[y0:y1, x0:x1], disk)
    return out, (int(y0), int(y1), int(x0), int(x1))


def _split_needle_hub(obj: np.ndarray) -> tuple[np.ndarray, np.ndarray, float] | str:
    """Needle and hub masks of the object crop by width (distance transform); or a reason."""
    import cv2

    dist = cv2.distanceTransform(obj, cv2.DIST_L2, 5)
    ridge = (dist >= cv2.dilate(dist, np.ones((3, 3), np.uint8))) & (dist >= 1.0)
    vals = dist[ridge]
    if vals.size < 10:
        return "no needle found (no elongated object)"
    hist = np.bincount(np.round(vals * 2).astype(int))
    r_needle = max(float(np.argmax(hist[2:]) + 2) / 2.0, 1.0)
    rho = r_needle * HUB_WIDTH_RATIO + 0.5
    core = (dist > rho).astype(np.uint8)
    ksize = 2 * int(np.ceil(rho)) + 1
    grown_core, (y0, y1, x0, x1) = _dilate_sparse(core, ksize)
    hub = grown_core & obj
    needle = obj & (1 - cv2.dilate(hub, np.ones((3, 3), np.uint8)))
    # the needle: the largest remaining component
    n2, lab2, st2, _ = cv2.connectedComponentsWithStats(needle, connectivity=8)
    if n2 <= 1:
        return "no needle found (only wide objects)"
    best = 1 + int(np.argmax(st2[1:, cv2.CC_STAT_AREA]))
    needle_crop = lab2 == best
    # the hub: the hub component that touches the needle (the largest if several)
    # (labelled within the hub's box: the same components, in the same raster order)
    hub_crop = np.zeros_like(needle_crop)
    if y1 > y0:
        _, lab3, st3, _ = cv2.connectedComponentsWithStats(hub[y0:y1, x0:x1], connectivity=8)
        ya, yb = max(0, y0 - 2), min(obj.shape[0], y1 + 2)  # the 5 x 5 dilation's reach
        xa, xb = max(0, x0 - 2), min(obj.shape[1], x1 + 2)
        grown = cv2.dilate(needle_crop[ya:yb, xa:xb].astype(np.uint8), np.ones((5, 5), np.uint8))
        grown = grown[y0 - ya : y0 - ya + (y1 - y0), x0 - xa : x0 - xa + (x1 - x0)]
        touching = np.unique(lab3[(grown > 0) & (lab3 > 0)])
        if touching.size:
            pick = touching[np.argmax(st3[touching, cv2.CC_STAT_AREA])]
            hub_crop[y0:y1, x0:x1] = lab3 == pick
    return needle_crop, hub_crop, r_needle


class OpenCVSegmenter:
    """Backlit needle and hub segmentation by background modelling and morphology."""

    name = "opencv"
    #: stateless: frames may be segmented in parallel threads
    thread_safe = True
    #: the backlight's brightness is all it reads: files are decoded to luma only
    image_need = "grey"

    def __init__(self, work_size_px: int = WORK_SIZE_PX):
        self.work_size_px = work_size_px

    def segment(self, image: np.ndarray) -> Segmentation:
        small, k = _reduced(image, self.work_size_px)
        h, w, _ = small.shape
        bg, level = fit_background(small)
        if level < 0.02 or float(small.max()) - float(small.min()) < 0.02:
            return Segmentation.rejected("blank frame (no backlight or no contrast)", (h, w))
        fg, sigma, thr = _foreground(small, bg)
        return _objects(fg, k, (0, 0), _info(sigma, thr, level))

    def segment_window(
        self,
        image: np.ndarray,
        rows: tuple[int, int],
        cols: tuple[int, int],
        threshold: float | None = None,
    ) -> Segmentation:
        """The full frame's segmentation, computed only in a window of its working grid.

        ``rows`` and ``cols`` are ``[start, stop)`` ranges of the working grid (the
        ``image[::k, ::k]`` samples, ``k`` = :func:`work_stride`). The background is fitted
        on the whole frame's coarse grid, as :meth:`segment` does, and the contrast is
        computed with a one-sample apron, so inside the window every contrast sample is the
        full frame's. ``threshold``: the foreground threshold, the ``info["window_threshold"]``
        of an earlier segmentation of the same camera (set when the contrast floor, not the
        noise, fixed it, with a margin: it is then this frame's threshold too); ``None``
        estimates this frame's noise on the whole working grid as :meth:`segment` does (exact,
        and slower). The masks keep the window's size; ``offset`` maps them into the image.
        What can differ from :meth:`segment`: objects cut by the window's edge (the caller
        checks that the needle and hub are not), and other objects outside it.
        """
        arr, full = _checked(image)
        k = work_stride(arr.shape, self.work_size_px)
        h = -(-arr.shape[0] // k)
        w = -(-arr.shape[1] // k)
        r0, r1 = max(0, int(rows[0])), min(h, int(rows[1]))
        c0, c1 = max(0, int(cols[0])), min(w, int(cols[1]))
        shape = (max(r1 - r0, 1), max(c1 - c0, 1))
        if r1 - r0 < 16 or c1 - c0 < 16 or h < 16 or w < 16:
            return Segmentation.rejected("window too small", shape)
        bg_coarse, grid, level = fit_background_grid(
            _as_work(arr[4 * k :: 8 * k, 4 * k :: 8 * k], full)
        )
        if threshold is None:  # the frame's own noise, on the whole grid
            small = _as_work(arr[::k, ::k], full)
            if level < 0.02 or float(small.max()) - float(small.min()) < 0.02:
                return Segmentation.rejected("blank frame (no backlight or no contrast)", shape)
            fg, sigma, thr = _foreground(small, upsample(bg_coarse, grid, h, w))
            return _objects(fg[r0:r1, c0:c1], k, (r0, c0), _info(sigma, thr, level))
        a0, a1 = max(0, r0 - 1), min(h, r1 + 1)  # the apron the 3 x 3 average reads
        b0, b1 = max(0, c0 - 1), min(w, c1 + 1)
        small = _as_work(arr[a0 * k : a1 * k : k, b0 * k : b1 * k : k], full)
        if level < 0.02 or float(small.max()) - float(small.min()) < 0.02:
            return Segmentation.rejected("blank frame (no backlight or no contrast)", shape)
        contrast = _contrast(small, upsample(bg_coarse, grid, h, w, (a0, a1), (b0, b1)))
        contrast = contrast[r0 - a0 : r1 - a0, c0 - b0 : c1 - b0]
        fg = (contrast > threshold).astype(np.uint8)
        info = {"threshold": float(threshold), "window_threshold": float(threshold)}
        return _objects(fg, k, (r0, c0), {**info, "background_level": level})


def _info(sigma: float, thr: float, level: float) -> dict:
    """A segmentation's diagnostics; ``window_threshold`` when the contrast floor set the
    threshold with a margin (``REUSE_MARGIN``) the frame-to-frame noise estimate stays in."""
    reusable = NOISE_SIGMAS * sigma < REUSE_MARGIN * MIN_CONTRAST
    return {
        "noise": sigma,
        "threshold": thr,
        "background_level": level,
        "window_threshold": thr if reusable else None,
    }


def _objects(fg: np.ndarray, k: int, corner: tuple[int, int], info: dict) -> Segmentation:
    """Needle and hub masks from the foreground of a working grid (or a window of it whose
    first sample is the grid's ``corner`` (row, col))."""
    import cv2

    h, w = fg.shape
    n, labels, stats, _ = cv2.connectedComponentsWithStats(fg, connectivity=8)
    if n <= 1:
        return Segmentation.rejected(
            "no needle found (nothing differs from the background)", (h, w)
        )
    # keep objects of a meaningful size, at least 15% of the largest one
    areas = stats[1:, cv2.CC_STAT_AREA]
    big = 1 + np.flatnonzero(areas >= max(12, 0.15 * areas.max()))
    if big.size == 0:
        return Segmentation.rejected("no needle found (only small specks)", (h, w))
    lut = np.zeros(n, np.uint8)
    lut[big] = 1
    # the rest works on the objects' bounding box (padded with background)
    x0 = int(stats[big, cv2.CC_STAT_LEFT].min())
    y0 = int(stats[big, cv2.CC_STAT_TOP].min())
    x1 = int((stats[big, cv2.CC_STAT_LEFT] + stats[big, cv2.CC_STAT_WIDTH]).max())
    y1 = int((stats[big, cv2.CC_STAT_TOP] + stats[big, cv2.CC_STAT_HEIGHT]).max())
    obj = np.zeros((y1 - y0 + 4, x1 - x0 + 4), np.uint8)
    obj[2:-2, 2:-2] = lut[labels[y0:y1, x0:x1]]
    split = _split_needle_hub(obj)
    if isinstance(split, str):
        return Segmentation.rejected(split, (h, w))
    needle_crop, hub_crop, r_needle = split
    needle_mask = np.zeros((h, w), bool)
    shoulder_mask = np.zeros((h, w), bool)
    needle_mask[y0:y1, x0:x1] = needle_crop[2:-2, 2:-2]
    shoulder_mask[y0:y1, x0:x1] = hub_crop[2:-2, 2:-2]
    offset = 0.0 if corner == (0, 0) else np.array([corner[1] * k, corner[0] * k], float)
    return Segmentation(
        needle_mask=needle_mask,
        shoulder_mask=shoulder_mask,
        scale=float(k),
        offset=offset,
        info={"needle_radius_px": r_needle * k, **info},
    )


@hookimpl
def rcmcal_segmenters() -> list[SegmenterSpec]:
    return [
        SegmenterSpec(
            name="opencv",
            description="classical backlit segmentation (background model + morphology), no GPU",
            factory=OpenCVSegmenter,
            requires=("cv2",),
            install_hint="pip install opencv-python-headless",
        )
    ]
