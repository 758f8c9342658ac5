"""The calibration loop measured by a tracker: the sim tracker, recorded files, the rig file's
``tracker:`` section, the drivers as plugins, and the ndi driver failing in one line."""

from __future__ import annotations

import json

import numpy as np
import pytest
from rcmcal_plugins import ndi_tracker, recorded_tracker, sim_tracker

from rcmcal.analysis.analyzer import AnalysisSettings, analyse
from rcmcal.analysis.protocol import build_protocol
from rcmcal.calibration import CalibrationLoop, LoopSettings
from rcmcal.calibration.tracked import TrackerMeasurement
from rcmcal.drivers.rig import RigError, parse_rig
from rcmcal.sim.drivers import SimRobotDriver
from rcmcal.sim.tracker import SimTracker
from rcmcal.sim.world import simulation_truth
from rcmcal.testing import registry_with
from rcmcal.tracking.driver import RecordedTracker
from rcmcal.tracking.ndi import NdiTracker
from rcmcal.tracking.poses import TrackingError
from tests.tracking.synthetic import write_matrix_folder, write_plus

PAPER_CORRECTIONS = "d5=2.65,o2=-1.8,l2=-1.42"


def calibrate(setup, perturb, **tracker_options):
    protocol = build_protocol(analyse(setup, AnalysisSettings()))
    robot = SimRobotDriver(setup, perturb)
    source = TrackerMeasurement(robot, SimTracker(setup, robot, **tracker_options))
    result = CalibrationLoop(setup, protocol, source, LoopSettings()).run()
    return result, simulation_truth(setup, protocol, robot.physical, result.software)


def test_the_loop_converges_through_the_sim_tracker(eye5dof):
    """Default tracker noise (0.1 mm, 0.05 deg, 2 % dropped frames)."""
    result, truth = calibrate(eye5dof, PAPER_CORRECTIONS, drop_fraction=0.02)
    assert result.converged and all(n <= 3 for n in result.maneuvers.values())
    for it in result.iterations:  # the tracker's figures, every maneuver (issue 35)
        shown = it["tracker"]
        assert len(shown["rcm_point_mm"]) == 3 and 0 <= shown["rcm_scatter_mm"] < 1.0
        assert abs(shown["out_of_plane_deviation_deg"]) < 1.0, it["plane"]  # signed
        assert shown["out_of_plane_range_mm"] >= 0
    for plane, error in truth["true_final"].items():
        assert abs(error["position_error_mm"]) < 0.05, plane
        assert abs(error["deviation_deg"]) < 1.0, plane


@pytest.mark.slow
def test_vs060_converges_through_the_sim_tracker(vs060):
    result, truth = calibrate(vs060, "joint_6.z=1.7,holder_d6.x=-2.2,holder_d7.y=2.9")
    assert result.converged and all(n <= 3 for n in result.maneuvers.values())
    assert all(abs(e["position_error_mm"]) < 0.1 for e in truth["true_final"].values())


def test_recorded_files_replay_one_recording_per_maneuver(eye5dof, tmp_path):
    robot = SimRobotDriver(eye5dof, "d5=1.5")
    sim = SimTracker(eye5dof, robot, noise_mm=0.0, noise_deg=0.0)
    controller = eye5dof.controller()
    for index, spec in enumerate(eye5dof.plane_specs):
        m = controller.maneuver(spec.name, np.array(spec.normal), samples_per_cycle=24)
        sim.start()
        robot.execute(m.joint_names, m.times_s, m.q)
        poses = sim.poses().matrices
        if index == 0:
            write_matrix_folder(tmp_path / "rec" / f"{index}_{spec.name}", poses)
        else:
            write_plus(tmp_path / "rec" / f"{index}_{spec.name}.mha", poses)
    recorded = RecordedTracker(str(tmp_path / "rec"))
    source = TrackerMeasurement(robot, recorded, sim.tool)
    for spec in eye5dof.plane_specs:
        m = controller.maneuver(spec.name, np.array(spec.normal), samples_per_cycle=24)
        assert source.measure(spec.name, m).rcm_to_tip_mm == pytest.approx(21.5, abs=0.005)
    with pytest.raises(TrackingError, match="all 2 recordings are used"):
        recorded.start()


def test_the_tracker_drivers_are_plugins(eye5dof):
    registry = registry_with(sim_tracker, ndi_tracker, recorded_tracker)
    assert sorted(registry.tracker_drivers) == ["ndi", "recorded", "sim"]
    assert registry.tracker_driver("ndi").requires == ("sksurgerynditracker",)
    spec = registry.tracker_driver("sim")
    robot = SimRobotDriver(eye5dof, None)
    tracker = spec.factory(setup=eye5dof, robot=robot, noise_mm=0.2)
    assert tracker.noise_mm == 0.2 and tracker.tool.needle_length_mm == 35.0
    for module in (sim_tracker, ndi_tracker, recorded_tracker):
        assert module.rcmcal_tracker_drivers()[0].name in registry.tracker_drivers


def test_no_ndi_tracker_answering_is_one_line(tmp_path):
    rom = tmp_path / "needle.rom"
    rom.write_bytes(b"\x00" * 16)
    tracker = NdiTracker("polaris", str(rom), serial_port=str(tmp_path / "no-such-port"))
    with pytest.raises(
        TrackingError, match=r"^no NDI tracker answered \(ndi polaris on .*no-such-port\)"
    ) as info:
        tracker.open()
    assert "\n" not in str(info.value)
    with pytest.raises(TrackingError, match="needs the marker's .rom file"):
        NdiTracker("polaris")


def test_the_rig_file_has_a_tracker_section(tmp_path):
    (tmp_path / "tool.yaml").write_text("tip_in_marker_mm: [0, 0, 1]\n")
    rig = parse_rig(
        {"tracker": {"driver": "ndi", "options": {"rom": "x.rom"}, "tool": "tool.yaml"}},
        "rig.yaml",
        tmp_path,
    )
    assert rig.tracker.driver == "ndi" and rig.tracker.tool_file == str(tmp_path / "tool.yaml")
    assert rig.tracker.options == {"rom": "x.rom"}
    with pytest.raises(RigError, match="rig.yaml: tracker.tool: .* not found"):
        parse_rig({"tracker": {"driver": "sim", "tool": "none.yaml"}}, "rig.yaml", tmp_path)
    with pytest.raises(RigError, match="unknown key tracker.rom"):
        parse_rig({"tracker": {"driver": "sim", "rom": "x"}}, "rig.yaml", tmp_path)


@pytest.mark.slow
def test_calibrate_with_the_sim_tracker_command(cli, tmp_path):
    out = tmp_path / "cal.urdf"
    done = cli(
        "calibrate",
        "eye5dof",
        "--tracker-driver",
        "sim",
        "--perturb",
        PAPER_CORRECTIONS,
        "-o",
        out,
        "--json",
    )
    assert done.code == 0, done.err
    doc = json.loads(done.out)
    assert doc["converged"] and all(n <= 3 for n in doc["maneuvers"].values())
    assert all(abs(e["position_error_mm"]) < 0.05 for e in doc["simulation"]["true_final"].values())
    bad = cli("calibrate", "eye5dof", "--tool", tmp_path / "t.yaml")
    assert bad.code == 2 and "--tracker-driver" in bad.err


def test_the_tracker_is_shown_in_the_console_and_the_report(eye5dof):
    """The console line of each maneuver and the report name the tracker and its figures."""
    from types import SimpleNamespace

    from rcmcal.cli.commands.calibrate_output import calibration_document
    from rcmcal.report.html import render_report

    protocol = build_protocol(analyse(eye5dof, AnalysisSettings()))
    robot = SimRobotDriver(eye5dof, PAPER_CORRECTIONS)
    source = TrackerMeasurement(robot, SimTracker(eye5dof, robot))
    lines: list[str] = []
    loop = CalibrationLoop(eye5dof, protocol, source, LoopSettings(), progress=lines.append)
    result = loop.run()
    measured = [line for line in lines if "position error" in line and "maneuver" in line]
    assert measured and all("tracker RCM (" in line and "out of plane" in line for line in measured)
    plan = SimpleNamespace(setup=eye5dof, protocol=protocol)
    document = calibration_document(plan, result, None, None)
    assert all("tracker" in it for it in document["iterations"])
    page = render_report(eye5dof, protocol, result, document)
    assert "<h2>What the tracker measured</h2>" in page
    assert "measured by the tracker" in page and "seen by the plane's camera" not in page
    assert "while the tracker follows the marker" in page
