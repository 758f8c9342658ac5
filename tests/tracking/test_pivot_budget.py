"""The tip's uncertainty budget of ``rcmcal pivot``: calibrated against the true tip over
seeded pivots, in the JSON and the text, in the tool file, and in ``protocol``'s prediction."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml

from rcmcal.tracking.pivot import pivot_calibration, tip_budget
from rcmcal.tracking.poses import series_of
from tests.tracking.synthetic import TIP_MM, pivot_poses, write_matrix_folder


def test_the_tips_u_is_its_rms_error_over_seeded_pivots():
    errors, us = [], []
    for seed in range(40):
        result = pivot_calibration(series_of(pivot_poses(80, noise_mm=0.2, seed=seed)))
        budget = tip_budget(result)
        errors.append(float(np.linalg.norm(result.tip_in_marker_mm - TIP_MM)))
        us.append(budget.u_mm)
        assert budget.U_mm == pytest.approx(2 * budget.u_mm) and budget.u_deg == 0.0
    errors, us = np.array(errors), np.array(us)
    # u is the tip's 3-D RMS error: the mean squared error over the seeds matches u^2
    assert np.mean(errors**2) / np.mean(us**2) == pytest.approx(1.0, abs=0.3)
    assert np.mean(errors <= 2 * us) >= 0.9


def _back_pivot(seed: int) -> np.ndarray:
    back = pivot_poses(60, noise_mm=0.05, seed=seed)
    back[:, :3, 3] += back[:, :3, :3] @ np.array([0.0, 0.0, 30.0])
    return back


def test_pivot_prints_and_writes_its_budget_and_the_protocol_predicts_with_it(cli, tmp_path):
    folder = write_matrix_folder(tmp_path / "pivot", pivot_poses(60, noise_mm=0.05))
    axis_folder = write_matrix_folder(tmp_path / "back", _back_pivot(5))
    out = tmp_path / "tool.yaml"
    done = cli(
        "pivot", folder, "--axis-from", axis_folder, "--needle-length-mm", "35", "-o", out,
        "--json",
    )  # fmt: skip
    assert done.code == 0, done.err
    u = json.loads(done.out)["uncertainty"]
    fit = u["components"]["pivot_fit"]
    assert set(u) >= {"components", "u_mm", "U_mm", "u_deg", "U_deg", "k"} and u["k"] == 2
    std = json.loads(done.out)["tip_std_mm"]
    assert fit["mm"] == pytest.approx(float(np.sqrt(np.sum(np.square(std)))))
    assert u["components"]["axis"]["deg"] > 0 and u["U_deg"] == pytest.approx(2 * u["u_deg"])
    pivot = yaml.safe_load(out.read_text())["pivot"]
    assert pivot["tip_std_mm"] == pytest.approx(std) and pivot["tip_U_mm"] == pytest.approx(
        u["components"]["pivot_fit"]["mm"] * 2
    )
    text = cli("pivot", folder)
    assert text.code == 0 and f"+- {2 * fit['mm']:.3f} mm (U, k = 2)" in text.out

    tracked = cli("protocol", "eye5dof", "--tracker-noise-mm", "0.1", "--tool", out, "--json")
    assert tracked.code == 0, tracked.err
    prediction = json.loads(tracked.out)["prediction"]
    components = prediction["uncertainty"]["components"]
    along = float(np.sqrt(np.sum((np.array(std) * np.array([0, 0, 1.0])) ** 2)))
    assert prediction["source"] == "tracker" and components["tool_tip"]["mm"] == pytest.approx(
        along, rel=0.05
    )  # the axis is marker z: the tip's z sigma
    floor = cli(
        "protocol", "eye5dof", "--tracker-noise-mm", "0.1", "--tool", out,
        "--target-uncertainty-mm", along / 2, "--json",
    )  # fmt: skip
    target = json.loads(floor.out)["prediction"]["target"]
    assert not target["reachable"]
    assert all("tool_tip component alone" in p["reason"] for p in target["planes"].values())


def test_a_tracked_sweeps_budget_counts_the_tools_tip_sigma_along_the_needle():
    """``tool_tip``: the tip sigma along the needle moves the RCM distance one to one and turns
    no line; a tool without a pivot calibration gets a note instead."""
    from rcmcal.tracking.sweep import tracker_budget

    with_tip = tracker_budget(0.01, np.radians(0.02), 120, tip_std_along_mm=0.05)
    components = with_tip["components"]
    assert components["tool_tip"]["mm"] == pytest.approx(0.05)
    assert components["tool_tip"]["deg"] == 0.0
    assert with_tip["u_mm"] == pytest.approx(np.hypot(0.01, 0.05))
    without = tracker_budget(0.01, np.radians(0.02), 120)
    assert "tool_tip" not in without["components"]
    assert any("no tip sigma" in note for note in without["notes"])


def test_the_tip_sigma_along_the_needle_is_read_from_the_tool_file(tmp_path):
    from rcmcal.tracking.tool import load_tool, tip_sigma_along_mm

    path = tmp_path / "tool.yaml"
    document = {
        "tool": "needle",
        "tip_in_marker_mm": [0.0, 0.0, 120.0],
        "axis_in_marker": [0.0, 0.0, 1.0],
        "needle_length_mm": 35.0,
    }
    path.write_text(yaml.safe_dump(document))
    tool = load_tool(path)
    assert tip_sigma_along_mm(path, tool) is None
    document["pivot"] = {"tip_std_mm": [0.3, 0.4, 0.05]}
    path.write_text(yaml.safe_dump(document))
    assert tip_sigma_along_mm(path, load_tool(path)) == pytest.approx(0.05)
    document["pivot"] = {"tip_std_mm": [0.3, "x", 0.05]}
    path.write_text(yaml.safe_dump(document))
    assert tip_sigma_along_mm(path, load_tool(path)) is None
