"""``calibrate --tracker-driver sim --json`` holds the tracker's own figures for every maneuver
(the 3-D RCM with its scatter, the out-of-plane deviation), and its report shows them and
names the tracker, never a camera (issue 35)."""

from __future__ import annotations

import json

import numpy as np
import pytest


@pytest.mark.slow
def test_the_json_and_the_report_of_a_tracked_calibration(cli, tmp_path):
    report = tmp_path / "report.html"
    done = cli(
        "calibrate", "eye5dof", "--tracker-driver", "sim", "--perturb", "d5=2.65,o2=-1.8,l2=-1.42",
        "--report", report, "--json",
    )  # fmt: skip
    assert done.code == 0, done.err
    doc = json.loads(done.out)
    assert len(doc["iterations"]) == sum(doc["maneuvers"].values()) >= 4
    points = []
    for it in doc["iterations"]:
        tracked = it["tracker"]
        assert set(tracked) == {
            "rcm_point_mm",
            "rcm_scatter_mm",
            "out_of_plane_deviation_deg",
            "out_of_plane_range_mm",
        }
        assert len(tracked["rcm_point_mm"]) == 3 and 0 < tracked["rcm_scatter_mm"] < 0.5
        assert (
            abs(tracked["out_of_plane_deviation_deg"]) < 1 and tracked["out_of_plane_range_mm"] >= 0
        )
        points.append(tracked["rcm_point_mm"])
    # the sim's tracker stands about 1.5 m from the robot: the RCM lies there in its frame
    assert 1000 < np.linalg.norm(points, axis=1).min() < 2000
    page = report.read_text()
    assert "<h2>What the tracker measured</h2>" in page
    assert "measured by the tracker" in page and "camera" not in page.lower()
    first = doc["iterations"][0]["tracker"]["rcm_point_mm"]
    assert "(" + ", ".join(f"{v:.2f}" for v in first) + ")" in page  # its first RCM point
