"""A recording of several pivots split into its pivots (PLUS's landmark workflow: one stylus
pivoted in turn at several landmarks). Units: mm.

A pivot is a set of at least :data:`MIN_SEGMENT_POSES` poses whose tip stays within
``radius_mm`` (:data:`SEGMENT_RADIUS_MM` by default) of one point of the tracker while the tool
turns (at least 5 deg, about two axes: :func:`~rcmcal.tracking.pivot_fit.pivots`).

1. RANSAC (:mod:`rcmcal.tracking.pivot_ransac`) finds one pivot among the poses not yet
   assigned, and so the tool's tip in the marker frame.
2. That tip's position in the tracker is computed for every unassigned pose, and clustered:
   the densest cell of a grid of ``radius_mm`` cells seeds a cluster (its poses' median),
   which takes every pose within ``radius_mm`` of its median (three times, the median
   updated); the next densest follows, while a cluster holds :data:`MIN_SEGMENT_POSES`.
3. A cluster is cut into stretches of time where more than :data:`MAX_GAP` poses in a row
   lie outside it; stretches of fewer than :data:`MIN_SEGMENT_POSES` poses are strays. Two
   stretches of one cluster are one pivot unless a stretch of another cluster that turns lies
   between them (a tip that slipped out of its divot and came back). A stretch that turns is
   a pivot; one that does not (the tool lying still, or touching a point without pivoting)
   is counted as ``still`` poses. A stretch overlapping a pivot found before is that pivot's
   outliers.
4. Steps 1-3 repeat on the poses left (a pivot about another point of the tool, the hub's
   end for example, has another tip) until RANSAC finds no pivot among them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rcmcal.tracking.pivot_fit import pivots
from rcmcal.tracking.pivot_ransac import RANSAC_MAX_DRAWS, Consensus, consensus, draws_needed

#: Radius (mm) within which a pivot's tip stays in the tracker: the divots of a phantom lie
#: centimetres apart, and a hand-held pivot wobbles by a millimetre or two.
SEGMENT_RADIUS_MM = 5.0
#: Fewest poses of one pivot: 0.8 s at 60 Hz, 3 s at 15 Hz (PLUS's landmark recording holds
#: 82-101 per pivot; a tip slipping out of its divot for a second or two is not a pivot).
MIN_SEGMENT_POSES = 50
#: Most poses (in a row) a pivot's tip may leave its radius for: a longer absence starts
#: another pivot (the same divot pivoted again later is another pivot).
MAX_GAP = MIN_SEGMENT_POSES
#: Most tips looked for (each one RANSAC on the poses left), and most clusters per tip.
MAX_TIPS = 8
MAX_CLUSTERS = 64


@dataclass(frozen=True)
class Split:
    """The pivots found (each an ascending index array into the poses, ordered by their first
    pose) and the poses found still (stationary without turning)."""

    segments: list[np.ndarray]
    still: int


def _densest(points: np.ndarray, radius_mm: float) -> np.ndarray:
    """The median of the points in the fullest cell of a grid of ``radius_mm`` cells."""
    cells = np.floor(points / radius_mm).astype(np.int64)
    cells -= cells.min(axis=0)
    span = [int(v) + 1 for v in cells.max(axis=0)]
    if span[0] * span[1] * span[2] < 2**62:  # one int64 key per cell: a fast 1-D unique
        keys = (cells[:, 0] * span[1] + cells[:, 1]) * span[2] + cells[:, 2]
        _, inverse, counts = np.unique(keys, return_inverse=True, return_counts=True)
    else:
        _, inverse, counts = np.unique(cells, axis=0, return_inverse=True, return_counts=True)
    return np.median(points[inverse.reshape(-1) == int(np.argmax(counts))], axis=0)


def clusters(points: np.ndarray, radius_mm: float, min_poses: int = MIN_SEGMENT_POSES) -> list:
    """Index arrays of the clusters of ``points`` (N, 3) within ``radius_mm`` of their median,
    densest first, each of at least ``min_poses`` (see the module docstring)."""
    left = np.arange(len(points))
    found: list[np.ndarray] = []
    while len(left) >= min_poses and len(found) < MAX_CLUSTERS:
        here = points[left]
        center = _densest(here, radius_mm)
        for _ in range(3):
            members = np.einsum("ni,ni->n", here - center, here - center) <= radius_mm**2
            if not members.any():
                break
            center = np.median(here[members], axis=0)
        if members.sum() < min_poses:
            break
        found.append(left[members])
        left = left[~members]
    return found


def runs(index: np.ndarray, gap: int = MAX_GAP) -> list[np.ndarray]:
    """Ascending ``index`` cut where ``gap`` or more poses lie between two of its members:
    the stretches of time a tip stayed in one place."""
    cuts = np.flatnonzero(np.diff(index) > gap) + 1
    return np.split(index, cuts)


def _overlap(a: np.ndarray, b: np.ndarray) -> bool:
    return bool(a[0] <= b[-1] and b[0] <= a[-1])


def _merge(stretches: list[tuple[int, np.ndarray, bool]]) -> list[tuple[int, np.ndarray]]:
    """``(cluster, poses, turns)`` stretches, each cluster's consecutive ones joined unless a
    stretch of another cluster that turns lies between them: a tip that slipped out of its
    divot and came back is one pivot, the same divot pivoted again after another is two."""
    merged: list[tuple[int, np.ndarray, bool]] = []
    for number, run, turns in sorted(stretches, key=lambda s: int(s[1][0])):
        for k in range(len(merged) - 1, -1, -1):
            if merged[k][0] == number:
                merged[k] = (number, np.concatenate([merged[k][1], run]), merged[k][2] or turns)
                break
            if merged[k][2]:
                merged.append((number, run, turns))
                break
        else:
            merged.append((number, run, turns))
    return [(number, np.sort(run)) for number, run, _ in merged]


def split_pivots(
    rotations: np.ndarray,
    translations: np.ndarray,
    threshold_mm: float,
    seed: int,
    radius_mm: float = SEGMENT_RADIUS_MM,
    first: Consensus | None = None,
) -> Split:
    """The pivots of a recording (see the module docstring); ``threshold_mm`` and ``seed``:
    RANSAC's; ``first``: its consensus on all the poses, when already found."""
    free = np.ones(len(rotations), bool)
    segments: list[np.ndarray] = []
    still = 0
    for attempt in range(MAX_TIPS):
        left = np.flatnonzero(free)
        if len(left) < MIN_SEGMENT_POSES:
            break
        if attempt == 0 and first is not None:
            found = first
        else:  # enough draws to find a pivot of the fewest poses among those left
            draws = min(RANSAC_MAX_DRAWS, draws_needed(MIN_SEGMENT_POSES / len(left)))
            found = consensus(
                rotations[left], translations[left], threshold_mm, seed + attempt, draws
            )
        if found is None or found.inliers < MIN_SEGMENT_POSES:
            break
        points = np.einsum("nij,j->ni", rotations[left], found.x[:3]) + translations[left]
        stretches = [(-1 - k, segment, True) for k, segment in enumerate(segments)]
        for number, members in enumerate(clusters(points, radius_mm)):
            free[left[members]] = False
            stretches += [
                (number, run, pivots(rotations[run]))
                for run in runs(left[members])
                if len(run) >= MIN_SEGMENT_POSES  # fewer: strays passing through
            ]
        new = 0
        for number, run in _merge(stretches):
            if number < 0 or any(_overlap(run, s) for s in segments):
                continue  # a pivot found before, or its outliers
            if pivots(rotations[run]):
                segments.append(run)
                new += 1
            else:
                still += len(run)
        if not new:
            break
    return Split(sorted(segments, key=lambda s: int(s[0])), still)
