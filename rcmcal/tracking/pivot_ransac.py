"""RANSAC for the pivot fit: seeded minimal fits on 4 random poses, as many draws as the
inlier share found asks for. Units: mm.

- A sample whose 4 poses turn by less than :data:`MIN_SAMPLE_AXIS_DEG` about their weakest
  pair of axes is degenerate (a tool held still fits any tip) and left out.
- Draws come in batches, of :data:`RANSAC_BATCH` first. After each, the best inlier share ``w`` so
  far sets the draws needed for :data:`CONFIDENCE` that one sample was all inliers:
  ``log(1 - p) / log(1 - w^4)`` (Fischler and Bolles; Hartley and Zisserman, 4.7.1), capped
  at :data:`RANSAC_MAX_DRAWS`. At ``w = 0.9`` that is 7 draws, at 0.5 107, at 0.1 69,000
  (capped: the confidence reached is reported).
- A candidate's score is its poses within ``threshold_mm`` (ties: the smaller truncated cost
  ``sum min(d^2, T^2)``), over blocks of :data:`RANSAC_BLOCK` poses, so memory stays a few
  tens of MB for any number of poses; beyond :data:`RANSAC_SCORE_POSES` poses the candidates
  are ranked on an evenly spaced subset and the :data:`RANSAC_FINALISTS` best decided on every
  pose. The winner is refitted on its inliers twice (least squares).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from rcmcal.tracking.pivot_fit import MIN_POSES, axis_spread_deg, fit_pivot, residuals
from rcmcal.tracking.poses import TrackingError

RANSAC_SAMPLE = 4
#: Probability that at least one draw was all inliers, at the inlier share found.
CONFIDENCE = 0.999
#: Draws of the first batch; each next one doubles, up to :data:`RANSAC_MAX_BATCH` (few
#: large matrix products: a BLAS call costs its threads' start-up on a loaded machine).
RANSAC_BATCH = 128
RANSAC_MAX_BATCH = 2048
#: Most draws (the cap of the adaptive count): 20,000 samples of 4 poses.
RANSAC_MAX_DRAWS = 20_000
#: Smallest rotation (degrees) of a sample's 4 poses about their weakest pair of axes.
MIN_SAMPLE_AXIS_DEG = 1.0
#: Poses scored at once against 128 candidates (fewer for more): a table of 17 MB.
RANSAC_BLOCK = 16_384
#: Beyond this many poses the candidates are ranked on every k-th pose (this many), and the
#: best :data:`RANSAC_FINALISTS` are then scored on all of them (10^6 poses: ~15x less work).
RANSAC_SCORE_POSES = 65_536
RANSAC_FINALISTS = 8


@dataclass(frozen=True)
class Consensus:
    """The best minimal fit ``x = [tip, pivot]`` (mm), its inliers among ``poses``, and the
    draws it took."""

    x: np.ndarray
    inliers: int
    poses: int
    draws: int
    samples_used: int  #: draws that were not degenerate
    needed: float  #: draws the formula asks for at the share found (inf: none found)

    @property
    def share(self) -> float:
        return self.inliers / self.poses

    @property
    def confidence(self) -> float:
        """The probability that one of the draws was all inliers, at the share found."""
        return 1.0 - math.exp(self.draws * math.log1p(-min(self.share**RANSAC_SAMPLE, 1 - 1e-16)))

    def to_json(self) -> dict[str, Any]:
        return {
            "draws": self.draws,
            "samples_used": self.samples_used,
            "draws_needed": None if math.isinf(self.needed) else int(self.needed),
            "capped": self.needed > self.draws,
            "inlier_share": round(self.share, 4),
            "confidence": round(self.confidence, 6),
            "target_confidence": CONFIDENCE,
        }


def draws_needed(share: float, confidence: float = CONFIDENCE) -> float:
    """Draws of :data:`RANSAC_SAMPLE` poses for ``confidence`` that one was all inliers, at an
    inlier ``share`` (inf at 0)."""
    good = share**RANSAC_SAMPLE
    if good >= 1.0:
        return 1.0
    if good <= 0.0:
        return math.inf
    return float(math.ceil(math.log(1.0 - confidence) / math.log1p(-good)))


def _samples(n: int, count: int, rng: np.random.Generator) -> np.ndarray:
    """(count, RANSAC_SAMPLE) indices, distinct within each row."""
    picks = rng.integers(0, n, (count, RANSAC_SAMPLE))
    while True:
        ordered = np.sort(picks, axis=1)
        repeated = np.any(ordered[:, 1:] == ordered[:, :-1], axis=1)
        if not repeated.any():
            return picks
        picks[repeated] = rng.integers(0, n, (int(repeated.sum()), RANSAC_SAMPLE))


def _minimal_fits(rotations: np.ndarray, translations: np.ndarray, picks: np.ndarray) -> np.ndarray:
    """(K, 6) ``[tip, pivot]`` of each sample of poses, degenerate samples left out."""
    r, t = rotations[picks], translations[picks]  # (K, 4, 3, 3), (K, 4, 3)
    k = len(picks)
    stacked = r.reshape(k, 3 * RANSAC_SAMPLE, 3)
    sum_r = r.sum(axis=1)
    lhs = np.zeros((k, 6, 6))
    lhs[:, :3, :3] = np.matmul(np.transpose(stacked, (0, 2, 1)), stacked)
    lhs[:, 3:, 3:] = RANSAC_SAMPLE * np.eye(3)
    lhs[:, :3, 3:] = -np.transpose(sum_r, (0, 2, 1))
    lhs[:, 3:, :3] = -sum_r
    rhs = np.concatenate([-np.einsum("knji,knj->ki", r, t), t.sum(axis=1)], axis=1)
    good = (np.abs(np.linalg.det(lhs)) > 1e-9) & (axis_spread_deg(r) >= MIN_SAMPLE_AXIS_DEG)
    if not good.any():
        return np.empty((0, 6))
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


def _scores(
    rotations: np.ndarray,
    translations: np.ndarray,
    x: np.ndarray,
    limit: float,
    features: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Per candidate ``[tip, pivot]``: the poses within ``sqrt(limit)`` mm, and the truncated
    cost ``sum min(d^2, limit)`` (mm^2), over blocks of :data:`RANSAC_BLOCK` poses
    (``features``: the poses' :func:`_pose_features`, when computed once for many batches).
    ``|R_n tip_k + t_n - pivot_k|^2`` is expanded into one matrix product (no (N, 3, K)
    temporary): ``|tip|^2 + |p|^2 + |t|^2 - 2 p . t + 2 tip . R^T t - 2 vec(p tip^T) .
    vec(R)``."""
    inliers, cost = np.zeros(len(x), np.int64), np.zeros(len(x))
    weights = _candidate_weights(x)
    size = max(RANSAC_BLOCK * RANSAC_BATCH // max(len(x), 1), 1)  # tables of 17 MB at most
    for start in range(0, len(rotations), size):
        block = slice(start, start + size)
        if features is None:
            table = _pose_features(rotations[block], translations[block])
        else:
            table = features[block]
        d2 = np.maximum(weights @ table.T, 0.0)
        inliers += np.count_nonzero(d2 < limit, axis=1)
        cost += np.minimum(d2, limit).sum(axis=1)
    return inliers, cost


def consensus(
    rotations: np.ndarray,
    translations: np.ndarray,
    threshold_mm: float,
    seed: int,
    max_draws: int = RANSAC_MAX_DRAWS,
) -> Consensus | None:
    """The best minimal fit (see the module docstring); None when every sample drawn was
    degenerate."""
    n = len(rotations)
    rng = np.random.default_rng(seed)
    limit = threshold_mm * threshold_mm
    every = slice(None)
    if n > RANSAC_SCORE_POSES:  # rank on every k-th pose, decide on all
        every = slice(None, None, -(-n // RANSAC_SCORE_POSES))
    ranked_r, ranked_t = rotations[every], translations[every]
    features = _pose_features(ranked_r, ranked_t)  # at most 65,536 x 17: 9 MB
    fits, counts, costs = [], [], []
    drawn, usable, best, needed = 0, 0, 0, math.inf
    batch = RANSAC_BATCH
    while drawn < min(needed, max_draws):
        picks = _samples(n, int(min(batch, max_draws - drawn, needed - drawn)), rng)
        batch = min(2 * batch, RANSAC_MAX_BATCH)
        drawn += len(picks)
        x = _minimal_fits(rotations, translations, picks)
        if not len(x):
            continue
        usable += len(x)
        inliers, cost = _scores(ranked_r, ranked_t, x, limit, features)
        fits.append(x), counts.append(inliers), costs.append(cost)
        best = max(best, int(inliers.max()))
        needed = draws_needed(best / len(ranked_r))
    if not fits:
        return None
    x, inliers, cost = np.concatenate(fits), np.concatenate(counts), np.concatenate(costs)
    order = np.lexsort((cost, -inliers))
    if every != slice(None):
        x = x[order[:RANSAC_FINALISTS]]
        inliers, cost = _scores(rotations, translations, x, limit)
        order = np.lexsort((cost, -inliers))
    return Consensus(x[order[0]], int(inliers[order[0]]), n, drawn, usable, needed)


def within(rotations: np.ndarray, translations: np.ndarray, x: np.ndarray, threshold_mm: float):  # noqa: ANN201
    """The boolean mask of the poses within ``threshold_mm`` of ``x = [tip, pivot]``."""
    r = residuals(rotations, translations, x)
    return np.einsum("ni,ni->n", r, r) < threshold_mm * threshold_mm


def ransac(
    rotations: np.ndarray, translations: np.ndarray, threshold_mm: float, seed: int
) -> tuple[np.ndarray, Consensus]:
    """The inlier mask of the best minimal fit, refitted on its inliers twice, and the
    consensus; refuses data whose every sample was degenerate."""
    found = consensus(rotations, translations, threshold_mm, seed)
    if found is None:
        raise TrackingError(
            f"RANSAC: none of the {RANSAC_MAX_DRAWS} samples of {RANSAC_SAMPLE} poses turned by "
            f"{MIN_SAMPLE_AXIS_DEG:g} deg about two axes: the poses hardly turn apart from a few"
        )
    used = within(rotations, translations, found.x, threshold_mm)
    for _ in range(2):  # refit on the inliers, then take those of the refit
        if used.sum() < MIN_POSES:
            break
        x, _ = fit_pivot(rotations[used], translations[used])
        used = within(rotations, translations, x, threshold_mm)
    return used, found
