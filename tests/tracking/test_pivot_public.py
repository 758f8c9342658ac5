"""Pivot calibration on public recordings nobody on this project made (issue 30; the data:
tests/data/plus_pivot/README.md and tests/data/bard_pivot/README.md)."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from rcmcal.tracking.pivot import segment_calibration
from rcmcal.tracking.pose_files import read_poses
from tests.tracking.test_pivot_robust import exact_tip

DATA = Path(__file__).resolve().parents[1] / "data"
EIGHT = DATA / "plus_pivot" / "EightLandmarkPointsTrackedForPhantomRegistration.igs.mha"
TOUCH = DATA / "plus_pivot" / "ReferenceToRASCalibration.igs.mha"
PHANTOM = DATA / "plus_pivot" / "PhantomRegistrationLandmarkDetection.results.xml"
BARD = DATA / "bard_pivot" / "PivotCalibration"


def landmarks() -> np.ndarray:
    """PLUS's 8 landmarks (mm) in the phantom's frame."""
    found = re.findall(r'Position="([^"]+)"', PHANTOM.read_text())
    return np.array([[float(v) for v in p.split()] for p in found])


def test_each_of_plus_eight_pivots_equals_exact_least_squares_on_the_orthonormalised():
    poses = read_poses([EIGHT], "Stylus")
    gram = np.einsum("nji,njk->nik", poses.rotations, poses.rotations) - np.eye(3)
    assert np.abs(gram).max() > 3e-4  # the recording is what the issue says
    results, _ = segment_calibration(poses)
    assert len(results) == 8
    for result in results:
        exact = exact_tip(poses.matrices[result.indices])
        assert np.linalg.norm(result.tip_in_marker_mm - exact) < 0.01


def test_ransac_on_plus_eight_pivots_says_there_are_eight_and_segments_reports_them(cli):
    done = cli("pivot", EIGHT, "--tool-name", "Stylus", "--method", "ransac")
    assert done.code == 2 and len(done.err_lines) == 1
    assert "the poses hold 8 pivots" in done.err and "--segments" in done.err
    done = cli("pivot", EIGHT, "--reference-tool", "Reference", "--segments", "--json")
    assert done.code == 0, done.err
    doc = json.loads(done.out)
    segments = doc["segments"]
    assert len(segments) == 8 and doc["reference_tool"] == "Reference"
    assert all(s["poses"] < 0.11 * doc["poses"] for s in segments)  # ~10 % of the poses each
    assert all(s["rms_mm"] < 0.6 for s in segments)
    # PLUS's phantom: landmarks 1-4 on one face, 5-8 on the other; in the reference marker's
    # frame the pivots lie as far apart as the landmarks do (the faces' spacing differs by
    # about 3 mm: the phantom as built, or its definition)
    pivots = np.array([s["pivot_in_tracker_mm"] for s in segments])
    targets = landmarks()
    for face in (slice(0, 4), slice(4, 8)):
        ours = np.linalg.norm(pivots[face, None] - pivots[None, face], axis=2)
        theirs = np.linalg.norm(targets[face, None] - targets[None, face], axis=2)
        assert np.abs(ours - theirs).max() < 1.0


def test_a_touch_only_recording_is_refused(cli):
    done = cli("pivot", TOUCH, "--tool-name", "Stylus")
    assert done.code == 2 and len(done.err_lines) == 1
    assert "the poses share no pivot" in done.err and "11.59 mm" in done.err
    done = cli("pivot", TOUCH, "--tool-name", "Stylus", "--method", "ransac")
    assert done.code == 2 and "RANSAC found no consistent set" in done.err


@pytest.mark.slow
def test_bard_pivot_with_ransac_at_1_mm_warns_and_counts_its_outliers(cli):
    done = cli("pivot", BARD, "--method", "ransac", "--threshold-mm", "1.0")
    assert done.code == 0, done.err
    assert "outliers           935 beyond 1 mm (--json lists them)" in done.out
    assert len(done.out.splitlines()) < 10
    assert "RANSAC kept 216 of 1151 poses (18.8 %, less than half)" in done.err
    doc = json.loads(cli("pivot", BARD, "--method", "ransac", "--json").out)
    assert len(doc["outliers"]) == 935 and doc["warnings"]
    assert doc["ransac"]["confidence"] >= 0.999
