"""The PyBullet dry-run robot driver: executes maneuvers, refuses what a robot could not do."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("pybullet", reason="the pybullet extra is not installed")

from rcmcal_plugins.pybullet_driver import PyBulletRobot  # noqa: E402

from rcmcal.errors import ManeuverError, RcmcalError  # noqa: E402


@pytest.fixture(scope="module")
def eye_maneuver(eye5dof):
    spec = eye5dof.plane_specs[0]
    return eye5dof.controller().maneuver(spec.name, np.asarray(spec.normal, float))


def test_executes_a_maneuver_and_tracks_it(eye5dof, eye_maneuver, capfd):
    robot = PyBulletRobot(eye5dof, seed=3)
    reached = robot.execute(eye_maneuver.joint_names, eye_maneuver.times_s, eye_maneuver.q)
    robot.close()
    assert reached.shape == eye_maneuver.q.shape
    lag = np.abs(reached - eye_maneuver.q).max(axis=0)
    assert lag.max() < math.radians(0.5) and lag.max() > 0  # physics, not a copy of the command
    assert capfd.readouterr().out == ""  # PyBullet's own prints never reach stdout


def test_a_maneuver_faster_than_the_velocity_limits_is_refused_before_it_moves(
    eye5dof, eye_maneuver
):
    robot = PyBulletRobot(eye5dof)
    with pytest.raises(ManeuverError, match="above its velocity limit"):
        robot.execute(eye_maneuver.joint_names, eye_maneuver.times_s / 30, eye_maneuver.q)
    assert robot._client is None  # PyBullet was never started


def test_motors_too_weak_for_the_maneuver_are_refused(eye5dof, eye_maneuver, tmp_path):
    import re

    weak = re.sub(r'effort="[^"]*"', 'effort="0.001"', eye5dof.model.to_xml())
    urdf = tmp_path / "weak.urdf"
    urdf.write_text(weak)
    robot = PyBulletRobot(eye5dof, urdf=str(urdf), gravity=True)
    with pytest.raises(ManeuverError, match=r"trails its command by .* at sample \d+"):
        robot.execute(eye_maneuver.joint_names, eye_maneuver.times_s, eye_maneuver.q)


def test_limits_are_checked_before_the_physics_starts(eye5dof, eye_maneuver):
    robot = PyBulletRobot(eye5dof)
    q = eye_maneuver.q.copy()
    q[5:, 0] += 1.0  # the first prismatic joint far outside its +-50 mm
    with pytest.raises(ManeuverError, match="refusing to move"):
        robot.execute(eye_maneuver.joint_names, eye_maneuver.times_s, q)
    assert robot._client is None  # PyBullet was never started


def test_a_model_pybullet_reads_differently_is_refused(eye5dof, eye_maneuver):
    robot = PyBulletRobot(eye5dof, perfect=True)
    robot._connect()  # PyBullet loads the nominal robot ...
    robot.physical = eye5dof.model.with_deltas(
        {eye5dof.canonical("d5"): 0.001}
    )  # ... rcmcal another
    with pytest.raises(RcmcalError, match=r"PyBullet places 'needle_tip' 1 mm from"):
        robot.execute(eye_maneuver.joint_names, eye_maneuver.times_s, eye_maneuver.q)


def test_seed_draws_the_physical_robot(eye5dof):
    nominal, drawn = PyBulletRobot(eye5dof, perfect=True), PyBulletRobot(eye5dof, seed=7)
    name = eye5dof.instrument_parameters[0]
    assert drawn.physical.values[name] != nominal.physical.values[name]
    assert PyBulletRobot(eye5dof, seed=7).physical.values[name] == drawn.physical.values[name]


def test_self_collision_stops_the_dry_run(eye5dof, eye_maneuver, tmp_path):
    """Two links given overlapping collision boxes: the first step that touches is refused."""
    text = eye5dof.model.to_xml()
    box = '<collision><geometry><box size="0.5 0.5 0.5"/></geometry></collision>'
    for link in ("base_link", "theta2_link"):  # far apart on the chain, both at the origin
        text = text.replace(f'<link name="{link}" />', f'<link name="{link}">{box}</link>')
    urdf = tmp_path / "colliding.urdf"
    urdf.write_text(text)
    robot = PyBulletRobot(eye5dof, urdf=str(urdf), max_model_mismatch_mm=1e6)
    with pytest.raises(ManeuverError, match=r"links '.*' and '.*' collide at sample \d+"):
        robot.execute(eye_maneuver.joint_names, eye_maneuver.times_s, eye_maneuver.q)


def test_another_robots_urdf_is_one_line_before_anything_moves(eye5dof, vs060, cli, tmp_path):
    """``urdf=`` of another robot: refused when the driver is made, naming the joints that
    differ (it was a KeyError mid-maneuver)."""
    with pytest.raises(RcmcalError) as info:
        PyBulletRobot(eye5dof, urdf=vs060.spec.urdf)
    message = str(info.value)
    assert "not a description of eye5dof" in message and "joint_1" in message
    assert "\n" not in message
    done = cli("calibrate", "eye5dof", "--robot-driver", "pybullet", "--robot-option",
               f"urdf={vs060.spec.urdf}", "-o", tmp_path / "arm.urdf")  # fmt: skip
    assert done.code == 2 and len(done.err_lines) == 1 and "joint_1" in done.err
    assert not (tmp_path / "arm.urdf").exists() and "calibrating" not in done.err


def test_the_robots_own_urdf_is_accepted(eye5dof):
    robot = PyBulletRobot(eye5dof, urdf=eye5dof.spec.urdf)
    assert robot.physical.checksum == eye5dof.model.checksum
