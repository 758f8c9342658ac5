"""Pivot calibration on the public recordings vendored under ``tests/data`` (issue 30).

Prints one JSON document:

- ``bias``: for each pivot of PLUS's eight-landmark recording (StylusToTracker, rotation
  blocks with ``|R^T R - I|`` up to 4.8e-4), the distance (mm) of the tip from exact least
  squares on the SVD-orthonormalised matrices (``numpy.linalg.lstsq``): before (the normal
  equations with ``A^T A``'s rotation block taken as ``n I``, the blocks as read, as rcmcal
  0.x did) and after (``pivot_calibration``), and each pivot's largest reported tip sigma;
- ``segments``: ``--segments`` on that recording, in the tracker and in the Reference frame,
  and the eight pivots (Reference frame) rigidly registered onto PLUS's phantom landmarks;
- ``ransac``: RANSAC on the whole recording (the refusal), its draws and inlier share;
- ``bard``: scikit-surgerybard's 1151 poses, RANSAC at 1 mm;
- ``touch_only``: PLUS's ReferenceToRAS recording (the refusal).

Run: ``python benchmarks/pivot_public.py``.
"""

from __future__ import annotations

import json
import re
import time
from pathlib import Path

import numpy as np

from rcmcal.tracking.pivot import pivot_calibration, segment_calibration
from rcmcal.tracking.pose_files import read_poses
from rcmcal.tracking.poses import TrackingError

DATA = Path(__file__).resolve().parents[1] / "tests" / "data"
EIGHT = DATA / "plus_pivot" / "EightLandmarkPointsTrackedForPhantomRegistration.igs.mha"
TOUCH = DATA / "plus_pivot" / "ReferenceToRASCalibration.igs.mha"
PHANTOM = DATA / "plus_pivot" / "PhantomRegistrationLandmarkDetection.results.xml"
BARD = DATA / "bard_pivot" / "PivotCalibration"


def reference_tip(matrices: np.ndarray) -> np.ndarray:
    """Exact least squares (``lstsq``) on the SVD-orthonormalised blocks: the tip (mm)."""
    u, _, vt = np.linalg.svd(matrices[:, :3, :3])
    rotations = u @ vt
    a = np.concatenate([rotations, np.broadcast_to(-np.eye(3), rotations.shape)], axis=2)
    x = np.linalg.lstsq(a.reshape(-1, 6), -matrices[:, :3, 3].reshape(-1), rcond=None)[0]
    return x[:3]


def shortcut_tip(matrices: np.ndarray) -> np.ndarray:
    """The normal equations with ``sum R^T R`` taken as ``n I`` (the blocks as read)."""
    r, t, n = matrices[:, :3, :3], matrices[:, :3, 3], len(matrices)
    sum_r = r.sum(axis=0)
    lhs = np.block([[n * np.eye(3), -sum_r.T], [-sum_r, n * np.eye(3)]])
    rhs = np.concatenate([-np.einsum("nji,nj->i", r, t), t.sum(0)])
    return np.linalg.solve(lhs, rhs)[:3]


def landmarks() -> np.ndarray:
    text = PHANTOM.read_text()
    return np.array(
        [[float(v) for v in m.split()] for m in re.findall(r'Position="([^"]+)"', text)]
    )


def register(points: np.ndarray, targets: np.ndarray) -> float:
    """RMS distance (mm) after the best rigid fit of ``points`` onto ``targets`` (Kabsch)."""
    p, q = points - points.mean(0), targets - targets.mean(0)
    u, _, vt = np.linalg.svd(p.T @ q)
    d = np.diag([1.0, 1.0, np.linalg.det(u @ vt)])
    moved = p @ (u @ d @ vt)
    return float(np.sqrt(np.mean(np.sum((moved - q) ** 2, axis=1))))


def refusal(call) -> dict:  # noqa: ANN001
    started = time.perf_counter()
    try:
        call()
    except TrackingError as error:
        return {"error": str(error), "seconds": round(time.perf_counter() - started, 2)}
    return {"error": None}


def main() -> None:
    tracker = read_poses([EIGHT], "Stylus")
    deviation = np.abs(
        np.einsum("nji,njk->nik", tracker.rotations, tracker.rotations) - np.eye(3)
    ).max()
    results, split = segment_calibration(tracker)
    bias = []
    for result in results:
        matrices = tracker.matrices[result.indices]
        exact = reference_tip(matrices)
        bias.append(
            {
                "poses": len(result.indices),
                "before_mm": round(float(np.linalg.norm(shortcut_tip(matrices) - exact)), 4),
                "after_mm": float(np.linalg.norm(result.tip_in_marker_mm - exact)),
                "tip_sigma_mm": round(float(result.tip_std_mm.max()), 4),
            }
        )
    in_reference = read_poses([EIGHT], reference="Reference")
    started = time.perf_counter()
    reference_results, reference_split = segment_calibration(in_reference, "ransac")
    seconds = time.perf_counter() - started
    pivots = np.array([r.pivot_in_tracker_mm for r in reference_results])
    bard = read_poses([BARD])
    robust = pivot_calibration(bard, "ransac", 1.0)
    document = {
        "largest_rtr_minus_i": float(deviation),
        "bias": bias,
        "segments": {
            "tracker": [len(s) for s in split.segments],
            "reference": [len(s) for s in reference_split.segments],
            "reference_ransac_seconds": round(seconds, 2),
            "rms_mm": [round(r.rms_mm, 3) for r in reference_results],
            "landmark_registration_rms_mm": round(register(pivots, landmarks()), 3),
        },
        "ransac": refusal(lambda: pivot_calibration(tracker, "ransac")),
        "lsq": refusal(lambda: pivot_calibration(tracker)),
        "bard": {
            "poses_used": int(robust.used.sum()),
            "poses": len(bard),
            "ransac": robust.extra["ransac"],
            "warnings": list(robust.warnings),
            "tip_shift_from_lsq_mm": round(
                float(
                    np.linalg.norm(
                        robust.tip_in_marker_mm - pivot_calibration(bard).tip_in_marker_mm
                    )
                ),
                3,
            ),
        },
        "touch_only": refusal(lambda: pivot_calibration(read_poses([TOUCH], "Stylus"))),
    }
    print(json.dumps(document, indent=2))


if __name__ == "__main__":
    main()
