"""Pivot calibration of a tracked tool's tip: the tip in the marker frame and the pivot point in
the tracker frame, by linear least squares over the poses (``R_i tip + t_i = pivot``).

Units: millimetres (the poses' translations), degrees for the orientation spread.

- Residual of pose ``i``: ``|R_i tip + t_i - pivot|``; the RMS residual is the square root of
  the mean of the squared residual components (3 per pose).
- Uncertainty: the least-squares covariance ``s^2 (A^T A)^-1`` with ``s^2`` the residual sum of
  squares over ``3N - 6`` degrees of freedom (exact for isotropic noise on the translations).
- Orientation spread: the largest angle between a pose's orientation and the mean orientation.
- ``ransac``: seeded; minimal fits on 4 random poses, the one with most poses within
  ``threshold_mm`` wins (ties: the smaller residual), refitted on its inliers; the rest are
  reported as outliers. The candidates are scored over blocks of :data:`RANSAC_BLOCK` poses,
  so its memory stays a few tens of MB for any number of poses; beyond
  :data:`RANSAC_SCORE_POSES` poses they are ranked on an evenly spaced subset first and the
  finalists decided on every pose.

Degenerate data is refused in one line (:class:`~rcmcal.tracking.poses.TrackingError`): fewer
than :data:`MIN_POSES` poses, too little rotation, rotation about one axis only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from rcmcal.tracking.poses import PoseSeries, TrackingError

MIN_POSES = 4
#: Smallest orientation spread accepted (largest angle from the mean orientation), degrees.
MIN_SPREAD_DEG = 5.0
#: Smallest RMS rotation about the weakest pair of axes, degrees (below: one-axis rotation).
MIN_AXIS_SPREAD_DEG = 1.0
RANSAC_SAMPLE = 4
RANSAC_ITERATIONS = 200
DEFAULT_THRESHOLD_MM = 1.0
#: Poses scored at once against every RANSAC candidate: a (200, 16384) table of 26 MB.
RANSAC_BLOCK = 16_384
#: Beyond this many poses the candidates are ranked on every k-th pose (this many), and the
#: best :data:`RANSAC_FINALISTS` are then scored on all of them (10^6 poses: ~15x less work).
RANSAC_SCORE_POSES = 65_536
RANSAC_FINALISTS = 8
METHODS = ("lsq", "ransac")


@dataclass(frozen=True)
class PivotResult:
    """A pivot calibration (mm, degrees); ``residuals_mm`` and ``outliers`` cover every pose
    given, ``rms_mm`` the poses used."""

    tip_in_marker_mm: np.ndarray
    tip_std_mm: np.ndarray
    pivot_in_tracker_mm: np.ndarray
    pivot_std_mm: np.ndarray
    rms_mm: float
    residuals_mm: np.ndarray
    rotation_spread_deg: float
    used: np.ndarray  #: boolean mask of the poses used
    labels: tuple[str, ...]
    method: str = "lsq"
    threshold_mm: float | None = None
    skipped: int = 0
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def outliers(self) -> list[dict[str, Any]]:
        return [
            {"index": int(i), "pose": self.labels[i], "residual_mm": float(self.residuals_mm[i])}
            for i in np.flatnonzero(~self.used)
        ]

    def to_json(self) -> dict[str, Any]:
        """``rcmcal pivot --json``'s document."""
        return {
            "tip_in_marker_mm": self.tip_in_marker_mm.tolist(),
            "tip_std_mm": self.tip_std_mm.tolist(),
            "pivot_in_tracker_mm": self.pivot_in_tracker_mm.tolist(),
            "pivot_std_mm": self.pivot_std_mm.tolist(),
            "rms_mm": float(self.rms_mm),
            "residuals_mm": self.residuals_mm.tolist(),
            "rotation_spread_deg": float(self.rotation_spread_deg),
            "poses_used": int(self.used.sum()),
            "poses": int(len(self.used)),
            "frames_skipped": int(self.skipped),
            "outliers": self.outliers,
            "method": self.method,
            "threshold_mm": self.threshold_mm,
            **self.extra,
        }


def mean_rotation(rotations: np.ndarray) -> np.ndarray:
    """The chordal mean of (N, 3, 3) rotations: the rotation nearest to their sum."""
    u, _, vt = np.linalg.svd(rotations.sum(axis=0))
    return u @ np.diag([1.0, 1.0, np.linalg.det(u @ vt)]) @ vt


def rotation_spread_deg(rotations: np.ndarray) -> float:
    """The largest angle (degrees) between a rotation and the mean rotation."""
    mean = mean_rotation(rotations)
    cosines = (np.einsum("ij,nij->n", mean, rotations) - 1.0) / 2.0
    return float(np.degrees(np.arccos(np.clip(cosines, -1.0, 1.0)).max()))


def _normal_equations(rotations: np.ndarray, translations: np.ndarray) -> tuple:
    """``A^T A`` (6, 6) and ``A^T b`` (6,) of ``[R_i, -I] [tip; pivot] = -t_i``."""
    n = len(rotations)
    sum_r = rotations.sum(axis=0)
    lhs = np.zeros((6, 6))
    lhs[:3, :3] = n * np.eye(3)
    lhs[:3, 3:] = -sum_r.T
    lhs[3:, :3] = -sum_r
    lhs[3:, 3:] = n * np.eye(3)
    rhs = np.concatenate([-np.einsum("nji,nj->i", rotations, translations), translations.sum(0)])
    return lhs, rhs


def _residuals(rotations: np.ndarray, translations: np.ndarray, x: np.ndarray) -> np.ndarray:
    return np.einsum("nij,j->ni", rotations, x[:3]) + translations - x[3:]


def check_rotation(rotations: np.ndarray) -> float:
    """The orientation spread (degrees); refuses too little rotation or one axis only."""
    spread = rotation_spread_deg(rotations)
    if spread < MIN_SPREAD_DEG:
        raise TrackingError(
            f"too little rotation: the orientations spread {spread:.2f} deg from their mean "
            f"(at least {MIN_SPREAD_DEG:g} deg needed); pivot the tool further"
        )
    mean = rotations.mean(axis=0)
    weakest = np.linalg.eigvalsh(np.eye(3) - mean.T @ mean)[0]
    axis_deg = math.degrees(math.sqrt(max(weakest, 0.0)))
    if axis_deg < MIN_AXIS_SPREAD_DEG:
        raise TrackingError(
            f"the tool turned about one axis only ({axis_deg:.2f} deg about the others, at "
            f"least {MIN_AXIS_SPREAD_DEG:g} needed): the tip along that axis is undetermined; "
            "pivot it in two directions"
        )
    return spread


def fit_pivot(rotations: np.ndarray, translations: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares ``[tip, pivot]`` (6,) and its covariance (6, 6), mm."""
    lhs, rhs = _normal_equations(rotations, translations)
    x = np.linalg.solve(lhs, rhs)
    r = _residuals(rotations, translations, x)
    dof = max(3 * len(rotations) - 6, 1)
    covariance = float(np.sum(r * r)) / dof * np.linalg.inv(lhs)
    return x, covariance


def _samples(n: int, rng: np.random.Generator) -> np.ndarray:
    """(RANSAC_ITERATIONS, RANSAC_SAMPLE) indices, distinct within each row."""
    picks = rng.integers(0, n, (RANSAC_ITERATIONS, RANSAC_SAMPLE))
    while True:
        ordered = np.sort(picks, axis=1)
        repeated = np.any(ordered[:, 1:] == ordered[:, :-1], axis=1)
        if not repeated.any():
            return picks
        picks[repeated] = rng.integers(0, n, (int(repeated.sum()), RANSAC_SAMPLE))


def _minimal_fits(rotations: np.ndarray, translations: np.ndarray, picks: np.ndarray) -> np.ndarray:
    """(K, 6) ``[tip, pivot]`` of each sample of poses (degenerate samples left out)."""
    r, t = rotations[picks], translations[picks]  # (K, 4, 3, 3), (K, 4, 3)
    lhs = np.zeros((len(picks), 6, 6))
    sum_r = r.sum(axis=1)
    lhs[:, :3, :3] = lhs[:, 3:, 3:] = RANSAC_SAMPLE * np.eye(3)
    lhs[:, :3, 3:] = -np.transpose(sum_r, (0, 2, 1))
    lhs[:, 3:, :3] = -sum_r
    rhs = np.concatenate([-np.einsum("knji,knj->ki", r, t), t.sum(axis=1)], axis=1)
    good = np.abs(np.linalg.det(lhs)) > 1e-9
    if not good.any():
        raise TrackingError("RANSAC: every sample of 4 poses was degenerate")
    return np.linalg.solve(lhs[good], rhs[good][..., None])[..., 0]


def _pose_features(rotations: np.ndarray, translations: np.ndarray) -> np.ndarray:
    """(N, 17) ``[1, |t|^2, t, R^T t, vec(R)]`` of each pose (see :func:`_squared_distances`)."""
    n = len(rotations)
    features = np.empty((n, 17))
    features[:, 0] = 1.0
    features[:, 1] = np.einsum("ni,ni->n", translations, translations)
    features[:, 2:5] = translations
    features[:, 5:8] = np.einsum("nji,nj->ni", rotations, translations)
    features[:, 8:17] = rotations.reshape(n, 9)
    return features


def _candidate_weights(x: np.ndarray) -> np.ndarray:
    """(K, 17) weights of each candidate ``[tip, pivot]`` against :func:`_pose_features`."""
    tips, pivots = x[:, :3], x[:, 3:]
    weights = np.empty((len(x), 17))
    weights[:, 0] = (tips * tips).sum(axis=1) + (pivots * pivots).sum(axis=1)
    weights[:, 1] = 1.0
    weights[:, 2:5] = -2.0 * pivots
    weights[:, 5:8] = 2.0 * tips
    weights[:, 8:17] = -2.0 * np.einsum("ki,kj->kij", pivots, tips).reshape(len(x), 9)
    return weights


def _squared_distances(
    rotations: np.ndarray, translations: np.ndarray, x: np.ndarray
) -> np.ndarray:
    """(K, N) ``|R_n tip_k + t_n - pivot_k|^2``, expanded into one matrix product (no
    (N, 3, K) temporary): ``|tip|^2 + |p|^2 + |t|^2 - 2 p . t + 2 tip . R^T t
    - 2 vec(p tip^T) . vec(R)``."""
    d2 = _candidate_weights(x) @ _pose_features(rotations, translations).T
    return np.maximum(d2, 0.0)


def _ransac_inliers(
    rotations: np.ndarray, translations: np.ndarray, threshold_mm: float, seed: int
) -> np.ndarray:
    """The inlier mask of the best minimal fit (see the module docstring)."""
    rng = np.random.default_rng(seed)
    x = _minimal_fits(rotations, translations, _samples(len(rotations), rng))
    limit = threshold_mm * threshold_mm
    candidates = np.arange(len(x))
    if len(rotations) > RANSAC_SCORE_POSES:  # rank on every k-th pose, decide on all
        every = slice(None, None, -(-len(rotations) // RANSAC_SCORE_POSES))
        inliers, cost = _scores(rotations[every], translations[every], x, limit)
        candidates = np.lexsort((cost, -inliers))[:RANSAC_FINALISTS]
    inliers, cost = _scores(rotations, translations, x[candidates], limit)
    best = x[candidates[int(np.lexsort((cost, -inliers))[0])]]
    r = _residuals(rotations, translations, best)
    return np.einsum("ni,ni->n", r, r) < limit


def _scores(
    rotations: np.ndarray, translations: np.ndarray, x: np.ndarray, limit: float
) -> tuple[np.ndarray, np.ndarray]:
    """Per candidate ``[tip, pivot]``: the poses within ``sqrt(limit)`` mm, and the truncated
    cost ``sum min(d^2, limit)`` (mm^2), over blocks of :data:`RANSAC_BLOCK` poses."""
    inliers, cost = np.zeros(len(x), np.int64), np.zeros(len(x))
    for start in range(0, len(rotations), RANSAC_BLOCK):
        block = slice(start, start + RANSAC_BLOCK)
        d2 = _squared_distances(rotations[block], translations[block], x)
        inliers += np.count_nonzero(d2 < limit, axis=1)
        cost += np.minimum(d2, limit).sum(axis=1)
    return inliers, cost


def pivot_calibration(
    poses: PoseSeries,
    method: str = "lsq",
    threshold_mm: float = DEFAULT_THRESHOLD_MM,
    seed: int = 0,
) -> PivotResult:
    """Pivot calibration of ``poses`` (see the module docstring)."""
    if method not in METHODS:
        raise TrackingError(f"unknown pivot method {method!r} (methods: {', '.join(METHODS)})")
    if len(poses) < MIN_POSES:
        raise TrackingError(f"{len(poses)} poses: a pivot calibration needs at least {MIN_POSES}")
    if not (math.isfinite(threshold_mm) and threshold_mm > 0):
        raise TrackingError(
            f"the RANSAC threshold must be a positive number of mm, got {threshold_mm}"
        )
    rotations, translations = poses.rotations, poses.translations
    spread = check_rotation(rotations)
    used = np.ones(len(poses), bool)
    if method == "ransac":
        used = _ransac_inliers(rotations, translations, threshold_mm, seed)
        for _ in range(2):  # refit on the inliers, then take those of the refit
            if used.sum() < MIN_POSES:
                break
            x, _ = fit_pivot(rotations[used], translations[used])
            used = np.linalg.norm(_residuals(rotations, translations, x), axis=1) < threshold_mm
        if used.sum() < MIN_POSES:
            raise TrackingError(
                f"RANSAC: only {int(used.sum())} poses lie within {threshold_mm:g} mm of a pivot; "
                "raise --threshold-mm"
            )
        check_rotation(rotations[used])
    x, covariance = fit_pivot(rotations[used], translations[used])
    residuals = _residuals(rotations, translations, x)
    std = np.sqrt(np.clip(np.diag(covariance), 0.0, None))
    return PivotResult(
        tip_in_marker_mm=x[:3],
        tip_std_mm=std[:3],
        pivot_in_tracker_mm=x[3:],
        pivot_std_mm=std[3:],
        rms_mm=float(np.sqrt(np.mean(residuals[used] ** 2))),
        residuals_mm=np.linalg.norm(residuals, axis=1),
        rotation_spread_deg=spread,
        used=used,
        labels=poses.labels,
        method=method,
        threshold_mm=threshold_mm if method == "ransac" else None,
        skipped=poses.skipped,
    )
