"""Raster helpers shared by the needle and the checkerboard renderers.

Anti-aliased coverage of a pixel by an edge, quantisation to 8- or 16-bit samples, and the
ideal (undistorted) ray of every pixel of a camera, cached, so that a lens's distortion is
applied exactly: each pixel is traced back through it.
"""

from __future__ import annotations

import numpy as np

from rcmcal.vision.camera import Camera, undistort_points


def coverage(dist_px: np.ndarray) -> np.ndarray:
    """Coverage of a pixel by a half-plane at signed distance ``dist_px`` (inside positive)."""
    return np.clip(dist_px + 0.5, 0.0, 1.0)


def to_samples(image: np.ndarray, bit_depth: int) -> np.ndarray:
    """``image`` (fractions of the full scale) as uint8 or uint16 samples, rounded, clipped."""
    full = 255.0 if bit_depth == 8 else 65535.0
    out = np.clip(image * full + 0.5, 0, full)
    return out.astype(np.uint8 if bit_depth == 8 else np.uint16)


class IdealGridCache:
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


IDEAL_GRID = IdealGridCache()


def distort_ideal(camera: Camera, ideal_px: np.ndarray) -> np.ndarray:
    """Distorted pixel coordinates of ideal ones (same K)."""
    from rcmcal.vision.camera import distort_normalized

    Kinv = np.linalg.inv(camera.K)
    xn = np.asarray(ideal_px, float) @ Kinv[:2, :2].T + Kinv[:2, 2]
    xd, yd = distort_normalized(xn[:, 0], xn[:, 1], camera.dist)
    K = camera.K
    return np.stack([K[0, 0] * xd + K[0, 1] * yd + K[0, 2], K[1, 1] * yd + K[1, 2]], axis=1)
