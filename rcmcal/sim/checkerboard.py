"""Synthetic checkerboard frames (camera calibration): board poses facing a camera, and the
board seen through the camera's lens, anti-aliased. Lengths in metres, board coordinates with
the origin at the first inner corner (OpenCV's convention)."""

from __future__ import annotations

import numpy as np

from rcmcal.sim.raster import IDEAL_GRID, coverage, to_samples
from rcmcal.vision.camera import Camera, CameraModelError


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
        xn_all, yn_all = IDEAL_GRID.get(camera)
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
    return to_samples(val, 8)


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
        coverage((bx + square_m) / px)
        * coverage((cols * square_m - bx) / px)
        * coverage((by + square_m) / px)
        * coverage((rows * square_m - by) / px)
    )
    white, black, paper = 0.85, 0.08, 0.85
    val = paper * (1 - inside) + inside * (black + (white - black) * checker)
    border = (
        coverage((bx + 2.5 * square_m) / px)
        * coverage(((cols + 1.5) * square_m - bx) / px)
        * coverage((by + 2.5 * square_m) / px)
        * coverage(((rows + 1.5) * square_m - by) / px)
    )
    val = 0.45 * (1 - border) + border * val
    return np.where(lam > 0, val, 0.45).astype(np.float32)
