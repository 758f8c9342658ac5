"""The adjust-test loop on the simulated driver (reduced camera resolution and frame count)."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from rcmcal_plugins.opencv_segmenter import OpenCVSegmenter

from rcmcal.analysis.analyzer import AnalysisSettings, analyse
from rcmcal.analysis.protocol import build_protocol
from rcmcal.analysis.protocol_io import load_protocol
from rcmcal.calibration import (
    CalibrationLoop,
    GeometricMeasurement,
    LoopSettings,
    MeasurementSource,
    PlaneReading,
    PlaneResidual,
    StepBounds,
    rules_update,
    run_calibration,
)
from rcmcal.drivers.rig_session import RigMeasurement
from rcmcal.errors import ManeuverError
from rcmcal.robot.model import RobotModel
from rcmcal.robot.rcm import check_trajectory
from rcmcal.sim.scene import CameraSettings
from rcmcal.sim.world import SimulatedSession, parse_perturbation

FAST_CAMERA = CameraSettings(width=1600, height=1200, pixel_size_mm=0.04)
PAPER_CORRECTIONS = "d5=2.65,o2=-1.8,l2=-1.42"


def fast_protocol(setup):
    return build_protocol(analyse(setup, AnalysisSettings(samples_per_cycle=24)))


@pytest.fixture(scope="module")
def eye_protocol(eye5dof):
    return fast_protocol(eye5dof)


@pytest.fixture(scope="module")
def vs_protocol(vs060):
    return fast_protocol(vs060)


def frames_of(session):
    """The session's frames, measured by the OpenCV segmenter and the estimator."""
    return RigMeasurement.of_session(
        session, session.setup.needle_length_m * 1e3, OpenCVSegmenter()
    )


def run(setup, protocol, perturb, method="gauss-newton", **settings):
    session = SimulatedSession(setup, parse_perturbation(setup, perturb), FAST_CAMERA)
    source = frames_of(session)
    loop = CalibrationLoop(setup, protocol, source, LoopSettings(method=method, **settings))
    return loop.run(), session


@pytest.mark.slow
def test_paper_corrections_come_back(eye5dof, eye_protocol):
    result, session = run(eye5dof, eye_protocol, PAPER_CORRECTIONS)
    assert result.converged
    assert result.maneuvers == {"xz": 2, "xy": 2}  # one update, then the verifying maneuver
    truth = session.truth()
    for alias in ("d5", "o2", "l2"):
        name = eye5dof.canonical(alias)
        assert abs(result.software.values[name] - truth.values[name]) < 0.05e-3, alias


@pytest.mark.slow
def test_vs060_random_assembly_converges_in_one_update(vs060, vs_protocol):
    session = SimulatedSession(
        vs060, {"joint_6.z": 1.7e-3, "holder_d6.x": -2.2e-3, "holder_d7.y": 2.9e-3}, FAST_CAMERA
    )
    result = CalibrationLoop(vs060, vs_protocol, frames_of(session), LoopSettings()).run()
    assert result.converged and result.maneuvers == {"xz": 2, "yz": 2}


@pytest.mark.slow
def test_rules_method_converges_plane_by_plane(eye5dof, eye_protocol):
    result, _ = run(eye5dof, eye_protocol, PAPER_CORRECTIONS, method="rules")
    assert result.converged
    assert all(n >= 2 for n in result.maneuvers.values())
    for error in result.final.values():
        assert abs(error.position_error_mm) < 0.5 and abs(error.deviation_deg) < 1.0


def scaled_gains(protocol, factor):
    steps = tuple(
        dataclasses.replace(
            s, gains={r: {n: factor * g for n, g in t.items()} for r, t in s.gains.items()}
        )
        for s in protocol.steps
    )
    return dataclasses.replace(protocol, steps=steps)


@pytest.mark.slow
def test_wrong_gains_stop_the_loop(eye5dof, eye_protocol):
    bad = scaled_gains(eye_protocol, -3)
    result, _ = run(eye5dof, bad, "d5=1.0", method="rules", max_step_mm=50.0)
    assert not result.converged
    assert "grew on two consecutive" in result.stop_reason


def test_updates_are_bounded(eye5dof, eye_protocol):
    bounds = StepBounds(max_step_mm=5.0)
    changes = rules_update(eye_protocol, "xz", PlaneResidual(40.0, 0.0), bounds, eye5dof.model)
    assert changes[eye5dof.canonical("d5")] == pytest.approx(5.0)


def test_trajectory_outside_limits_is_refused_before_moving(eye5dof):
    q = np.zeros((3, 5))
    q[2, 3] = 1.0  # theta2 at 57 degrees
    with pytest.raises(ManeuverError, match="refusing to move"):
        check_trajectory(eye5dof.model, eye5dof.model.joint_names, q)
    jump = np.zeros((2, 5))
    jump[1, 3] = 0.2
    with pytest.raises(ManeuverError, match="jumps"):
        check_trajectory(eye5dof.model, eye5dof.model.joint_names, jump)


CLI_FAST = ["--width", "1600", "--height", "1200", "--pixel-size-mm", "0.04"]


@pytest.fixture(scope="module")
def fast_protocol_file(tmp_path_factory, eye5dof):
    import yaml

    from rcmcal.analysis.protocol_io import dump_yaml

    path = tmp_path_factory.mktemp("cal") / "eye.yaml"
    path.write_text(dump_yaml(fast_protocol(eye5dof)))
    yaml.safe_load(path.read_text())
    return path


@pytest.mark.slow
def test_cli_calibrate_json_urdf_and_report(tmp_path, cli, fast_protocol_file):
    out_urdf, report = tmp_path / "cal.urdf", tmp_path / "report.html"
    res = cli(
        "calibrate",
        "eye5dof",
        "--protocol",
        str(fast_protocol_file),
        "--perturb",
        PAPER_CORRECTIONS,
        *CLI_FAST,
        "-o",
        str(out_urdf),
        "--report",
        str(report),
        "--json",
    )
    doc = json.loads(res.out)
    assert res.code == 0 and doc["converged"]
    for key in (
        "converged",
        "method",
        "maneuvers",
        "iterations",
        "final",
        "parameters",
        "output_urdf",
    ):
        assert key in doc
    assert doc["parameters"]["d5"]["calibrated"] == pytest.approx(68.55, abs=0.05)
    assert doc["parameters"]["d5"]["nominal"] == pytest.approx(65.9)
    calibrated = RobotModel.load(out_urdf)
    assert calibrated.values["d5.x"] == pytest.approx(0.06855, abs=5e-5)
    assert RobotModel.from_xml(calibrated.to_xml()).values == calibrated.values
    text = report.read_text()
    assert "<table>" in text and "Every maneuver" in text and "Calibrated: within tolerance" in text
    assert text.count("<svg class='figure'") == 4  # 2 before/after charts, a figure per plane


@pytest.mark.slow
def test_cli_not_converged_exits_1(tmp_path, cli, fast_protocol_file):
    target = tmp_path / "cal.urdf"
    res = cli(
        "calibrate",
        "eye5dof",
        "--protocol",
        str(fast_protocol_file),
        "--perturb",
        "o1=3",
        *CLI_FAST,
        "--max-iterations",
        "1",
        "--tolerance-mm",
        "0.01",
        "-o",
        str(target),
        "--keep-unconverged",  # issue 32: without it an unconverged loop writes no URDF
        "--json",
    )
    doc = json.loads(res.out)
    assert res.code == 1 and not doc["converged"]
    assert RobotModel.load(target).checksum  # the best verified parameters, a loadable URDF
    assert "NOT CONVERGED" in target.read_text() and doc["output_urdf"] == str(target)


@pytest.mark.parametrize(
    "argv, message",
    [
        (["calibrate", "eye5dof", "--driver", "nope"], "unknown robot driver 'nope'"),
        (["calibrate", "eye5dof", "--perturb", "d9=1"], "unknown parameter 'd9'"),
        (["calibrate", "eye5dof", "--perturb", "d5"], "NAME=VALUE"),
        (["calibrate", "eye5dof", "--segmenter", "nope"], "nope"),
        (["calibrate", "eye5dof", "--protocol", "/no/such.yaml"], "not found"),
        (["calibrate", "vs060", "--protocol", "PROTOCOL"], "different robot"),
    ],
)
def test_calibrate_bad_input(cli, argv, message, fast_protocol_file, tmp_path):
    argv = [str(fast_protocol_file) if a == "PROTOCOL" else a for a in argv]
    res = cli(*argv, "-o", str(tmp_path / "x.urdf"))
    assert res.code == 2 and message in res.err and len(res.err_lines) == 1, res.err
    assert not (tmp_path / "x.urdf").exists()


def measured_files(tmp_path, setup, protocol_file, perturb):
    from rcmcal.analysis.analyzer import PlaneAnalyzer

    protocol = load_protocol(protocol_file)
    physical = setup.model.with_deltas(parse_perturbation(setup, perturb))
    measured = PlaneAnalyzer(setup, protocol.maneuver).measure(physical)
    files = []
    for plane, m in measured.items():
        path = tmp_path / f"{plane}.json"
        path.write_text(
            json.dumps({"rcm_to_tip_mm": m.rcm_to_tip_mm, "deviation_deg": m.deviation_deg})
        )
        files += ["--measured", f"{plane}={path}"]
    return files


def test_update_command_from_evaluate_results(tmp_path, cli, fast_protocol_file, eye5dof):
    files = measured_files(tmp_path, eye5dof, fast_protocol_file, PAPER_CORRECTIONS)
    out = tmp_path / "next.urdf"
    res = cli("update", "--protocol", fast_protocol_file, *files, "-o", out, "--json")
    doc = json.loads(res.out)
    assert res.code == 0
    assert doc["updates"]["d5"] == pytest.approx(2.65, abs=1e-6)
    assert doc["updates"]["o2"] == pytest.approx(-1.8, abs=1e-6)
    assert RobotModel.load(out).values["l2.y"] == pytest.approx(0.04758, abs=1e-9)


@pytest.mark.slow
def test_error_outside_the_instrument_parameters_is_reported(eye5dof, eye_protocol):
    """o1 is not an instrument parameter: XZ position sees d5 + o1, XY sees d5 alone, so the
    best fit splits the error and the loop says it cannot explain the measurements."""
    result, _ = run(eye5dof, eye_protocol, "o1=2.0")
    assert not result.converged
    assert "cannot explain the measurements" in result.stop_reason
    assert "looks like o1" in result.stop_reason
    assert result.maneuvers == {"xz": 2, "xy": 2}


# -- the measurement seam, the best verified parameters, the rules fix, write safety --------


def test_geometric_measurement_plugs_into_run_calibration(eye5dof, eye_protocol):
    physical = eye5dof.model.with_deltas(parse_perturbation(eye5dof, PAPER_CORRECTIONS))
    result = run_calibration(eye5dof, eye_protocol, GeometricMeasurement(eye5dof, physical))
    assert result.converged and result.maneuvers == {"xz": 2, "xy": 2}
    name = eye5dof.canonical("d5")
    assert result.software.values[name] == pytest.approx(physical.values[name], abs=1e-6)


class WorseEveryTime(MeasurementSource):
    """A measurement source whose position error grows by 1 mm with every maneuver, whatever
    is commanded."""

    def __init__(self, target_mm):
        self.target_mm, self.calls = target_mm, 0

    def measure(self, plane, maneuver):
        self.calls += 1
        return PlaneReading(self.target_mm + 1.0 * self.calls, 0.0)


def test_a_source_must_declare_its_joint_limits(eye5dof, eye_protocol):
    """The loop reads what it needs from a source's type, no probing: ``measure`` and
    ``joint_limits`` (subclassing ``MeasurementSource`` gives it ``None``)."""

    class Bare:
        def measure(self, plane, maneuver):
            return PlaneReading(20.0, 0.0)

    with pytest.raises(TypeError, match="measure\\(plane, maneuver\\) and joint_limits"):
        run_calibration(eye5dof, eye_protocol, Bare())
    assert WorseEveryTime(20.0).joint_limits is None


def test_the_plan_runs_the_loop(eye5dof, eye_protocol):
    from rcmcal.calibration import CalibrationPlan

    physical = eye5dof.model.with_deltas(parse_perturbation(eye5dof, PAPER_CORRECTIONS))
    plan = CalibrationPlan(eye5dof, eye_protocol, GeometricMeasurement(eye5dof, physical))
    result = plan.run()
    assert result.converged and result.maneuvers == {"xz": 2, "xy": 2}
    assert plan.joint_limits is None and plan.settings == LoopSettings()


def test_a_diverging_loop_returns_the_best_verified_parameters(eye5dof, eye_protocol):
    source = WorseEveryTime(eye_protocol.rcm_distance_mm)
    result = run_calibration(eye5dof, eye_protocol, source)
    assert not result.converged and "best verified" in result.stop_reason
    assert result.last_software.values != result.software.values
    # the first maneuvers (the starting model, measured in both planes) had the smallest error
    assert result.software.values == eye5dof.model.values
    first = {m.plane: m.error for m in result.measurements[:2]}
    assert result.final == first


def test_a_rules_loop_diverging_in_its_first_plane_returns_the_start(eye5dof, eye_protocol):
    physical = eye5dof.model.with_deltas(parse_perturbation(eye5dof, "d5=1.0"))
    bad = scaled_gains(eye_protocol, -3)
    settings = LoopSettings(method="rules", max_step_mm=50.0)
    result = run_calibration(eye5dof, bad, GeometricMeasurement(eye5dof, physical), settings)
    assert not result.converged and "starting parameters" in result.stop_reason
    assert result.software.values == eye5dof.model.values
    assert result.last_software.values != eye5dof.model.values


def test_rules_with_both_planes_measured_correct_d5_once(
    tmp_path, cli, fast_protocol_file, eye5dof
):
    """Issue 10: d5 is the position parameter of both planes; both see the same 1.5 mm."""
    files = measured_files(tmp_path, eye5dof, fast_protocol_file, "d5=1.5")
    results = {}
    for method in ("rules", "gauss-newton"):
        out = tmp_path / f"{method}.urdf"
        res = cli("update", "--protocol", fast_protocol_file, *files, "--method", method,
                  "-o", out, "--json")  # fmt: skip
        assert res.code == 0, res.err
        results[method] = json.loads(res.out)["updates"]["d5"]
    assert results["rules"] == pytest.approx(1.5, abs=0.01)
    assert results["gauss-newton"] == pytest.approx(1.5, abs=0.01)


def test_calibrate_refuses_report_onto_the_urdf(cli, tmp_path, fast_protocol_file):
    same = tmp_path / "x.out"
    res = cli("calibrate", "eye5dof", "--protocol", fast_protocol_file, "-o", same,
              "--report", same)  # fmt: skip
    assert res.code == 2 and len(res.err_lines) == 1 and "same file" in res.err
    assert list(tmp_path.iterdir()) == []


def test_update_refuses_to_overwrite_its_protocol(cli, tmp_path, fast_protocol_file, eye5dof):
    import shutil

    protocol = tmp_path / "p.yaml"
    shutil.copy(fast_protocol_file, protocol)
    before = protocol.read_text()
    files = measured_files(tmp_path, eye5dof, protocol, "d5=1")
    res = cli("update", "--protocol", protocol, *files, "-o", protocol)
    assert res.code == 2 and len(res.err_lines) == 1 and "also an input" in res.err
    assert protocol.read_text() == before


@pytest.mark.parametrize("value", ["NaN", "Infinity", "true", '"1"', "1e400"])
def test_update_refuses_a_non_finite_measurement(cli, tmp_path, fast_protocol_file, value):
    bad = tmp_path / "xz.json"
    bad.write_text(f'{{"rcm_to_tip_mm": {value}, "deviation_deg": 0.0}}')
    out = tmp_path / "next.urdf"
    res = cli("update", "--protocol", fast_protocol_file, "--measured", f"xz={bad}", "-o", out)
    assert res.code == 2 and len(res.err_lines) == 1, res.err
    assert str(bad) in res.err and not out.exists()


def test_update_refuses_a_protocol_that_would_move_o1(cli, tmp_path, fast_protocol_file, eye5dof):
    import yaml

    doc = yaml.safe_load(fast_protocol_file.read_text())
    doc["identifiability"]["identifiable"].append("o1")
    edited = tmp_path / "edited.yaml"
    edited.write_text(yaml.safe_dump(doc))
    files = measured_files(tmp_path, eye5dof, fast_protocol_file, "o1=1")
    out = tmp_path / "next.urdf"
    res = cli("update", "--protocol", edited, *files, "-o", out)
    assert res.code == 2 and len(res.err_lines) == 1 and not out.exists()
    assert "'o1' is not an instrument parameter" in res.err and str(edited) in res.err


def test_the_tolerance_has_one_source(eye5dof, eye_protocol):
    """A replaced tolerance changes both the stop rule and the Gauss-Newton weighting."""
    from rcmcal.analysis.analyzer import Tolerance
    from rcmcal.calibration import gauss_newton_step

    physical = eye5dof.model.with_deltas(parse_perturbation(eye5dof, "d5=0.3"))
    source = GeometricMeasurement(eye5dof, physical)
    loose = run_calibration(eye5dof, eye_protocol, source)
    tight = run_calibration(eye5dof, eye_protocol.with_tolerance(Tolerance(0.1, 1.0)), source)
    assert loose.maneuvers == {"xz": 1, "xy": 1} and tight.maneuvers == {"xz": 2, "xy": 2}
    errors = {"xz": PlaneResidual(1.0, 0.0), "xy": PlaneResidual(-1.0, 0.0)}  # o1-like: unexplained
    bounds = StepBounds()
    _, at_half = gauss_newton_step(eye5dof, eye5dof.model, eye_protocol, errors, bounds)
    tenth = eye_protocol.with_tolerance(Tolerance(0.1, 1.0))
    _, at_tenth = gauss_newton_step(eye5dof, eye5dof.model, tenth, errors, bounds)
    assert at_tenth == pytest.approx(5 * at_half, rel=1e-3)
