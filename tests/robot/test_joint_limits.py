"""Joint acceleration limits: the joint_limits.yaml, the accelerations of a trajectory, the
maneuver's stretch, the refusal before anything moves, and every robot driver seeing them."""

from __future__ import annotations

import json
import math
import re
import textwrap

import numpy as np
import pytest
import yaml

from rcmcal.errors import ManeuverError
from rcmcal.robot.limits import (
    ACCELERATION_MARGIN,
    JointLimits,
    JointLimitsError,
    joint_accelerations,
    load_joint_limits,
    parse_joint_limits,
)
from rcmcal.robot.rcm import VELOCITY_MARGIN, check_trajectory, velocity_stretch

#: theta2's largest acceleration in eye5dof's default maneuver is about 2.5 rad/s^2 (the step
#: from rest at the start); 0.5 rad/s^2 makes it run about 2.3 times slower.
THETA2_LIMIT = 0.5


def limits_file(tmp_path, joints: dict, name: str = "joint_limits.yaml"):
    path = tmp_path / name
    path.write_text(yaml.safe_dump({"joint_limits": joints}))
    return path


@pytest.fixture(scope="module")
def plane(eye5dof):
    spec = eye5dof.plane_specs[0]
    return spec.name, np.asarray(spec.normal, float)


@pytest.fixture(scope="module")
def planned(eye5dof, plane):
    return eye5dof.controller().maneuver(*plane)


@pytest.fixture(scope="module")
def theta2_limits():
    return parse_joint_limits(
        {"joint_limits": {"theta2": {"has_acceleration_limits": True, "max_acceleration": 0.5}}},
        "limits.yaml",
    )


# -- the file -------------------------------------------------------------------------------


def test_a_moveit_joint_limits_file_is_read(tmp_path):
    path = tmp_path / "joint_limits.yaml"
    path.write_text(
        textwrap.dedent(
            """\
            default_velocity_scaling_factor: 0.1
            default_acceleration_scaling_factor: 0.1
            joint_limits:
              theta2:
                has_velocity_limits: true
                max_velocity: 0.5
                has_acceleration_limits: true
                max_acceleration: 2
                has_jerk_limits: false
                max_jerk: 0
              z:
                has_velocity_limits: false
                max_velocity: 9
                has_acceleration_limits: false
                max_acceleration: 0
              theta4:
                max_acceleration: 1.5
            """
        )
    )
    limits = load_joint_limits(path)
    assert limits.max_velocity == {"theta2": 0.5}
    assert limits.max_acceleration == {"theta2": 2.0, "theta4": 1.5}  # z's flags are off
    assert limits.source == str(path)


@pytest.mark.parametrize(
    "joints, message",
    [
        (
            {"theta2": {"max_acceleration": -1}},
            "joint_limits.theta2.max_acceleration must be a finite",
        ),
        (
            {"theta2": {"max_acceleration": "fast"}},
            "joint_limits.theta2.max_acceleration must be a number",
        ),
        ({"theta2": {"max_acceleration": float("inf")}}, "must be a finite number > 0"),
        (
            {"theta2": {"has_acceleration_limits": True}},
            "joint_limits.theta2.max_acceleration is missing",
        ),
        (
            {"theta2": {"has_acceleration_limits": "yes"}},
            "has_acceleration_limits must be true or false",
        ),
        (
            {"theta2": {"max_acceleraton": 1}},
            "unknown key joint_limits.theta2.max_acceleraton (known: has_velocity_limits, "
            "max_velocity, has_acceleration_limits, max_acceleration, has_deceleration_limits, "
            "max_deceleration, has_jerk_limits, max_jerk, has_effort_limits, max_effort, "
            "has_position_limits, min_position, max_position, angle_wraparound); "
            "did you mean joint_limits.theta2.max_acceleration?",
        ),
        ({"theta2": 3}, "joint_limits.theta2 must be a mapping"),
    ],
)
def test_bad_entries_name_the_key(tmp_path, joints, message):
    with pytest.raises(JointLimitsError, match="^" + str(tmp_path)) as info:
        load_joint_limits(limits_file(tmp_path, joints))
    assert message in str(info.value) and "\n" not in str(info.value)


@pytest.mark.parametrize(
    "text, message",
    [
        ("joint_limits: [1, 2]", "joint_limits must be a mapping of joint names"),
        ("- 1\n- 2\n", "expected a mapping with joint_limits, got list"),
        ("joint_limits: {a: {max_acceleration: 1}}\nspeed: 3\n", "unknown key speed"),
        ("joint_limits: {a: [", "not valid YAML"),
    ],
)
def test_bad_documents_are_one_line(tmp_path, text, message):
    path = tmp_path / "limits.yaml"
    path.write_text(text)
    with pytest.raises(JointLimitsError, match=message):
        load_joint_limits(path)


def test_a_missing_file_is_one_line(tmp_path):
    with pytest.raises(JointLimitsError, match="cannot read joint limits file .*nope.yaml"):
        load_joint_limits(tmp_path / "nope.yaml")


def test_joints_are_checked_against_the_robot(eye5dof):
    limits = parse_joint_limits({"thetta2": {"max_acceleration": 1.0}}, "limits.yaml")
    with pytest.raises(
        JointLimitsError,
        match=r"joint_limits.thetta2: the robot has no joint .*did you mean theta2\?",
    ):
        limits.check(eye5dof.model)
    values = parse_joint_limits({"theta2": {"max_acceleration": 1.0}}).accelerations(eye5dof.model)
    assert values[eye5dof.model.joint_names.index("theta2")] == 1.0
    assert np.isinf(np.delete(values, eye5dof.model.joint_names.index("theta2"))).all()


def test_a_file_only_tightens_the_urdf_velocity_limits(eye5dof):
    model = eye5dof.model
    limits = parse_joint_limits(
        {"theta2": {"max_velocity": 0.25}, "theta4": {"max_velocity": 1000.0}}
    )
    velocities = limits.velocities(model)
    assert velocities[model.joint_names.index("theta2")] == 0.25
    theta4 = model.joint_names.index("theta4")
    assert velocities[theta4] == model.velocity_limits[theta4]  # the URDF's is smaller


def test_the_tightest_of_two_sources_applies():
    a = JointLimits({}, {"x": 2.0, "y": 1.0}, "file")
    b = JointLimits({"x": 0.1}, {"x": 0.5}, "driver")
    both = a.tightest(b)
    assert both.max_acceleration == {"x": 0.5, "y": 1.0}
    assert both.max_velocity == {"x": 0.1}
    assert both.source == "file and driver"
    assert a.tightest(None) is a and JointLimits().tightest(b) is b


MIMIC_URDF = """<robot name="m">
  <link name="base"/><link name="a"/><link name="b"/><link name="finger"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="a"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 1 0"/>
    <origin xyz="0 0 0.1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="f" type="revolute"><parent link="b"/><child link="finger"/><axis xyz="1 0 0"/>
    <mimic joint="j1" multiplier="-2"/><limit lower="-2" upper="2" effort="1" velocity="2"/></joint>
</robot>"""


def test_a_mimic_joints_limit_bounds_its_leader():
    from rcmcal.robot.model import RobotModel

    model = RobotModel.from_xml(MIMIC_URDF)
    assert model.joint_names == ("j1", "j2")
    limits = parse_joint_limits({"f": {"max_acceleration": 3.0}, "j1": {"max_acceleration": 4.0}})
    assert list(limits.accelerations(model)) == [1.5, math.inf]  # |a_f| = 2 |a_j1| <= 3


# -- accelerations ----------------------------------------------------------------------------


def test_second_differences_at_uneven_time_stamps_are_exact_for_a_parabola():
    times = np.array([0.0, 0.1, 0.25, 0.3, 0.5, 0.9])
    q = np.column_stack([0.5 * 3.0 * times**2, -1.5 * (times - 0.2) ** 2])  # a = 3, a = -3
    a = joint_accelerations(q, times)
    np.testing.assert_allclose(a[1:-1], [[3.0, -3.0]] * 4, rtol=1e-12)
    v0 = (q[1] - q[0]) / 0.1  # from rest to the first velocity over one step
    np.testing.assert_allclose(a[0], v0 / 0.1, rtol=1e-12)
    v_last = (q[-1] - q[-2]) / 0.4
    np.testing.assert_allclose(a[-1], -v_last / 0.4, rtol=1e-12)


def test_running_s_times_slower_divides_accelerations_by_s_squared(planned):
    a = joint_accelerations(planned.q, planned.times_s)
    np.testing.assert_allclose(
        joint_accelerations(planned.q, planned.times_s * 3), a / 9, rtol=1e-9, atol=1e-12
    )


# -- the maneuver's stretch -------------------------------------------------------------------


def test_the_maneuver_is_slowed_to_fit_the_acceleration_limit(
    eye5dof, plane, planned, theta2_limits
):
    peak = np.abs(joint_accelerations(planned.q, planned.times_s)).max(axis=0)
    theta2 = eye5dof.model.joint_names.index("theta2")
    assert peak[theta2] > THETA2_LIMIT  # the planned maneuver is too brisk for the limit
    slowed = eye5dof.controller().maneuver(*plane, joint_limits=theta2_limits)
    assert (slowed.limiting_joint, slowed.limited_by) == ("theta2", "acceleration")
    expected = math.sqrt(peak[theta2] / THETA2_LIMIT * ACCELERATION_MARGIN)
    assert slowed.velocity_stretch == pytest.approx(expected, rel=1e-12)
    np.testing.assert_allclose(slowed.times_s, planned.times_s * expected)
    np.testing.assert_array_equal(slowed.q, planned.q)  # the same path, slower
    after = np.abs(joint_accelerations(slowed.q, slowed.times_s)).max(axis=0)
    assert after[theta2] == pytest.approx(THETA2_LIMIT / ACCELERATION_MARGIN)
    check_trajectory(eye5dof.model, slowed.joint_names, slowed.q, slowed.times_s, theta2_limits)


def test_the_larger_of_the_velocity_and_acceleration_stretches_wins(eye5dof, planned):
    model, q, t = eye5dof.model, planned.q, planned.times_s
    theta2 = model.joint_names.index("theta2")
    speed = np.abs(np.diff(q[:, theta2]) / np.diff(t)).max()
    peak = np.abs(joint_accelerations(q, t)[:, theta2]).max()
    # velocity needs 3x; acceleration 3x would do with 9 x the limit: velocity decides
    velocity_bound = JointLimits({"theta2": speed / 3}, {"theta2": peak / 8}, "f")
    stretch, joint, kind = velocity_stretch(model, q, t, velocity_bound)
    assert (joint, kind) == ("theta2", "velocity")
    assert stretch == pytest.approx(3 * VELOCITY_MARGIN)
    # and the other way round
    acceleration_bound = JointLimits({"theta2": speed / 1.5}, {"theta2": peak / 16}, "f")
    stretch, joint, kind = velocity_stretch(model, q, t, acceleration_bound)
    assert (joint, kind) == ("theta2", "acceleration")
    assert stretch == pytest.approx(math.sqrt(16 * ACCELERATION_MARGIN))
    assert velocity_stretch(model, q, t) == (1.0, None, None)  # the URDF alone: as planned


def test_a_trajectory_beyond_an_acceleration_limit_is_refused_in_one_line(
    eye5dof, planned, theta2_limits
):
    with pytest.raises(ManeuverError) as info:
        check_trajectory(
            eye5dof.model, planned.joint_names, planned.q, planned.times_s, theta2_limits
        )
    message = str(info.value)
    assert message.startswith("refusing to move: joint 'theta2' accelerates at ")
    # the step from rest and the stop at the end are the largest (the pivot is a sine)
    pattern = (
        r"rad/s\^2 at sample (0 \(starting from rest\)|120 \(stopping at the end\)), above "
        r"its acceleration limit 0.5 rad/s\^2 \(limits.yaml\)$"
    )
    assert re.search(pattern, message), message
    assert "\n" not in message
    check_trajectory(eye5dof.model, planned.joint_names, planned.q, planned.times_s)  # URDF: fine


def test_time_stamps_must_increase(eye5dof, planned):
    times = planned.times_s.copy()
    times[3] = times[2]
    with pytest.raises(ManeuverError, match="finite, increasing time stamps"):
        check_trajectory(eye5dof.model, planned.joint_names, planned.q, times)


# -- every robot driver sees them -------------------------------------------------------------


def test_the_sim_robot_refuses_what_the_limits_forbid(eye5dof, plane, planned, theta2_limits):
    from rcmcal.sim.drivers import SimRobotDriver

    robot = SimRobotDriver(eye5dof, joint_limits=theta2_limits)
    with pytest.raises(ManeuverError, match="above its acceleration limit"):
        robot.execute(planned.joint_names, planned.times_s, planned.q)
    assert robot.reached is None  # nothing moved
    slowed = eye5dof.controller().maneuver(*plane, joint_limits=theta2_limits)
    robot.execute(slowed.joint_names, slowed.times_s, slowed.q)
    assert robot.reached is not None


def test_the_dry_run_refuses_before_the_physics_starts(eye5dof, plane, planned, theta2_limits):
    pytest.importorskip("pybullet", reason="the pybullet extra is not installed")
    from rcmcal_plugins.pybullet_driver import PyBulletRobot

    robot = PyBulletRobot(eye5dof, joint_limits=theta2_limits)
    with pytest.raises(ManeuverError, match="above its acceleration limit"):
        robot.execute(planned.joint_names, planned.times_s, planned.q)
    assert robot._client is None  # PyBullet was never started
    slowed = eye5dof.controller().maneuver(*plane, joint_limits=theta2_limits)
    reached = robot.execute(slowed.joint_names, slowed.times_s, slowed.q)
    robot.close()
    assert reached.shape == slowed.q.shape


def test_the_manual_driver_writes_the_slowed_times_and_refuses_the_others(
    eye5dof, plane, planned, theta2_limits, tmp_path
):
    import csv

    from rcmcal_plugins.manual_driver import ManualRobot

    robot = ManualRobot(
        eye5dof, folder=str(tmp_path / "out"), wait="frames", joint_limits=theta2_limits
    )
    with pytest.raises(ManeuverError, match="above its acceleration limit"):
        robot.execute(planned.joint_names, planned.times_s, planned.q)
    assert not (tmp_path / "out").exists()  # nothing written for the operator to run
    slowed = eye5dof.controller().maneuver(*plane, joint_limits=theta2_limits)
    robot.execute(slowed.joint_names, slowed.times_s, slowed.q)
    with open(tmp_path / "out" / "maneuver_001.csv") as handle:
        times = [float(row["time_s"]) for row in csv.DictReader(handle)]
    np.testing.assert_allclose(times, slowed.times_s - slowed.times_s[0], atol=1e-6)
    assert times[-1] == pytest.approx(planned.times_s[-1] * slowed.velocity_stretch, abs=1e-6)
    points = yaml.safe_load((tmp_path / "out" / "maneuver_001.yaml").read_text())["points"]
    last = points[-1]["time_from_start"]
    assert last["sec"] + last["nanosec"] * 1e-9 == pytest.approx(times[-1], abs=1e-6)


class _DeclaringRobot:
    """A robot driver that knows its controller's acceleration limits."""

    joint_limits = {"theta4": {"has_acceleration_limits": True, "max_acceleration": 0.75}}

    def __init__(self, setup, joint_limits=None):
        self.given = joint_limits
        self.physical, self.reached = setup.model, None  # what the sim cameras render

    def execute(self, joint_names, times_s, q):
        return q


def test_the_rig_combines_the_file_and_what_the_driver_declares(eye5dof, tmp_path):
    from rcmcal_plugins.opencv_segmenter import OpenCVSegmenter

    from rcmcal.drivers.rig import CameraChoice, RobotChoice
    from rcmcal.plugin import RobotDriverSpec, hookimpl
    from rcmcal.plugin.resolve import build_rig_measurement
    from rcmcal.testing import registry_with

    class Plugin:
        @hookimpl
        def rcmcal_robot_drivers(self):
            return [
                RobotDriverSpec("declaring", "test", _DeclaringRobot, context=("joint_limits",))
            ]

    from rcmcal_plugins import sim_driver

    registry = registry_with(Plugin(), sim_driver)
    path = limits_file(
        tmp_path, {"theta2": {"max_acceleration": 0.5}, "theta4": {"max_acceleration": 2}}
    )
    cameras = {
        p.name: CameraChoice("sim", {"width": 400, "height": 300}) for p in eye5dof.plane_specs
    }
    robot = RobotChoice("declaring", {}, str(path))
    rig = build_rig_measurement(eye5dof, registry, robot, cameras, OpenCVSegmenter())
    assert rig.robot_driver.given.max_acceleration == {"theta2": 0.5, "theta4": 2.0}  # the file's
    assert rig.joint_limits.max_acceleration == {"theta2": 0.5, "theta4": 0.75}  # the tighter
    assert "robot driver 'declaring'" in rig.joint_limits.source


def test_a_driver_declaring_an_unknown_joint_is_one_line(eye5dof):
    from rcmcal_plugins.opencv_segmenter import OpenCVSegmenter

    from rcmcal.drivers.rig import RobotChoice
    from rcmcal.plugin import RobotDriverSpec, hookimpl
    from rcmcal.plugin.resolve import build_rig_measurement
    from rcmcal.testing import registry_with

    class Bad(_DeclaringRobot):
        joint_limits = {"elbow": {"max_acceleration": 1.0}}

    class Plugin:
        @hookimpl
        def rcmcal_robot_drivers(self):
            return [RobotDriverSpec("bad", "test", Bad)]

    with pytest.raises(
        JointLimitsError, match="robot driver 'bad': joint_limits.elbow: the robot has no joint"
    ):
        build_rig_measurement(
            eye5dof, registry_with(Plugin()), RobotChoice("bad"), {}, OpenCVSegmenter()
        )


def test_an_unknown_robot_context_is_refused():
    from rcmcal.plugin import RobotDriverSpec

    with pytest.raises(ValueError, match="unknown context"):
        RobotDriverSpec("x", "x", object, context=("cameras",))


# -- the command line -------------------------------------------------------------------------

SMALL = ("--width", "640", "--height", "480", "--pixel-size-mm", "0.1")


@pytest.mark.slow
def test_calibrate_slows_every_maneuver_to_fit_and_converges(cli, tmp_path, monkeypatch):
    """The loop commands slowed maneuvers: the sim robot, which refuses anything beyond the
    limits, runs them all, and the calibration converges as without limits."""
    from rcmcal.calibration import loop as loop_module

    seen = []
    original = loop_module.check_trajectory

    def spy(model, names, q, times, limits=None):
        seen.append((times[-1] - times[0], limits))
        return original(model, names, q, times, limits)

    monkeypatch.setattr(loop_module, "check_trajectory", spy)
    limit = {"max_acceleration": THETA2_LIMIT}  # theta2 pivots plane xz, theta4 plane xy
    path = limits_file(tmp_path, {"theta2": limit, "theta4": limit})
    seeds = ["--assembly-seed", "2", "--noise-seed", "2"]
    result = cli("calibrate", "eye5dof", *seeds, *SMALL, "--joint-limits", path, "--json")
    assert result.code == 0, result.err
    assert json.loads(result.out)["converged"]
    assert seen and all(limits is not None for _, limits in seen)
    assert all(duration > 8.0 * 1.5 for duration, _ in seen)  # 8 s as planned, ~2.3 x slower


@pytest.mark.slow
def test_a_rig_file_names_the_joint_limits(cli, tmp_path, monkeypatch):
    from rcmcal.calibration import loop as loop_module

    seen = []
    original = loop_module.check_trajectory

    def spy(model, names, q, times, limits=None):
        seen.append(limits)
        return original(model, names, q, times, limits)

    monkeypatch.setattr(loop_module, "check_trajectory", spy)
    path = limits_file(tmp_path, {"theta2": {"max_acceleration": THETA2_LIMIT}}, "limits.yaml")
    rig = tmp_path / "rig.yaml"
    rig.write_text("robot:\n  driver: sim\n  joint_limits: limits.yaml\n")
    wide = ("--tolerance-mm", "50", "--tolerance-deg", "50")  # one maneuver per plane
    result = cli("calibrate", "eye5dof", "--rig", rig, *SMALL, *wide, "--json")
    assert result.code == 0, result.err
    assert [limits.source for limits in seen] == [str(path)] * 2  # relative to the rig file


def test_the_flag_overrides_the_rig_and_the_dry_run_keeps_them(tmp_path):
    from argparse import Namespace

    from rcmcal.cli.commands.rig_args import rig_choices
    from rcmcal.drivers.rig import RobotChoice, parse_rig

    rig = parse_rig({"robot": {"driver": "manual", "joint_limits": None}}, "rig.yaml", tmp_path)
    rig = type(rig)(rig.source, RobotChoice("manual", {}, "rig-limits.yaml"))
    flags = dict(
        robot_driver=None, robot_option=[], camera_driver=None, camera_option=[], camera=[]
    )
    flags.update(perturb=None, assembly_seed=None, noise_seed=None, perfect=False, package_path=[])
    flags.update(width=None, height=None, pixel_size_mm=None)
    args = Namespace(**flags, dry_run=False, joint_limits=None)
    assert rig_choices(args, rig, ["xz", "xy"])[0].joint_limits == "rig-limits.yaml"
    args = Namespace(**flags, dry_run=True, joint_limits=None)
    robot = rig_choices(args, rig, ["xz", "xy"])[0]
    assert (robot.driver, robot.joint_limits) == ("pybullet", "rig-limits.yaml")
    args = Namespace(**flags, dry_run=False, joint_limits="mine.yaml")
    assert rig_choices(args, rig, ["xz", "xy"])[0].joint_limits == "mine.yaml"


@pytest.mark.parametrize(
    "text, message",
    [
        (
            "robot:\n  driver: sim\n  joint_limits: nope.yaml\n",
            "robot.joint_limits: .*nope.yaml not found",
        ),
        (
            "robot:\n  driver: sim\n  joint_limits: bad.yaml\n",
            r"robot.joint_limits: .*bad.yaml: joint_limits.theta2.max_acceleration must be a finite number > 0",
        ),
        (
            "robot:\n  driver: sim\n  joint_limit: bad.yaml\n",
            "unknown key robot.joint_limit .*did you mean robot.joint_limits",
        ),
        ("robot:\n  driver: sim\n  joint_limits: [1]\n", "robot.joint_limits must be text"),
    ],
)
def test_rig_errors_name_the_key(cli, tmp_path, text, message):
    limits_file(tmp_path, {"theta2": {"max_acceleration": 0}}, "bad.yaml")
    rig = tmp_path / "rig.yaml"
    rig.write_text(text)
    result = cli("calibrate", "eye5dof", "--rig", rig)
    assert result.code == 2 and len(result.err_lines) == 1, result.err
    assert re.search(message, result.err), result.err


def test_a_joint_limits_file_for_another_robot_is_one_line(cli, tmp_path):
    path = limits_file(tmp_path, {"joint_7": {"max_acceleration": 1.0}})
    result = cli("calibrate", "eye5dof", "--joint-limits", path)
    assert result.code == 2 and len(result.err_lines) == 1
    assert "joint_limits.joint_7: the robot has no joint 'joint_7'" in result.err


def test_the_trajectory_command_exports_the_slowed_times(cli, tmp_path):
    path = limits_file(tmp_path, {"theta2": {"max_acceleration": THETA2_LIMIT}})
    plain = cli("trajectory", "eye5dof", "--plane", "xz")
    slowed = cli("trajectory", "eye5dof", "--plane", "xz", "--joint-limits", path)
    assert plain.code == slowed.code == 0
    last = [float(text.strip().splitlines()[-1].split(",")[0]) for text in (plain.out, slowed.out)]
    assert last[1] > 2 * last[0]
    assert "stays within its acceleration limit" in slowed.err


def test_the_joint_limits_file_of_the_hardware_doc_slows_eye5dof_as_it_says(eye5dof, plane):
    from pathlib import Path

    doc = (Path(__file__).resolve().parents[2] / "docs" / "hardware.md").read_text()
    blocks = [
        b
        for b in re.findall(r"^```yaml\n(.*?)^```", doc, re.M | re.S)
        if "joint_limits:" in b and "cameras:" not in b
    ]
    assert len(blocks) == 1
    limits = parse_joint_limits(yaml.safe_load(blocks[0]), "doc").check(eye5dof.model)
    stretched = {}
    for spec in eye5dof.plane_specs:
        m = eye5dof.controller().maneuver(
            spec.name, np.asarray(spec.normal, float), joint_limits=limits
        )
        stretched[spec.name] = (round(m.velocity_stretch, 2), m.limiting_joint, m.limited_by)
    assert stretched == {"xz": (1.14, "z", "acceleration"), "xy": (1.14, "theta4", "acceleration")}


def test_an_unslowed_maneuver_is_refused_by_the_cli_before_anything_moves(
    cli, tmp_path, monkeypatch
):
    """The backstop: were a maneuver not slowed (here the stretch is switched off), the loop
    refuses it in one line, exit 2, before the robot driver is called and without output."""
    from rcmcal.sim.drivers import SimRobotDriver

    moves = []
    monkeypatch.setattr("rcmcal.robot.rcm.velocity_stretch", lambda *args: (1.0, None, None))
    monkeypatch.setattr(SimRobotDriver, "execute", lambda self, *args: moves.append(args))
    path = limits_file(tmp_path, {"theta2": {"max_acceleration": THETA2_LIMIT}})
    out = tmp_path / "calibrated.urdf"
    result = cli("calibrate", "eye5dof", *SMALL, "--joint-limits", path, "-o", out)
    # the banner (the run, the home pose: 2 lines, the simulated robot, the joint limits: 5
    # lines), then the error
    assert result.code == 2 and len(result.err_lines) == 6, result.err
    assert not any(re.match(r"plane \w+ maneuver \d", line) for line in result.err_lines), (
        result.err
    )
    assert re.match(
        r"rcmcal: error: refusing to move: joint 'theta2' accelerates at 2.463 rad/s\^2 at "
        r"sample (0|120) .*above its acceleration limit 0.5 rad/s\^2",
        result.err_lines[-1],
    ), result.err
    assert moves == [] and not out.exists()


@pytest.mark.slow
def test_the_short_driver_flag_keeps_the_joint_limits(cli, tmp_path):
    """``--driver sim`` is the short form of ``--robot-driver sim`` (issue 19), so the joint
    limits apply to it as to any robot driver."""
    path = limits_file(tmp_path, {"theta2": {"max_acceleration": 1.0}})
    wide = ("--tolerance-mm", "50", "--tolerance-deg", "50")  # one maneuver per plane
    result = cli("calibrate", "eye5dof", "--driver", "sim", "--joint-limits", path, *SMALL, *wide)
    assert result.code == 0, result.err
    assert "with robot driver sim," in result.err and f"joint limits: {path}" in result.err


@pytest.mark.slow
def test_the_dry_run_runs_the_slowed_maneuvers_with_the_rigs_limits(cli, tmp_path, monkeypatch):
    pytest.importorskip("pybullet", reason="the pybullet extra is not installed")
    from rcmcal_plugins.pybullet_driver import PyBulletRobot

    runs = []
    original = PyBulletRobot.execute

    def spy(self, joint_names, times_s, q):
        runs.append((self.limits, times_s[-1] - times_s[0]))
        return original(self, joint_names, times_s, q)

    monkeypatch.setattr(PyBulletRobot, "execute", spy)
    limit = {"max_acceleration": THETA2_LIMIT}
    path = limits_file(tmp_path, {"theta2": limit, "theta4": limit}, "limits.yaml")
    rig = tmp_path / "rig.yaml"
    rig.write_text(
        "robot: {driver: labarm, joint_limits: limits.yaml}\n"
        "cameras: {xz: {driver: basler}, xy: {driver: basler}}\n"
    )
    wide = ("--tolerance-mm", "50", "--tolerance-deg", "50")  # one maneuver per plane
    result = cli("calibrate", "eye5dof", "--rig", rig, "--dry-run", *SMALL, *wide, "--json")
    assert result.code == 0, result.err
    assert len(runs) == 2
    assert all(limits.source == str(path) and duration > 12.0 for limits, duration in runs)
