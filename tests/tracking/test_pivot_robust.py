"""Pivot calibration on data as trackers write it (issue 30): rotation blocks off orthonormal,
RANSAC's adaptive draws and its refusals, several pivots in one recording, a reference tool."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from rcmcal.tracking.pivot import pivot_calibration, segment_calibration
from rcmcal.tracking.pivot_ransac import CONFIDENCE, RANSAC_BATCH, draws_needed
from rcmcal.tracking.pose_files import read_poses
from rcmcal.tracking.poses import TrackingError, series_of
from tests.tracking.synthetic import (
    PIVOT_MM,
    TIP_MM,
    pivot_poses,
    several_pivots,
    skewed,
    write_ndi_csv,
    write_plus_tools,
)

THREE = PIVOT_MM + np.array([[0.0, 0.0, 0.0], [40.0, 0.0, 0.0], [0.0, 50.0, 20.0]])


def exact_tip(matrices: np.ndarray) -> np.ndarray:
    """``lstsq`` on the stacked ``[R_i, -I]`` of the SVD-orthonormalised blocks."""
    u, _, vt = np.linalg.svd(matrices[:, :3, :3])
    rotations = u @ vt
    a = np.concatenate([rotations, np.broadcast_to(-np.eye(3), rotations.shape)], axis=2)
    return np.linalg.lstsq(a.reshape(-1, 6), -matrices[:, :3, 3].reshape(-1), rcond=None)[0][:3]


def test_blocks_off_orthonormal_give_exact_least_squares_on_the_orthonormalised():
    poses = skewed(pivot_poses(150, noise_mm=0.1, seed=4), 3e-4)
    gram = np.einsum("nji,njk->nik", poses[:, :3, :3], poses[:, :3, :3]) - np.eye(3)
    assert 2e-4 < np.abs(gram).max() < 3.5e-4  # what PLUS's recordings hold
    result = pivot_calibration(series_of(poses))
    exact = exact_tip(poses)
    assert np.linalg.norm(result.tip_in_marker_mm - exact) < 0.01
    # the blocks as read, A^T A's rotation block taken as n I: the bias the issue measured
    r, t, n = poses[:, :3, :3], poses[:, :3, 3], len(poses)
    lhs = np.block([[n * np.eye(3), -r.sum(0).T], [-r.sum(0), n * np.eye(3)]])
    rhs = np.concatenate([-np.einsum("nji,nj->i", r, t), t.sum(0)])
    assert np.linalg.norm(np.linalg.solve(lhs, rhs)[:3] - exact) > 0.02
    report = result.to_json()["orthonormalisation"]
    assert report["largest_deviation"] == pytest.approx(np.abs(gram).max())
    assert 0.005 < report["largest_tip_shift_mm"] < 3.5e-4 * np.linalg.norm(TIP_MM) * 2


def test_ransac_draws_follow_the_inlier_share_it_finds():
    for share in (0.9, 0.5, 0.1):
        formula = math.log(1 - CONFIDENCE) / math.log(1 - share**4)
        assert draws_needed(share) == math.ceil(formula)
    clean = pivot_calibration(series_of(pivot_poses(200, noise_mm=0.1)), "ransac")
    assert clean.extra["ransac"]["draws"] == RANSAC_BATCH  # w ~ 1: one batch is plenty
    poses = pivot_poses(400, noise_mm=0.1, seed=2)
    rng = np.random.default_rng(5)
    poses[120:, :3, 3] += rng.normal(0.0, 30.0, (280, 3))  # 30 % inliers
    result = pivot_calibration(series_of(poses), "ransac")
    found = result.extra["ransac"]
    assert found["inlier_share"] == pytest.approx(0.3, abs=0.01)
    assert found["draws"] >= draws_needed(found["inlier_share"]) > 5 * RANSAC_BATCH
    assert found["confidence"] >= CONFIDENCE and not found["capped"]
    assert np.linalg.norm(result.tip_in_marker_mm - TIP_MM) < 0.1
    assert result.warnings and "120 of 400 poses (30.0 %" in result.warnings[0]
    again = pivot_calibration(series_of(poses), "ransac")
    assert again.extra["ransac"] == found  # seeded


def test_no_consistent_set_is_named_with_its_threshold_not_blamed_on_rotation():
    poses = series_of(pivot_poses(100, noise_mm=3.0))
    with pytest.raises(TrackingError, match="RANSAC found no consistent set") as caught:
        pivot_calibration(poses, "ransac", threshold_mm=0.05)
    assert "--threshold-mm 0.05 mm" in str(caught.value) and "one axis" not in str(caught.value)
    with pytest.raises(TrackingError, match="turned about one axis only"):
        pivot_calibration(series_of(pivot_poses(100, axes=1)), "ransac")


def test_several_pivots_are_refused_with_their_count_and_reported_by_segments():
    poses = series_of(several_pivots(THREE))
    for method in ("lsq", "ransac"):
        with pytest.raises(TrackingError, match=r"the poses hold 3 pivots .*--segments"):
            pivot_calibration(poses, method)
    results, split = segment_calibration(poses, "ransac")
    for segment, start in zip(split.segments, (0, 130, 260), strict=True):
        assert set(range(start, start + 100)) <= set(segment.tolist())  # its pivot's poses
        assert len(segment) <= 110  # and a few passing within the radius
    for result, pivot in zip(results, THREE, strict=True):
        assert np.linalg.norm(result.pivot_in_tracker_mm - pivot) < 0.1
        assert np.linalg.norm(result.tip_in_marker_mm - TIP_MM) < 0.1


def test_one_pivot_at_one_point_with_a_slip_is_one_pivot():
    poses = pivot_poses(300, noise_mm=0.1, seed=6)
    poses[140:170, :3, 3] += np.array([0.0, 12.0, 0.0])  # the tip out of its divot, back
    results, split = segment_calibration(series_of(poses), "ransac")
    assert len(results) == 1 and len(split.segments[0]) == 270
    assert pivot_calibration(series_of(poses), "ransac").used.sum() == 270


def test_the_reference_tools_frame_as_plus_pivots(tmp_path, cli):
    stylus = pivot_poses(120, noise_mm=0.05, seed=8)
    reference = np.tile(np.eye(4), (120, 1, 1))
    reference[60:, :3, :3] = pivot_poses(1, spread_rad=0.4, seed=9)[0, :3, :3]
    reference[60:, :3, 3] = [30.0, -20.0, 10.0]  # the phantom moved half way through
    stylus[60:] = reference[60] @ stylus[60:]  # the tool pivots in the same divot of it
    both = write_plus_tools(tmp_path / "both.mha", {"Stylus": stylus, "Reference": reference})
    done = cli("pivot", both, "--reference-tool", "Reference", "--json")
    assert done.code == 0, done.err
    doc = json.loads(done.out)
    assert np.allclose(doc["tip_in_marker_mm"], TIP_MM, atol=0.05)
    assert np.allclose(doc["pivot_in_tracker_mm"], PIVOT_MM, atol=0.05)
    assert doc["reference_tool"] == "Reference" and doc["poses_used"] == 120
    moved = cli("pivot", both, "--tool-name", "Stylus")  # in the tracker: two pivots' worth
    assert moved.code == 2 and len(moved.err_lines) == 1
    relative = np.linalg.inv(reference) @ stylus
    only = write_plus_tools(tmp_path / "ref.mha", {"Stylus": relative}, frame="Reference")
    same = read_poses([only])  # a file of <Tool>ToReferenceTransform alone
    assert np.allclose(same.matrices, read_poses([both], reference="Reference").matrices)
    for argv, message in (
        ((both, "--reference-tool", "Nope"), "no tool 'Nope'"),
        ((write_ndi_csv(tmp_path / "t.csv", stylus), "--reference-tool", "Reference"), "PLUS"),
        ((both, "--reference-tool", "Reference", "--segments", "-o", tmp_path / "t.yaml"), "-o"),
    ):
        done = cli("pivot", *argv)
        assert done.code == 2 and len(done.err_lines) == 1 and message in done.err, done.err
    assert not (tmp_path / "t.yaml").exists()
