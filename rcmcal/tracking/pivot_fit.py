"""The linear algebra of a pivot calibration (``R_i tip + t_i = pivot``): the rotation blocks
orthonormalised, the exact least-squares fit, the rotation checks. Units: mm, degrees.

- :func:`orthonormalise`: each rotation block replaced by the nearest rotation (its orthogonal
  polar factor). Trackers and PLUS write blocks with ``|R^T R - I|`` up to a few 1e-4; the
  fit on the blocks as written moves the tip by up to ``|R^T R - I| |tip|`` per pose.
- :func:`fit_pivot`: the least-squares ``[tip, pivot]`` from the exact normal equations
  ``A^T A x = A^T b`` of ``[R_i, -I] [tip; pivot] = -t_i`` (no orthonormality assumed) and
  the covariance ``s^2 (A^T A)^-1``, ``s^2`` the residual sum of squares over ``3N - 6``.
- :func:`check_rotation`: the orientation spread (largest angle from the mean orientation) and
  the rotation about the weakest pair of axes, each refused below its minimum.
"""

from __future__ import annotations

import numpy as np

from rcmcal.tracking.poses import TrackingError

MIN_POSES = 4
#: Smallest orientation spread accepted (largest angle from the mean orientation), degrees.
MIN_SPREAD_DEG = 5.0
#: Smallest RMS rotation about the weakest pair of axes, degrees (below: one-axis rotation).
MIN_AXIS_SPREAD_DEG = 1.0
#: Largest ``|R^T R - I|`` left after :func:`orthonormalise` (rounding).
ORTHONORMAL_TOLERANCE = 1e-13
#: Newton-Schulz steps at most: the readers accept ``|R^T R - I| <= 1e-3``, and each step
#: squares the deviation (1e-3, 1e-6, 1e-12, rounding).
ORTHONORMALISE_STEPS = 6


def _largest_deviation(r: np.ndarray) -> float:
    """The largest ``|R^T R - I|`` entry of (N, 3, 3) blocks, from the 6 distinct entries as
    column dot products (no (N, 3, 3) temporary: a million poses in tens of ms)."""
    if not len(r):
        return 0.0
    largest = 0.0
    for i in range(3):
        for k in range(i, 3):
            entry = np.einsum("nj,nj->n", r[:, :, i], r[:, :, k])
            largest = max(largest, float(np.max(np.abs(entry - (1.0 if i == k else 0.0)))))
    return largest


def orthonormalise(rotations: np.ndarray) -> tuple[np.ndarray, float]:
    """The nearest rotations to (N, 3, 3) near-rotation blocks, and the largest ``|R^T R - I|``
    (any entry) of the blocks as given. Newton-Schulz: ``R <- R (3 I - R^T R) / 2`` converges
    quadratically to the orthogonal polar factor while ``|R^T R - I| < 1``."""
    r = np.asarray(rotations, float)
    deviation = left = _largest_deviation(r)
    for _ in range(ORTHONORMALISE_STEPS):
        if left <= ORTHONORMAL_TOLERANCE:
            break
        r = 0.5 * np.einsum("nij,njk->nik", r, 3.0 * np.eye(3) - np.einsum("nji,njk->nik", r, r))
        left = _largest_deviation(r)
    return r, deviation


def normal_equations(rotations: np.ndarray, translations: np.ndarray) -> tuple:
    """``A^T A`` (6, 6) and ``A^T b`` (6,) of ``[R_i, -I] [tip; pivot] = -t_i``, exactly."""
    n = len(rotations)
    stacked = rotations.reshape(3 * n, 3)  # the rows of every block: sum R^T R = S^T S
    sum_r = rotations.sum(axis=0)
    lhs = np.zeros((6, 6))
    lhs[:3, :3] = stacked.T @ stacked
    lhs[:3, 3:] = -sum_r.T
    lhs[3:, :3] = -sum_r
    lhs[3:, 3:] = n * np.eye(3)
    rhs = np.concatenate([-(stacked.T @ translations.reshape(3 * n)), translations.sum(0)])
    return lhs, rhs


def residuals(rotations: np.ndarray, translations: np.ndarray, x: np.ndarray) -> np.ndarray:
    """(N, 3) ``R_i tip + t_i - pivot`` (mm) of ``x = [tip, pivot]``."""
    return np.einsum("nij,j->ni", rotations, x[:3]) + translations - x[3:]


def fit_pivot(rotations: np.ndarray, translations: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares ``[tip, pivot]`` (6,) and its covariance (6, 6), mm."""
    lhs, rhs = normal_equations(rotations, translations)
    x = np.linalg.solve(lhs, rhs)
    r = residuals(rotations, translations, x)
    dof = max(3 * len(rotations) - 6, 1)
    covariance = float(np.sum(r * r)) / dof * np.linalg.inv(lhs)
    return x, covariance


def mean_rotation(rotations: np.ndarray) -> np.ndarray:
    """The chordal mean of (N, 3, 3) rotations: the rotation nearest to their sum."""
    u, _, vt = np.linalg.svd(rotations.sum(axis=0))
    return u @ np.diag([1.0, 1.0, np.linalg.det(u @ vt)]) @ vt


def rotation_spread_deg(rotations: np.ndarray) -> float:
    """The largest angle (degrees) between a rotation and the mean rotation."""
    mean = mean_rotation(rotations)
    cosines = (np.einsum("ij,nij->n", mean, rotations) - 1.0) / 2.0
    return float(np.degrees(np.arccos(np.clip(cosines, -1.0, 1.0)).max()))


def axis_spread_deg(rotations: np.ndarray) -> np.ndarray:
    """The RMS rotation (degrees) about the weakest pair of axes of (..., N, 3, 3) rotations:
    ``sqrt`` of the smallest eigenvalue of ``I - M^T M``, ``M`` their mean matrix (about 0 for
    rotations about one axis only)."""
    mean = rotations.mean(axis=-3)
    weakest = np.linalg.eigvalsh(np.eye(3) - np.swapaxes(mean, -1, -2) @ mean)[..., 0]
    return np.degrees(np.sqrt(np.maximum(weakest, 0.0)))


def check_rotation(rotations: np.ndarray, which: str = "") -> float:
    """The orientation spread (degrees); refuses too little rotation or one axis only.
    ``which`` opens the message (which poses, when not all)."""
    spread = rotation_spread_deg(rotations)
    if spread < MIN_SPREAD_DEG:
        raise TrackingError(
            f"{which}too little rotation: the orientations spread {spread:.2f} deg from their "
            f"mean (at least {MIN_SPREAD_DEG:g} deg needed); pivot the tool further"
        )
    axis_deg = float(axis_spread_deg(rotations))
    if axis_deg < MIN_AXIS_SPREAD_DEG:
        raise TrackingError(
            f"{which}the tool turned about one axis only ({axis_deg:.2f} deg about the others, "
            f"at least {MIN_AXIS_SPREAD_DEG:g} needed): the tip along that axis is undetermined; "
            "pivot it in two directions"
        )
    return spread


def pivots(rotations: np.ndarray) -> bool:
    """Whether poses turned enough, about two axes, for :func:`check_rotation`."""
    return (
        len(rotations) >= MIN_POSES
        and rotation_spread_deg(rotations) >= MIN_SPREAD_DEG
        and float(axis_spread_deg(rotations)) >= MIN_AXIS_SPREAD_DEG
    )


def motion_mm(translations: np.ndarray) -> float:
    """The RMS component (mm) of the translations about their mean: the tool's motion, on the
    scale of ``rms_mm``."""
    return float(np.sqrt(np.mean((translations - translations.mean(axis=0)) ** 2)))
