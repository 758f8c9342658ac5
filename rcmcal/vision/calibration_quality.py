"""How well a camera calibration is determined: standard deviations, weak quantities, bad views.

- ``intrinsics_std``: one standard deviation of ``fx``, ``fy``, ``cx``, ``cy`` (px) and of each
  distortion coefficient (unitless), from the calibration's own covariance (OpenCV's
  ``calibrateCameraExtended``: the Jacobian at the solution, scaled by the residual variance).
  A coefficient the chosen lens model fixes has a deviation of 0.
- :func:`weak_warnings`: a quantity whose deviation is large for what it is used for (the
  principal point of a narrow lens, the focal length), with the views that would help: more
  tilt between views, or the board in the frame's corners.
- :func:`outlier_views`: views whose RMS is far above the others' (a few bad corners).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

#: Names of OpenCV's first intrinsic deviations, in its order.
INTRINSIC_NAMES = ("fx", "fy", "cx", "cy")
DIST_NAMES = ("k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6")
#: Principal point weakly determined: one sigma above this fraction of the longer image side.
WEAK_CENTRE_FRACTION = 0.0015
#: Focal length weakly determined: one sigma above this fraction of itself.
WEAK_FOCAL_FRACTION = 0.0007
#: Tilt spread (deg) below which more tilt is the advice.
GOOD_TILT_DEG = 35.0
#: A view is flagged when its RMS exceeds this many times the median of the others (and
#: :data:`OUTLIER_FLOOR_PX`).
OUTLIER_FACTOR = 3.0
OUTLIER_FLOOR_PX = 0.1


def intrinsics_std(std: np.ndarray, n_dist: int) -> dict[str, float]:
    """Name -> one sigma, from OpenCV's ``stdDeviationsIntrinsics`` (fx fy cx cy k1 k2 p1 p2
    k3 ...) for a distortion vector of ``n_dist`` coefficients."""
    s = np.asarray(std, float).ravel()
    names = INTRINSIC_NAMES + DIST_NAMES[:n_dist]
    return {name: float(s[i]) if i < s.size else 0.0 for i, name in enumerate(names)}


def tilt_spread_deg(rvecs: Sequence[np.ndarray]) -> float:
    """Largest angle between two views' board normals (degrees)."""
    import cv2

    normals = np.array([cv2.Rodrigues(np.asarray(r, float))[0][:, 2] for r in rvecs])
    cosines = np.clip(np.abs(normals @ normals.T), 0.0, 1.0)
    return float(np.rad2deg(np.arccos(cosines.min())))


def corner_coverage(image_points: Sequence[np.ndarray], size: tuple[int, int]) -> list[str]:
    """The frame's corner regions (outer ninths) that no board corner reaches."""
    w, h = size
    pts = np.concatenate([np.asarray(p, float).reshape(-1, 2) for p in image_points])
    col = np.clip((pts[:, 0] * 3 // w).astype(int), 0, 2)
    row = np.clip((pts[:, 1] * 3 // h).astype(int), 0, 2)
    seen = set(zip(row.tolist(), col.tolist()))
    names = {(0, 0): "top left", (0, 2): "top right", (2, 0): "bottom left", (2, 2): "bottom right"}
    return [name for cell, name in names.items() if cell not in seen]


def weak_warnings(
    std: dict[str, float],
    K: np.ndarray,
    size: tuple[int, int],
    rvecs: Sequence[np.ndarray],
    image_points: Sequence[np.ndarray],
) -> list[str]:
    """Warnings for weakly determined quantities, naming the views that would help."""
    side = max(size)
    weak = []
    if max(std["cx"], std["cy"]) > WEAK_CENTRE_FRACTION * side:
        weak.append(f"the principal point (+- {std['cx']:.1f}, {std['cy']:.1f} px)")
    f = 0.5 * (K[0, 0] + K[1, 1])
    if max(std["fx"], std["fy"]) > WEAK_FOCAL_FRACTION * f:
        rel = 100 * max(std["fx"], std["fy"]) / f
        weak.append(f"the focal length (+- {rel:.2f} %)")
    if not weak:
        return []
    advice = []
    spread = tilt_spread_deg(rvecs)
    if spread < GOOD_TILT_DEG:
        advice.append(f"views with more tilt (now {spread:.0f} deg between views at most)")
    missing = corner_coverage(image_points, size)
    if missing:
        advice.append("the board in the frame's corners (none in the " + ", ".join(missing) + ")")
    if not advice:
        advice.append("more views, tilted and spread over the frame")
    return [" and ".join(weak) + " weakly determined by these views; add " + " and ".join(advice)]


def outlier_views(per_view_rms: Sequence[float]) -> list[int]:
    """Indices of views whose RMS (px) is far above the median of the others."""
    rms = np.asarray(per_view_rms, float)
    flagged = []
    for i, r in enumerate(rms):
        others = np.delete(rms, i)
        if others.size and r > max(OUTLIER_FACTOR * float(np.median(others)), OUTLIER_FLOOR_PX):
            flagged.append(i)
    return flagged
