"""The tracker as a measurement source: agreement with the cameras' estimator on the same
maneuver, registration-free, the commanded sign, what a camera cannot see, evaluate --poses."""

from __future__ import annotations

import json

import numpy as np
import pinocchio as pin
import pytest

from rcmcal.calibration.measure import GeometricMeasurement
from rcmcal.calibration.tracked import TrackerMeasurement
from rcmcal.sim.drivers import SimRobotDriver
from rcmcal.sim.tracker import SimTracker
from rcmcal.tracking.poses import PoseSeries
from rcmcal.tracking.sweep import evaluate_poses
from rcmcal.tracking.tool import ToolDefinition, save_tool
from tests.tracking.synthetic import write_ndi_csv

PERTURBATIONS = ("d5=1.5,o2=-1.0", "d5=2.65,o2=-1.8,l2=-1.42")


def maneuver(setup, plane, samples=24):
    spec = setup.plane_spec(plane)
    return setup.controller().maneuver(plane, np.array(spec.normal), samples_per_cycle=samples)


@pytest.mark.parametrize("perturb", PERTURBATIONS)
def test_noise_free_tracker_agrees_with_the_camera_source(eye5dof, perturb):
    """The same maneuver seen by the cameras' geometry and by a noise-free tracker sampling
    the same states: within 0.005 mm and 0.005 deg (measured: ~1e-12)."""
    robot = SimRobotDriver(eye5dof, perturb)
    tracker = SimTracker(eye5dof, robot, noise_mm=0.0, noise_deg=0.0, oversample=1)
    tracked = TrackerMeasurement(robot, tracker)
    camera = GeometricMeasurement(eye5dof, robot.physical)
    for spec in eye5dof.plane_specs:
        m = maneuver(eye5dof, spec.name)
        by_tracker, by_camera = tracked.measure(spec.name, m), camera.measure(spec.name, m)
        assert abs(by_tracker.rcm_to_tip_mm - by_camera.rcm_to_tip_mm) < 0.005
        assert abs(by_tracker.deviation_deg - by_camera.deviation_deg) < 0.005
        assert abs(by_camera.deviation_deg) > 1.0 or spec.name == "xy"  # a real deviation


def _moved(series: PoseSeries, turn: np.ndarray, shift: np.ndarray) -> PoseSeries:
    frame = np.eye(4)
    frame[:3, :3], frame[:3, 3] = pin.exp3(turn), shift
    return PoseSeries(frame @ series.matrices, series.times_s, series.labels, series.skipped)


def _tracked(setup, perturb, plane, **options):
    robot = SimRobotDriver(setup, perturb)
    tracker = SimTracker(setup, robot, **options)
    m = maneuver(setup, plane)
    tracker.start()
    robot.execute(m.joint_names, m.times_s, m.q)
    return tracker.poses(), tracker.tool, m


def test_no_registration_and_the_sign_of_the_first_excursion(eye5dof):
    poses, tool, m = _tracked(eye5dof, PERTURBATIONS[1], "xz", noise_mm=0.0, noise_deg=0.0)
    base = evaluate_poses(poses, tool, bootstrap_samples=0)
    moved = evaluate_poses(
        _moved(poses, np.array([2.0, -0.5, 1.0]), np.array([300.0, 10.0, -90.0])),
        tool,
        bootstrap_samples=0,
    )
    assert moved["rcm_to_tip_mm"] == pytest.approx(base["rcm_to_tip_mm"], abs=1e-9)
    assert moved["deviation_deg"] == pytest.approx(base["deviation_deg"], abs=1e-9)
    assert base["deviation_deg"] < -5.0  # the cameras': -8.3 deg for this perturbation
    reversed_angles = -np.interp(
        np.linspace(0, 1, len(poses)), np.linspace(0, 1, len(m.q)), m.angles_rad
    )
    flipped = evaluate_poses(poses, tool, commanded_rad=reversed_angles, bootstrap_samples=0)
    assert flipped["deviation_deg"] == pytest.approx(-base["deviation_deg"], abs=1e-9)


def test_the_tracker_sees_out_of_the_plane(eye5dof):
    """A needle axis 2 degrees off its true direction sweeps a cone: the tracker reports the
    tilt out of the sweep plane, which a camera looking along the normal cannot see."""
    poses, tool, _ = _tracked(eye5dof, None, "xz", noise_mm=0.0, noise_deg=0.0)
    assert (
        abs(evaluate_poses(poses, tool, bootstrap_samples=0)["out_of_plane_deviation_deg"]) < 1e-6
    )
    normal = np.cross(tool.axis, [1.0, 0.0, 0.0])
    tilted_axis = pin.exp3(np.radians(2.0) * normal / np.linalg.norm(normal)) @ tool.axis
    tilted = ToolDefinition(tool.tip_mm, tilted_axis, tool.needle_length_mm)
    result = evaluate_poses(poses, tilted, bootstrap_samples=0)
    assert abs(result["out_of_plane_deviation_deg"]) > 0.5
    assert result["rcm_scatter_mm"] < 0.01  # the lines still nearly meet in 3-D


def test_noise_and_dropped_frames_are_reported(eye5dof):
    poses, tool, _ = _tracked(eye5dof, None, "xy", drop_fraction=0.1, seed=3)
    result = evaluate_poses(poses, tool, "xy", bootstrap_samples=50)
    assert (
        result["frames_skipped"] > 0
        and result["frames_used"] + result["frames_skipped"] == result["frames"]
    )
    assert abs(result["rcm_to_tip_mm"] - 20.0 - 0.0) < 1.0  # nominal robot: the commanded 20 mm
    assert 0 < result["rcm_to_tip_std_mm"] < 0.2


def test_evaluate_poses_command(cli, eye5dof, tmp_path):
    poses, tool, _ = _tracked(eye5dof, PERTURBATIONS[0], "xz", noise_mm=0.0, noise_deg=0.0)
    csv = write_ndi_csv(tmp_path / "xz.csv", poses.matrices)
    save_tool(tmp_path / "tool.yaml", tool)
    done = cli(
        "evaluate", "--poses", csv, "--tool", tmp_path / "tool.yaml", "--plane", "xz", "--json"
    )
    assert done.code == 0, done.err
    doc = json.loads(done.out)
    assert doc["plane"] == "xz" and doc["rcm_to_tip_mm"] == pytest.approx(21.5, abs=0.005)
    assert {"rcm_point_mm", "rcm_scatter_mm", "out_of_plane_deviation_deg"} <= set(doc)
    assert cli("evaluate", "--poses", csv, "--tool", tmp_path / "tool.yaml").code == 0
    missing = cli("evaluate", "--poses", csv)
    assert missing.code == 2 and "--tool" in missing.err
    no_dir = cli("evaluate", "--pixel-size-mm", "0.01", "--needle-length-mm", "35")
    assert no_dir.code == 2 and len(no_dir.err_lines) == 1
