"""Pivot calibration of a tracked tool's tip: the tip in the marker frame and the pivot point in
the tracker frame (or the reference marker's), by linear least squares over the poses
(``R_i tip + t_i = pivot``). Units: millimetres (the poses' translations), degrees.

- The rotation blocks are orthonormalised first (the nearest rotation, see
  :mod:`rcmcal.tracking.pivot_fit`); the JSON reports the largest ``|R^T R - I|`` read and the
  largest shift of the tip in the tracker that the correction made.
- Residual of pose ``i``: ``|R_i tip + t_i - pivot|``; the RMS residual is the square root of
  the mean of the squared residual components (3 per pose).
- Uncertainty: the least-squares covariance ``s^2 (A^T A)^-1`` with ``s^2`` the residual sum of
  squares over ``3N - 6`` degrees of freedom (exact for isotropic noise on the translations).
  The tip's budget (:func:`tip_budget`, ``uncertainty`` in the JSON) has one component,
  ``pivot_fit``: the tip's 3-D standard uncertainty ``sqrt(sx^2 + sy^2 + sz^2)`` from that
  covariance (its RMS distance from the true tip), ``U = 2 u``.
- Orientation spread: the largest angle between a pose's orientation and the mean orientation.
- ``ransac``: :mod:`rcmcal.tracking.pivot_ransac` (seeded, adaptive draws); the poses beyond
  ``threshold_mm`` of its fit are reported as outliers. A fit that keeps less than
  :data:`MIN_KEPT_SHARE` of the poses warns.
- Several pivots in one recording (:mod:`rcmcal.tracking.pivot_segments`) are refused with
  their count; :func:`segment_calibration` fits each.

Refused in one line (:class:`~rcmcal.tracking.poses.TrackingError`): fewer than
:data:`MIN_POSES` poses, too little rotation, rotation about one axis only, poses that share
no pivot (least squares leaves an RMS residual over :data:`MAX_UNEXPLAINED` of the tool's
motion and over :data:`SHARED_PIVOT_FLOOR_MM`), RANSAC finding no consistent set of
:data:`MIN_CONSENSUS` poses, several pivots.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from rcmcal.tracking.pivot_fit import (
    MIN_POSES,
    MIN_SPREAD_DEG,
    ORTHONORMAL_TOLERANCE,
    axis_spread_deg,
    check_rotation,
    fit_pivot,
    mean_rotation,
    motion_mm,
    orthonormalise,
    pivots,
    residuals,
    rotation_spread_deg,
)
from rcmcal.tracking.pivot_ransac import RANSAC_MAX_DRAWS, RANSAC_SAMPLE, Consensus, ransac
from rcmcal.tracking.pivot_segments import (
    MIN_SEGMENT_POSES,
    SEGMENT_RADIUS_MM,
    Split,
    clusters,
    runs,
    split_pivots,
)
from rcmcal.tracking.poses import PoseSeries, TrackingError
from rcmcal.uncertainty.budget import Budget, Component

__all__ = [
    "MIN_POSES",
    "PivotResult",
    "check_rotation",
    "fit_pivot",
    "mean_rotation",
    "pivot_calibration",
    "rotation_spread_deg",
    "segment_calibration",
    "tip_budget",
]

DEFAULT_THRESHOLD_MM = 1.0
METHODS = ("lsq", "ransac")
#: Fewest poses RANSAC must find within the threshold of one pivot.
MIN_CONSENSUS = 2 * RANSAC_SAMPLE
#: Largest share of the tool's motion (RMS translation component about its mean) that the
#: least-squares RMS residual may leave unexplained: a real pivot leaves 1-4 %, poses that
#: touch points without pivoting 50-90 %, a recording of several pivots 30-50 %.
MAX_UNEXPLAINED = 0.2
#: An RMS residual at or under this (mm) is never taken for poses without a shared pivot:
#: a tip close to the marker (an electromagnetic sensor) barely moves the marker at all.
SHARED_PIVOT_FLOOR_MM = 1.0
#: A RANSAC fit keeping less than this share of the poses warns.
MIN_KEPT_SHARE = 0.5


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
    labels: Any  #: a label per pose (a sequence of str)
    method: str = "lsq"
    threshold_mm: float | None = None
    skipped: int = 0
    extra: dict[str, Any] = field(default_factory=dict)
    warnings: tuple[str, ...] = ()
    #: the index of each pose in the series it came from (a segment's poses), None: itself
    indices: np.ndarray | None = None
    consensus: Consensus | None = None  #: RANSAC's best minimal fit

    @property
    def outliers(self) -> list[dict[str, Any]]:
        where = np.flatnonzero(~self.used)
        index = where if self.indices is None else self.indices[where]
        return [
            {
                "index": int(k),
                "pose": self.labels[int(i)],
                "residual_mm": float(self.residuals_mm[i]),
            }
            for i, k in zip(where, index, strict=True)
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
            "uncertainty": tip_budget(self).as_dict(),
            "warnings": list(self.warnings),
        }


def tip_budget(result: PivotResult) -> Budget:
    """The tip's uncertainty budget (mm; no angle): the fit's covariance, from its residuals
    (see the module docstring)."""
    std = np.asarray(result.tip_std_mm, float)
    u = float(np.sqrt(np.sum(std**2))) if np.isfinite(std).all() else 0.0
    basis = (
        f"least-squares covariance over {int(result.used.sum())} poses, RMS residual "
        f"{result.rms_mm:.3g} mm"
    )
    return Budget.of(
        [Component("pivot_fit", u, 0.0, basis)],
        ["the tracker's own calibration error (common to every pose) is not counted"],
    )


def _check_arguments(poses: PoseSeries, method: str, threshold_mm: float) -> None:
    if method not in METHODS:
        raise TrackingError(f"unknown pivot method {method!r} (methods: {', '.join(METHODS)})")
    if len(poses) < MIN_POSES:
        raise TrackingError(f"{len(poses)} poses: a pivot calibration needs at least {MIN_POSES}")
    if not (math.isfinite(threshold_mm) and threshold_mm > 0):
        raise TrackingError(
            f"the RANSAC threshold must be a positive number of mm, got {threshold_mm}"
        )


def _result(
    poses: PoseSeries,
    rotations: np.ndarray,
    used: np.ndarray,
    method: str,
    threshold_mm: float,
    spread: float,
    deviation: float,
    found: Consensus | None = None,
) -> PivotResult:
    """The least-squares fit on the ``used`` poses, with every pose's residual."""
    translations = poses.translations
    x, covariance = fit_pivot(rotations[used], translations[used])
    r = residuals(rotations, translations, x)
    std = np.sqrt(np.clip(np.diag(covariance), 0.0, None))
    shift = 0.0
    if deviation > ORTHONORMAL_TOLERANCE:  # what orthonormalising moved the tip by
        moved = np.einsum("nij,j->ni", rotations - poses.rotations, x[:3])
        shift = float(np.sqrt(np.einsum("ni,ni->n", moved, moved).max()))
    extra: dict[str, Any] = {
        "orthonormalisation": {
            "largest_deviation": deviation,
            "largest_tip_shift_mm": shift,
        }
    }
    if found is not None:
        extra["ransac"] = found.to_json()
    return PivotResult(
        tip_in_marker_mm=x[:3],
        tip_std_mm=std[:3],
        pivot_in_tracker_mm=x[3:],
        pivot_std_mm=std[3:],
        rms_mm=float(np.sqrt(np.mean(r[used] ** 2))),
        residuals_mm=np.linalg.norm(r, axis=1),
        rotation_spread_deg=spread,
        used=used,
        labels=poses.labels,
        method=method,
        threshold_mm=threshold_mm if method == "ransac" else None,
        skipped=poses.skipped,
        extra=extra,
        consensus=found,
    )


def _fit(
    poses: PoseSeries,
    rotations: np.ndarray,
    method: str,
    threshold_mm: float,
    seed: int,
    deviation: float,
) -> PivotResult:
    """One pivot's fit (least squares or RANSAC), its consensus checked; no test for several
    pivots or for poses without a shared one."""
    spread = check_rotation(rotations)
    if method == "lsq":
        used = np.ones(len(poses), bool)
        return _result(poses, rotations, used, method, threshold_mm, spread, deviation)
    used, found = ransac(rotations, poses.translations, threshold_mm, seed)
    kept = int(used.sum())
    if kept < MIN_CONSENSUS or not pivots(rotations[used]):
        turned = ""
        if kept >= MIN_POSES:
            turned = (
                f", turning {rotation_spread_deg(rotations[used]):.2f} deg "
                f"({axis_spread_deg(rotations[used]):.2f} about the weakest axes)"
            )
        raise TrackingError(
            f"RANSAC found no consistent set: at most {kept} of the {len(poses)} poses lie "
            f"within --threshold-mm {threshold_mm:g} mm of one pivot{turned} ({found.draws} "
            f"draws of {RANSAC_SAMPLE} poses; a pivot needs {MIN_CONSENSUS} poses turning "
            f"{MIN_SPREAD_DEG:g} deg, about two axes): raise the threshold to the tracker's noise, "
            "or pivot the tip in a divot"
        )
    result = _result(poses, rotations, used, method, threshold_mm, spread, deviation, found)
    if kept < MIN_KEPT_SHARE * len(poses):
        everything = _result(poses, rotations, np.ones(len(poses), bool), "lsq", 0, spread, 0.0)
        result = replace(
            result,
            warnings=(
                f"RANSAC kept {kept} of {len(poses)} poses ({100 * kept / len(poses):.1f} %, "
                f"less than half) within {threshold_mm:g} mm of the pivot; least squares on "
                f"all of them leaves an RMS of {everything.rms_mm:.3f} mm: check "
                "--threshold-mm against the tracker's noise",
            ),
        )
    return result


def _spans(split: Split) -> str:
    return ", ".join(f"poses {int(s[0])}-{int(s[-1])} ({len(s)})" for s in split.segments)


def _several(split: Split, radius_mm: float) -> TrackingError:
    return TrackingError(
        f"the poses hold {len(split.segments)} pivots (the tip stationary within {radius_mm:g} "
        f"mm of {len(split.segments)} points while the tool turns: {_spans(split)}): "
        "--segments reports each, or give one pivot's poses"
    )


def pivot_calibration(
    poses: PoseSeries,
    method: str = "lsq",
    threshold_mm: float = DEFAULT_THRESHOLD_MM,
    seed: int = 0,
    radius_mm: float = SEGMENT_RADIUS_MM,
) -> PivotResult:
    """Pivot calibration of ``poses``, one pivot (see the module docstring); ``radius_mm``:
    the radius of a pivot when the poses hold several (:mod:`rcmcal.tracking.pivot_segments`)."""
    _check_arguments(poses, method, threshold_mm)
    rotations, deviation = orthonormalise(poses.rotations)
    translations = poses.translations
    result = _fit(poses, rotations, method, threshold_mm, seed, deviation)
    if method == "lsq":
        motion = motion_mm(translations)
        if result.rms_mm > max(MAX_UNEXPLAINED * motion, SHARED_PIVOT_FLOOR_MM):
            split = split_pivots(rotations, translations, threshold_mm, seed, radius_mm)
            if len(split.segments) > 1:
                raise _several(split, radius_mm)
            hint = ": a recording that only touches points? pivot the tip in a divot"
            if split.segments:
                hint = (
                    f"; one pivot of {len(split.segments[0])} poses lies among them "
                    f"({_spans(split)}): --method ransac keeps it"
                )
            raise TrackingError(
                f"the poses share no pivot: least squares leaves an RMS residual of "
                f"{result.rms_mm:.2f} mm of the tool's {motion:.2f} mm of motion (more than "
                f"{100 * MAX_UNEXPLAINED:g} %; a pivot leaves a few %){hint}"
            )
        return result
    out = np.flatnonzero(~result.used)
    points = np.einsum("nij,j->ni", rotations[out], result.tip_in_marker_mm) + translations[out]
    pivot = result.pivot_in_tracker_mm
    others = [  # clusters of outliers off this pivot (near it: its own wobble)
        c
        for c in clusters(points, radius_mm)
        if np.linalg.norm(np.median(points[c], axis=0) - pivot) > radius_mm
    ]
    stretches = [run for c in others for run in runs(out[c]) if len(run) >= MIN_SEGMENT_POSES]
    if any(pivots(rotations[run]) for run in stretches):
        split = split_pivots(
            rotations, translations, threshold_mm, seed, radius_mm, result.consensus
        )
        if len(split.segments) > 1:
            raise _several(split, radius_mm)
    return result


def segment_calibration(
    poses: PoseSeries,
    method: str = "lsq",
    threshold_mm: float = DEFAULT_THRESHOLD_MM,
    seed: int = 0,
    radius_mm: float = SEGMENT_RADIUS_MM,
) -> tuple[list[PivotResult], Split]:
    """Each pivot of a recording of several (:mod:`rcmcal.tracking.pivot_segments`), fitted
    alone by ``method``, in the order of their first poses; and the split."""
    _check_arguments(poses, method, threshold_mm)
    if not (math.isfinite(radius_mm) and radius_mm > 0):
        raise TrackingError(f"the segment radius must be a positive number of mm, got {radius_mm}")
    rotations, _ = orthonormalise(poses.rotations)
    split = split_pivots(rotations, poses.translations, threshold_mm, seed, radius_mm)
    if not split.segments:
        raise TrackingError(
            f"no pivot found: no {MIN_SEGMENT_POSES} poses whose tip stays within {radius_mm:g} "
            f"mm of one point while the tool turns ({split.still} poses held still; RANSAC at "
            f"{threshold_mm:g} mm, up to {RANSAC_MAX_DRAWS} draws)"
        )
    results = []
    for number, index in enumerate(split.segments):
        part = poses.subset(index)
        try:
            deviation = orthonormalise(part.rotations)[1]
            fitted = _fit(part, rotations[index], method, threshold_mm, seed, deviation)
        except TrackingError as error:
            raise TrackingError(
                f"segment {number} (poses {index[0]}-{index[-1]}): {error}"
            ) from None
        results.append(replace(fitted, indices=index))
    return results, split
