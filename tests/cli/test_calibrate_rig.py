"""``rcmcal calibrate`` with a rig: robot and camera drivers, the rig file, the dry run."""

from __future__ import annotations

import json

import pytest

SMALL = ["--width", "1006", "--height", "759", "--pixel-size-mm", "0.064"]
SMALL_CAMERA = "{driver: sim, options: {width: 1006, height: 759, pixel_size_mm: 0.064}}"


@pytest.mark.slow
def test_a_rig_file_drives_the_loop(cli, tmp_path):
    pytest.importorskip("pybullet")
    rig = tmp_path / "rig.yaml"
    rig.write_text(
        f"robot: {{driver: pybullet, options: {{seed: 5}}}}\n"
        f"cameras: {{xz: {SMALL_CAMERA}, xy: {SMALL_CAMERA}}}\n"
        "tolerance: {position_mm: 0.2, deviation_deg: 0.5}\nmethod: rules\n"
    )
    out = tmp_path / "calibrated.urdf"
    result = cli("calibrate", "eye5dof", "--rig", rig, "-o", out, "--json")
    assert result.code == 0, result.err
    doc = json.loads(result.out)
    assert doc["converged"] and doc["method"] == "rules"
    assert doc["tolerance"] == {"position_mm": 0.2, "deviation_deg": 0.5}
    assert all("true" in p for p in doc["parameters"].values())  # the dry run's hidden robot
    for plane, true in doc["simulation"]["true_final"].items():  # within tolerance in truth too
        assert abs(true["position_error_mm"]) < 0.2 and abs(true["deviation_deg"]) < 0.5, plane
    assert out.is_file()


@pytest.mark.slow
def test_the_dry_run_replaces_the_rigs_drivers(cli, tmp_path):
    pytest.importorskip("pybullet")
    rig = tmp_path / "rig.yaml"
    rig.write_text(
        "robot: {driver: labarm, options: {host: 10.0.0.2}}\n"
        "cameras: {xz: {driver: basler}, xy: {driver: basler}}\n"
    )
    seeds = ["--assembly-seed", "2", "--noise-seed", "2"]
    result = cli("calibrate", "eye5dof", "--rig", rig, "--dry-run", *seeds, *SMALL, "--json")
    assert result.code == 0, result.err
    doc = json.loads(result.out)
    assert doc["converged"] and set(doc["simulation"]["true_final"]) == {"xz", "xy"}
    assert all("true" in p for p in doc["parameters"].values())


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--robot-driver", "nope"], "unknown robot driver 'nope'"),
        (["--robot-option", "sed=3"], "did you mean 'seed'"),
        (["--camera-option", "xz:widht=3"], "did you mean 'width'"),
        (["--camera-option", "yz:width=3"], "no plane 'yz'"),
        (["--camera", "xz"], "give PLANE=CAMERA.yaml"),
        (["--camera-driver", "opencv", "--camera-option", "source=0"], "gives no scale"),
        (["--driver", "nope"], "unknown robot driver 'nope'"),  # the short form
        (["--robot-driver", "pybullet", "--perturb", "d5=1"], "--perturb is an option of the sim"),
        (["--camera-driver", "opencv", "--width", "640"], "--width is an option of the sim"),
        (["--rig", "missing.yaml"], "cannot read rig file"),
    ],
)
def test_bad_rig_flags_are_one_line(cli, tmp_path, argv, message):
    out = tmp_path / "out.urdf"
    result = cli("calibrate", "eye5dof", *argv, "-o", out)
    assert result.code == 2 and message in result.err and len(result.err_lines) == 1
    assert not out.exists()


def test_a_missing_camera_stops_before_the_robot_moves(cli, tmp_path):
    pytest.importorskip("pypylon")
    # no PYLON_CAMEMU: no camera at all; the simulated robot would record any motion
    result = cli(
        "calibrate",
        "eye5dof",
        "--camera-driver",
        "basler",
        "--camera-option",
        "xz:serial=40012345",
        "--camera",
        f"xz={tmp_path / 'none.yaml'}",
    )
    assert result.code == 2 and len(result.err_lines) == 1


@pytest.mark.slow
def test_the_default_is_the_sim_robot_watched_by_sim_cameras(cli):
    """Without rig flags ``calibrate`` runs the ``sim`` robot driver and ``sim`` cameras through
    the rig path; ``--driver sim`` (the short form of ``--robot-driver sim``) and the two driver
    kinds named in full are that same run: the same frames, measurements and updates."""
    argv = ["calibrate", "eye5dof", "--perturb", "d5=1.2,o2=-0.7", "--noise-seed", "5", *SMALL]
    argv.append("--json")
    default = cli(*argv)
    short = cli(*argv, "--driver", "sim")
    named = cli(*argv, "--robot-driver", "sim", "--camera-driver", "sim")
    assert default.code == short.code == named.code == 0, default.err + short.err + named.err
    iterations = json.loads(default.out)["iterations"]
    assert json.loads(short.out)["iterations"] == json.loads(named.out)["iterations"] == iterations
    assert "true" in json.loads(default.out)["parameters"]["d5"]  # the hidden sim robot


def test_the_arguments_become_one_plan(tmp_path):
    """Every name resolved once, at the command: the segmenter an instance, the rig's drivers
    built, the tolerance, method and track settled, before anything moves."""
    from rcmcal.calibration.plan import CalibrationPlan
    from rcmcal.cli.commands.calibrate import build_plan
    from rcmcal.cli.parser import build_parser
    from rcmcal.drivers.rig_session import RigMeasurement

    rig = tmp_path / "rig.yaml"
    rig.write_text("method: rules\nmax_iterations: 3\ntolerance: {position_mm: 0.3}\n")
    argv = ["calibrate", "eye5dof", "--rig", str(rig), "--no-follow", "--assembly-seed", "4"]
    argv += ["--noise-seed", "4", *SMALL]
    args = build_parser().parse_args(argv)
    assert args.follow is False and build_parser().parse_args(argv[:2]).follow is True
    plan = build_plan(args)
    assert isinstance(plan, CalibrationPlan) and isinstance(plan.source, RigMeasurement)
    assert (plan.settings.method, plan.settings.max_iterations) == ("rules", 3)
    assert plan.protocol.tolerance.position_mm == 0.3  # the rig's, the rest the protocol's
    assert plan.protocol.tolerance.deviation_deg == 1.0
    source = plan.source
    assert callable(source.segmenter.segment) and source.follow is False
    assert source.robot_label == "sim" and set(source.plane_cameras) == {"xz", "xy"}
    assert source.plane_cameras["xz"].pixel_size_mm == 0.064
    assert plan.joint_limits is None and source.truth() is not None  # the hidden sim robot


@pytest.mark.parametrize(
    "command",
    [["calibrate", "eye5dof"], ["evaluate", "DIR", "--pixel-size-mm", "0.016"]],
)
def test_no_track_stays_the_older_name_of_no_follow(command):
    from rcmcal.cli.parser import build_parser

    assert build_parser().parse_args(command).follow is True
    assert build_parser().parse_args([*command, "--no-track"]).follow is False
    assert build_parser().parse_args([*command, "--no-follow"]).follow is False


def test_a_session_measurement_takes_its_segmenter_and_following():
    from rcmcal_plugins.opencv_segmenter import OpenCVSegmenter

    from rcmcal.drivers.rig_session import RigMeasurement

    class Camera:
        pixel_size_mm, camera_model = 0.04, None

    class Session:
        robot, cameras = object(), {"xz": Camera()}

    segmenter = OpenCVSegmenter()
    session = Session()
    source = RigMeasurement.of_session(session, 35.0, segmenter, follow=False)
    assert source.segmenter is segmenter and source.follow is False
    assert source.joint_limits is None and source.spool is False
    assert source.robot_driver is session.robot
    camera = source.plane_cameras["xz"]
    assert camera.driver is session.cameras["xz"] and camera.pixel_size_mm == 0.04
    assert RigMeasurement.of_session(session, 35.0, segmenter, spool=True).spool is True


# -- rigs are exact: no plane is measured by a camera nobody asked for ------------------------


def _rig_file(tmp_path, cameras: str) -> str:
    rig = tmp_path / "rig.yaml"
    rig.write_text(f"robot: {{driver: labarm}}\ncameras: {cameras}\n")
    return str(rig)


@pytest.mark.parametrize(
    "cameras, message",
    [
        (  # a misspelt plane: xz would have fallen back to a simulated camera
            "{zx: {driver: basler, options: {serial: '1'}}, xy: {driver: basler}}",
            "cameras.zx: the robot has no plane 'zx' (planes: xz, xy); did you mean xz?",
        ),
        (  # a camera for a plane the robot lacks was dropped silently
            "{xz: {driver: basler}, xy: {driver: basler}, yz: {driver: basler}}",
            "cameras.yz: the robot has no plane 'yz'",
        ),
        (  # a real camera on one plane, none on the other
            "{xz: {driver: basler}}",
            "plane xy has no camera, while plane xz is measured by a basler camera",
        ),
        (  # likewise with simulated cameras named explicitly beside a real one
            f"{{xz: {SMALL_CAMERA}, xyy: {{driver: basler}}}}",
            "did you mean xy?",
        ),
    ],
)
def test_a_rig_names_exactly_the_robots_planes(cli, tmp_path, cameras, message):
    out = tmp_path / "out.urdf"
    result = cli("calibrate", "eye5dof", "--rig", _rig_file(tmp_path, cameras), "-o", out)
    assert result.code == 2 and len(result.err_lines) == 1, result.err
    assert message in result.err
    assert not out.exists()


def test_a_misspelt_plane_in_the_flags_gets_a_did_you_mean(cli, tmp_path):
    result = cli("calibrate", "eye5dof", "--camera", f"zx={tmp_path / 'c.yaml'}")
    assert result.code == 2 and "no plane 'zx'" in result.err and "did you mean xz?" in result.err


@pytest.mark.slow
def test_the_dry_run_alone_fills_the_planes_with_simulated_cameras(cli, tmp_path):
    pytest.importorskip("pybullet")
    rig = _rig_file(tmp_path, "{xz: {driver: basler, options: {serial: '40012345'}}}")
    result = cli("calibrate", "eye5dof", "--rig", rig, "--dry-run", *SMALL, "--max-iterations", "1")
    assert result.code in (0, 1), result.err
    assert "cameras xz sim, xy sim" in result.err  # asked for: simulation


def test_the_banner_names_each_camera_driver_and_its_device():
    from rcmcal.drivers.rig import CameraChoice

    assert CameraChoice("basler", {"serial": "40012345"}).label == "basler (serial 40012345)"
    assert (
        CameraChoice("ros", {"topic": "/cam_xz/image_raw"}).label == "ros (topic /cam_xz/image_raw)"
    )
    assert CameraChoice("sim", {"width": 2000}).label == "sim"
