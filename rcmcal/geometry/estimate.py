"""The RCM estimator: pure functions on 2-D needle observations in one working plane.

One estimator, two sources: the analyzer feeds it exact geometry projected into the plane,
the image pipeline feeds it per-frame measurements. Inputs are in any one length unit (metres
in the analyzer, millimetres or pixels from images); results keep that unit, angles in radians.

Coordinates are a right-handed 2-D frame of the plane (first axis x second axis = plane
normal). Image pipelines must flip the image's downward v axis to keep that handedness,
otherwise the sign of the deviation flips.

The method (paper Eq. 3-6; docs/analysis.md, Method step 4):

- RCM point: the least-squares nearest point to all needle center lines (Eq. 3).
- RCM distance from the tip: needle length minus the mean distance from the shoulder point to
  the RCM point along the needle (Eq. 4).
- Radial deviation: the shoulder trajectory is fitted by a polynomial in the needle angle; its
  tangent at the middle of the sweep is compared with the perpendicular to the line from the
  shoulder point to the RCM point (Eq. 5, 6). Signed: positive when the tangent turns
  counter-clockwise (about the plane normal) from the ideal circular tangent.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rcmcal.errors import RcmcalError

#: Fewest observations the estimator accepts (a line intersection and a curve fit need spread).
MIN_OBSERVATIONS = 5
#: Smallest angular spread of the needle over a maneuver that the estimator accepts, radians.
MIN_SPREAD_RAD = np.deg2rad(1.0)
#: Degree of the polynomial fitted to the shoulder trajectory (as a function of needle angle).
TRAJECTORY_POLY_DEGREE = 2


class EstimationError(RcmcalError):
    """The observations cannot give an RCM estimate (too few, too little spread, degenerate)."""


@dataclass(frozen=True)
class RcmEstimate:
    """Result of :func:`estimate_rcm`. Lengths in the input's unit, angles in radians."""

    rcm_point: np.ndarray  #: (2,) least-squares RCM point
    rcm_to_tip: float  #: RCM distance from the tip along the needle
    deviation_rad: float  #: signed radial deviation
    shoulder_to_rcm: float  #: mean distance shoulder -> RCM along the needle
    line_residual_rms: float  #: RMS distance of the RCM point to the center lines
    angle_spread_rad: float  #: max - min needle angle over the observations


def unit_rows(vectors: np.ndarray) -> np.ndarray:
    """Rows of ``vectors`` scaled to unit length."""
    vectors = np.asarray(vectors, dtype=float)
    return vectors / np.linalg.norm(vectors, axis=1, keepdims=True)


def needle_angles(directions: np.ndarray) -> np.ndarray:
    """Angle of each 2-D direction (radians; any length), unwrapped so a sweep is continuous."""
    d = np.asarray(directions, dtype=float)
    angles = np.arctan2(d[:, 1], d[:, 0])
    if len(angles) < 2 or np.all(np.abs(np.diff(angles)) < np.pi):
        return angles  # nothing to unwrap (the usual sweep; np.unwrap costs ~40 us)
    return np.unwrap(angles)


def least_squares_point(points: np.ndarray, directions: np.ndarray) -> np.ndarray:
    """Point nearest (least squares) to the lines ``points[i] + t * directions[i]`` (Eq. 3).

    Raises :class:`EstimationError` when the lines are (nearly) parallel.
    """
    return _nearest_point(np.asarray(points, dtype=float), unit_rows(directions))


def _nearest_point(a: np.ndarray, d: np.ndarray) -> np.ndarray:
    """:func:`least_squares_point` of lines through ``a`` along unit rows ``d``."""
    # sum over lines of the projector (I - d d^T) perpendicular to each line, and of it times a
    lhs = len(d) * np.eye(a.shape[1]) - d.T @ d
    rhs = a.sum(axis=0) - d.T @ np.einsum("ij,ij->i", d, a)
    if len(lhs) == 2:  # closed form of the plane's 2 x 2 case (eigvalsh + solve cost ~25 us)
        (p, r), (_, t) = lhs
        half_trace, det = 0.5 * (p + t), p * t - r * r
        spread = math.sqrt(max(half_trace * half_trace - det, 0.0))
        smallest, largest = half_trace - spread, half_trace + spread
    else:
        smallest, *_, largest = np.linalg.eigvalsh(lhs)
    if smallest <= 1e-12 * largest:
        raise EstimationError("the needle lines are parallel: no intersection point to estimate")
    if len(lhs) == 2:
        return np.array([t * rhs[0] - r * rhs[1], p * rhs[1] - r * rhs[0]]) / det
    return np.linalg.solve(lhs, rhs)


def line_distances(point: np.ndarray, points: np.ndarray, directions: np.ndarray) -> np.ndarray:
    """Perpendicular distance from ``point`` to each line (2-D)."""
    d = unit_rows(directions)
    rel = np.asarray(point)[None, :] - np.asarray(points)
    return np.abs(rel[:, 0] * d[:, 1] - rel[:, 1] * d[:, 0])


def _check_observations(shoulders: np.ndarray, directions: np.ndarray) -> np.ndarray:
    if shoulders.ndim != 2 or shoulders.shape[1] != 2 or directions.shape != shoulders.shape:
        raise EstimationError(
            "observations must be two (N, 2) arrays of shoulder points and directions"
        )
    if len(shoulders) < MIN_OBSERVATIONS:
        raise EstimationError(
            f"too few usable observations: {len(shoulders)} (at least {MIN_OBSERVATIONS} needed)"
        )
    if not (np.all(np.isfinite(shoulders)) and np.all(np.isfinite(directions))):
        raise EstimationError("observations contain NaN or infinite values")
    angles = needle_angles(directions)
    spread = float(angles.max() - angles.min())
    if spread < MIN_SPREAD_RAD:
        raise EstimationError(
            f"too little angular spread: {np.rad2deg(spread):.2f} deg "
            f"(at least {np.rad2deg(MIN_SPREAD_RAD):.1f} deg needed)"
        )
    return angles


def shoulder_fit(
    shoulders: np.ndarray, angles: np.ndarray, middle_angle: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Polynomial fit ``s(phi)`` of the shoulder trajectory in the needle angle ``phi`` (rad,
    relative to ``middle_angle``): the fitted point at ``phi = 0``, the tangent ``ds/dphi``
    there, and the coefficients (rows: powers of ``phi``, columns: x, y)."""
    phi = angles - middle_angle
    scale = max(float(np.max(np.abs(phi))), 1e-12)  # fit in phi / scale for conditioning
    vander = np.vander(phi / scale, TRAJECTORY_POLY_DEGREE + 1, increasing=True)
    # normal equations: phi / scale lies in [-1, 1], so the Gram matrix of this low degree is
    # well conditioned (and solving it is several times cheaper than an SVD)
    coeff = np.linalg.solve(vander.T @ vander, vander.T @ shoulders)
    coeff = coeff / (scale ** np.arange(TRAJECTORY_POLY_DEGREE + 1))[:, None]
    return coeff[0], coeff[1], coeff


def radial_deviation(
    shoulders: np.ndarray, angles: np.ndarray, rcm_point: np.ndarray, middle_angle: float
) -> float:
    """Signed radial deviation (radians) of the shoulder trajectory about ``rcm_point`` (Eq. 5-6).

    The trajectory is fitted as ``s(phi)`` with a polynomial per coordinate in the needle angle
    ``phi``, which works for any orientation and for sweeps that pass the same points twice.
    """
    shoulder_mid, tangent, _ = shoulder_fit(shoulders, angles, middle_angle)
    radius = shoulder_mid - rcm_point
    # a point rotating counter-clockwise about the RCM moves along J @ radius
    ideal = np.array([-radius[1], radius[0]])
    cross = ideal[0] * tangent[1] - ideal[1] * tangent[0]
    return float(np.arctan2(cross, float(ideal @ tangent)))


def estimate_rcm(
    shoulders: np.ndarray, directions: np.ndarray, needle_length: float
) -> RcmEstimate:
    """Estimate the RCM from per-frame shoulder points and needle directions (hub -> tip).

    Args:
        shoulders: (N, 2) shoulder point per observation, plane coordinates.
        directions: (N, 2) needle direction per observation, pointing from hub to tip.
        needle_length: shoulder-to-tip needle length, same unit as ``shoulders``.
    """
    shoulders = np.asarray(shoulders, dtype=float)
    directions = np.asarray(directions, dtype=float)
    angles = _check_observations(shoulders, directions)
    d = unit_rows(directions)
    rcm = _nearest_point(shoulders, d)
    rel = rcm[None, :] - shoulders
    shoulder_to_rcm = float(np.einsum("ij,ij->i", rel, d).mean())
    middle = 0.5 * (angles.max() + angles.min())
    deviation = radial_deviation(shoulders, angles, rcm, middle)
    across = rel[:, 0] * d[:, 1] - rel[:, 1] * d[:, 0]  # signed distances to the center lines
    residual = math.sqrt(float(across @ across) / len(across))
    return RcmEstimate(
        rcm_point=rcm,
        rcm_to_tip=needle_length - shoulder_to_rcm,
        deviation_rad=deviation,
        shoulder_to_rcm=shoulder_to_rcm,
        line_residual_rms=residual,
        angle_spread_rad=float(angles.max() - angles.min()),
    )


def bootstrap_std(
    shoulders: np.ndarray,
    directions: np.ndarray,
    needle_length: float,
    samples: int = 200,
    seed: int = 0,
    max_resample: int | None = None,
) -> tuple[float, float]:
    """Bootstrap (over observations) standard deviations of RCM distance and deviation (rad).

    ``max_resample``: with more observations than this (a tracker's 10^5-10^6 poses), each
    resample holds ``m = max_resample`` of them and the deviations are scaled by
    ``sqrt(m / n)`` (the m-out-of-n bootstrap; the estimate is a smooth function of means, so
    its spread falls as ``1 / sqrt(n)``): the same figure at a fraction of the cost.
    """
    shoulders = np.asarray(shoulders, dtype=float)
    directions = np.asarray(directions, dtype=float)
    rng = np.random.default_rng(seed)
    n = len(shoulders)
    m = n if max_resample is None or n <= max_resample else max_resample
    scale = math.sqrt(m / n) if n else 1.0
    distances, deviations = [], []
    for _ in range(samples):
        pick = rng.integers(0, n, m)
        try:
            est = estimate_rcm(shoulders[pick], directions[pick], needle_length)
        except EstimationError:
            continue
        distances.append(est.rcm_to_tip)
        deviations.append(est.deviation_rad)
    if len(distances) < 2:
        return float("nan"), float("nan")
    return scale * float(np.std(distances, ddof=1)), scale * float(np.std(deviations, ddof=1))
