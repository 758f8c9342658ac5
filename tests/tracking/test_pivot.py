"""Pivot calibration: recovery within its own uncertainty, RANSAC outliers, degenerate data,
``rcmcal pivot`` and its tool file."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml

from rcmcal.tracking.pivot import pivot_calibration
from rcmcal.tracking.poses import TrackingError, series_of
from tests.tracking.synthetic import PIVOT_MM, TIP_MM, pivot_poses, write_matrix_folder


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_noisy_poses_recover_tip_and_pivot_within_3_sigma(seed):
    result = pivot_calibration(series_of(pivot_poses(300, noise_mm=0.2, seed=seed)))
    assert np.all(np.abs(result.tip_in_marker_mm - TIP_MM) < 3 * result.tip_std_mm)
    assert np.all(np.abs(result.pivot_in_tracker_mm - PIVOT_MM) < 3 * result.pivot_std_mm)
    assert 0 < result.tip_std_mm.max() < 0.1
    assert result.rms_mm == pytest.approx(0.2, rel=0.1)  # per component: the noise per axis
    assert len(result.residuals_mm) == 300 and result.outliers == []


def test_ransac_finds_planted_outliers():
    poses = pivot_poses(200, noise_mm=0.1, seed=3)
    rng = np.random.default_rng(4)
    planted = rng.choice(200, 20, replace=False)  # 10 % moved by 5 mm
    shift = rng.normal(size=(20, 3))
    poses[planted, :3, 3] += 5.0 * shift / np.linalg.norm(shift, axis=1, keepdims=True)
    series = series_of(poses)
    plain = pivot_calibration(series)
    robust = pivot_calibration(series, "ransac", threshold_mm=1.0, seed=7)
    assert sorted(o["index"] for o in robust.outliers) == sorted(planted.tolist())
    assert robust.to_json()["poses_used"] == 180
    assert np.linalg.norm(robust.tip_in_marker_mm - TIP_MM) < 0.05
    assert np.linalg.norm(plain.tip_in_marker_mm - TIP_MM) > 2 * np.linalg.norm(
        robust.tip_in_marker_mm - TIP_MM
    )
    again = pivot_calibration(series, "ransac", threshold_mm=1.0, seed=7)
    assert np.array_equal(again.tip_in_marker_mm, robust.tip_in_marker_mm)  # seeded


@pytest.mark.parametrize(
    ("poses", "message"),
    [
        (pivot_poses(3), "3 poses: a pivot calibration needs at least 4"),
        (pivot_poses(50, spread_rad=0.01), r"too little rotation: the orientations spread \d"),
        (pivot_poses(50, axes=1), "turned about one axis only"),
    ],
)
def test_degenerate_data_is_refused(poses, message):
    with pytest.raises(TrackingError, match=message):
        pivot_calibration(series_of(poses))


def test_pivot_command_writes_a_tool(cli, tmp_path):
    folder = write_matrix_folder(tmp_path / "pivot", pivot_poses(60, noise_mm=0.05))
    # a second pivot about a point 30 mm back along the needle (marker z: the axis)
    back = pivot_poses(60, noise_mm=0.05, seed=5)
    back[:, :3, 3] += back[:, :3, :3] @ np.array([0.0, 0.0, 30.0])
    axis_folder = write_matrix_folder(tmp_path / "back", back)
    out = tmp_path / "tool.yaml"
    done = cli(
        "pivot", folder, "--axis-from", axis_folder, "--needle-length-mm", "35", "-o", out, "--json"
    )
    assert done.code == 0, done.err
    doc = json.loads(done.out)
    assert set(doc) >= {
        "tip_in_marker_mm",
        "tip_std_mm",
        "pivot_in_tracker_mm",
        "pivot_std_mm",
        "rms_mm",
        "residuals_mm",
        "rotation_spread_deg",
        "poses_used",
        "outliers",
    }
    tool = yaml.safe_load(out.read_text())
    assert np.allclose(tool["tip_in_marker_mm"], TIP_MM, atol=0.05)
    assert np.allclose(tool["axis_in_marker"], [0, 0, 1], atol=0.01)
    assert tool["needle_length_mm"] == 35.0
    text = cli("pivot", folder, "--method", "ransac")
    assert text.code == 0 and "RMS residual" in text.out


def test_pivot_command_refuses_in_one_line(cli, tmp_path):
    folder = write_matrix_folder(tmp_path / "flat", pivot_poses(20, spread_rad=0.01))
    done = cli("pivot", folder)
    assert done.code == 2 and len(done.err_lines) == 1 and "too little rotation" in done.err
    done = cli("pivot", folder, "-o", tmp_path / "t.yaml")
    assert done.code == 2 and "needs --needle-length-mm" in done.err
    assert not (tmp_path / "t.yaml").exists()
