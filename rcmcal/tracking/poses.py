"""The pose files the field writes, read into one :class:`PoseSeries` (4x4 matrices, mm).

- a folder of 4x4 homogeneous matrices, one text file (``.txt``, ``.4x4``) per pose, in
  file-name order (scikit-surgery's layout); a single such file is one pose;
- CSV with a timestamp, a translation and a quaternion per row (NDI Track's export): a header
  row names the columns (``Tx Ty Tz``, ``Q0``/``Qw Qx Qy Qz``, optionally a time column and a
  ``State``/``Status`` column whose rows other than OK are skipped and counted); without a
  header the columns are ``time_s, tx, ty, tz, qw, qx, qy, qz``; rows whose translation is
  empty or ``nan`` (a tool out of view) are skipped and counted;
- PLUS sequence metafiles (``.mha``, ``.seq.mha``, ``.mhd``): the header's
  ``Seq_Frame####_<Tool>ToTrackerTransform`` (16 numbers, row-major) and
  ``..._<Tool>ToTrackerTransformStatus``; frames whose status is not OK are skipped and counted.
  A file without ``ToTracker`` transforms is read in the one other frame it names; a reference
  tool's frame is read as ``<Tool>To<Reference>Transform`` or composed
  (:func:`relative_poses`).

Every pose must be rigid (a rotation and a translation; a last row ``0 0 0 1``) with a
translation within :data:`MAX_TRANSLATION_MM` of the tracker: one line naming the file and the
line (or frame) otherwise, a :class:`TrackingError` (exit code 2). Translations are millimetres
(the trackers' unit).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from rcmcal.contracts import ChainedLabels, PoseSeries, RowLabels, TrackingError, labels_subset

__all__ = [
    "ChainedLabels",
    "PoseSeries",
    "RowLabels",
    "TrackingError",
    "check_all_rigid",
    "relative_poses",
    "check_rigid",
    "labels_subset",
    "series_of",
]

#: Matrix files of a pose folder.
MATRIX_EXTENSIONS = (".txt", ".4x4")
CSV_EXTENSIONS = (".csv",)
PLUS_EXTENSIONS = (".mha", ".mhd")
#: Largest deviation of a pose's rotation block from orthonormal (R^T R - I, any entry).
RIGID_TOLERANCE = 1e-3
#: Most poses one series holds: 4.6 hours of a 60 Hz tracker (beyond it: a hostile file, not a
#: maneuver). ``rcmcal pivot`` and ``evaluate --poses`` handle this many within 10 s and 1 GB.
MAX_POSES = 1_000_000
#: Largest distance (mm) of a pose from the tracker: 10 m, beyond any optical or
#: electromagnetic tracker's working volume (a few metres); more is a corrupt or hostile file.
MAX_TRANSLATION_MM = 10_000.0
#: Statuses of a CSV or PLUS row that count as tracked.
OK_STATUSES = ("ok", "enabled", "valid", "tracked", "visible")


def series_of(
    matrices: np.ndarray, times_s: np.ndarray | None = None, skipped: int = 0
) -> PoseSeries:
    """A checked series of in-memory poses (labels ``pose 0``, ``pose 1``, ...)."""
    matrices = np.asarray(matrices, dtype=float).reshape(-1, 4, 4)
    labels = tuple(f"pose {i}" for i in range(len(matrices)))
    times = np.full(len(matrices), np.nan) if times_s is None else np.asarray(times_s, float)
    check_all_rigid(matrices, labels)
    return PoseSeries(matrices, times, labels, skipped)


def check_rigid(matrix: np.ndarray, where: str) -> None:
    """Refuse a matrix that is not a finite rigid transform (one line naming ``where``)."""
    if matrix.shape != (4, 4) or not np.all(np.isfinite(matrix)):
        raise TrackingError(f"{where}: not a finite 4x4 matrix")
    if np.max(np.abs(matrix[3] - (0.0, 0.0, 0.0, 1.0))) > 1e-6:
        raise TrackingError(f"{where}: the last row is not 0 0 0 1: not a rigid transform")
    distance = math.hypot(*(float(v) for v in matrix[:3, 3]))
    if distance > MAX_TRANSLATION_MM:
        raise TrackingError(
            f"{where}: the translation is {distance:.3g} mm from the tracker, beyond "
            f"{MAX_TRANSLATION_MM:g} mm (10 m, any tracker's reach): not a tracked pose"
        )
    rotation = matrix[:3, :3]
    error = float(np.max(np.abs(rotation.T @ rotation - np.eye(3))))
    if error > RIGID_TOLERANCE or np.linalg.det(rotation) <= 0:
        raise TrackingError(
            f"{where}: the rotation block is not a rotation (R^T R - I up to {error:.2g}, "
            f"det {np.linalg.det(rotation):.3g}): not a rigid transform"
        )


def check_all_rigid(matrices: np.ndarray, labels: Sequence[str]) -> None:
    """:func:`check_rigid` of (N, 4, 4) ``matrices`` at once; the first bad one is named."""
    if len(matrices) == 0:
        return
    finite = np.all(np.isfinite(matrices.reshape(len(matrices), -1)), axis=1)
    rotations = matrices[:, :3, :3]
    with np.errstate(all="ignore"):  # a non-finite or huge pose is named below, not warned of
        gram = np.einsum("nji,njk->nik", rotations, rotations) - np.eye(3)
        far = np.einsum("ni,ni->n", matrices[:, :3, 3], matrices[:, :3, 3]) > MAX_TRANSLATION_MM**2
        bad = (
            ~finite
            | far
            | (np.max(np.abs(matrices[:, 3] - (0.0, 0.0, 0.0, 1.0)), axis=1) > 1e-6)
            | (np.max(np.abs(gram).reshape(len(matrices), -1), axis=1) > RIGID_TOLERANCE)
            | ~(np.linalg.det(rotations) > 0)
        )
    if bad.any():
        first = int(np.argmax(bad))
        check_rigid(matrices[first], labels[first])


def check_translations(translations: np.ndarray, labels: Sequence[str]) -> None:
    """Refuse (N, 3) translations (mm) beyond :data:`MAX_TRANSLATION_MM`; the first is named."""
    with np.errstate(all="ignore"):
        far = ~(np.einsum("ni,ni->n", translations, translations) <= MAX_TRANSLATION_MM**2)
    if far.any():
        first = int(np.argmax(far))
        matrix = np.eye(4)
        matrix[:3, 3] = translations[first]
        check_rigid(matrix, labels[first])


def quaternion_matrix(q: Sequence[float], t: Sequence[float], where: str) -> np.ndarray:
    """The 4x4 transform of a unit quaternion ``(w, x, y, z)`` and a translation (mm)."""
    w, x, y, z = (float(v) for v in q)
    norm = math.sqrt(w * w + x * x + y * y + z * z)
    if not math.isfinite(norm) or abs(norm - 1.0) > RIGID_TOLERANCE:
        raise TrackingError(f"{where}: the quaternion has norm {norm:.4g}, not 1: not a rotation")
    w, x, y, z = w / norm, x / norm, y / norm, z / norm
    matrix = np.eye(4)
    matrix[:3, :3] = [
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ]
    matrix[:3, 3] = [float(v) for v in t]
    return matrix


def relative_poses(marker: PoseSeries, frame: PoseSeries, where: str) -> PoseSeries:
    """``marker``'s poses in ``frame``'s coordinates, ``frame^-1 marker`` (a general inverse,
    as PLUS composes its transforms), at the frames both series hold (their labels' frame
    numbers: a PLUS file's). Frames tracked in one only count as skipped."""
    ours, theirs = getattr(marker.labels, "frames", None), getattr(frame.labels, "frames", None)
    if ours is None or theirs is None:
        raise TrackingError(f"{where}: the poses carry no frame numbers to pair them by")
    common, mine, other = np.intersect1d(ours, theirs, assume_unique=True, return_indices=True)
    if not len(common):
        raise TrackingError(f"{where}: no frame has both tools tracked")
    matrices = np.linalg.inv(frame.matrices[other]) @ marker.matrices[mine]
    matrices[:, 3] = (0.0, 0.0, 0.0, 1.0)
    return PoseSeries(
        matrices,
        marker.times_s[mine],
        labels_subset(marker.labels, mine),
        marker.skipped + len(marker) - len(common),
    )
