"""Software RCM: the pivot maneuver's needle lines pass through the RCM point."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rcmcal.errors import ManeuverError
from rcmcal.robot.rcm import pivot_angles


def line_distance(point, tips, directions):
    return np.linalg.norm(np.cross(point - tips, directions), axis=1)


@pytest.mark.parametrize("robot", ["eye5dof", "vs060"])
def test_pivot_needle_lines_pass_through_rcm(robot, request):
    setup = request.getfixturevalue(robot)
    controller = setup.controller()
    for spec in setup.plane_specs:
        maneuver = controller.maneuver(spec.name, spec.normal)
        tips, directions = setup.needle.states(maneuver.q)
        assert line_distance(controller.rcm_point, tips, directions).max() < 1e-9
        # the RCM point stays 20 mm from the tip, and the needle turns by the commanded angle
        np.testing.assert_allclose(
            np.linalg.norm(tips - controller.rcm_point, axis=1), 0.020, atol=1e-9
        )
        home_direction = controller.home_state.direction
        turned = np.arccos(np.clip(directions @ home_direction, -1, 1))
        np.testing.assert_allclose(turned, np.abs(maneuver.angles_rad), atol=1e-7)
        # pivoting stays in the plane: the needle never leaves it
        assert np.max(np.abs(directions @ np.asarray(spec.normal))) < 1e-9
        assert len(maneuver.q) == len(maneuver.angles_rad) == len(maneuver.times_s)


def test_maneuver_is_symmetric_and_repeated():
    times, angles = pivot_angles(math.radians(6), repetitions=2, samples_per_cycle=60)
    assert len(angles) == 121
    assert angles.max() == pytest.approx(math.radians(6))
    assert angles.min() == pytest.approx(-math.radians(6))
    assert times[-1] == pytest.approx(8.0)
    np.testing.assert_allclose(angles[:61], angles[60:], atol=1e-12)


def test_redundant_robot_moves_little_between_samples(vs060):
    spec = vs060.plane_specs[0]
    maneuver = vs060.controller().maneuver(spec.name, spec.normal)
    steps = np.abs(np.diff(maneuver.q, axis=0)).max()
    assert steps < math.radians(2.0)


def test_joint_limit_refusal_names_angle_and_joint(eye5dof):
    spec = eye5dof.plane_specs[0]
    with pytest.raises(ManeuverError, match=r"pivot angle .* deg: joint 'theta2'"):
        eye5dof.controller().maneuver(spec.name, spec.normal, amplitude_rad=math.radians(40))


def test_unreachable_pose_is_refused(vs060):
    far = vs060.controller()
    with pytest.raises(ManeuverError, match="did not converge"):
        from rcmcal.robot.rcm import solve_needle_pose

        solve_needle_pose(
            far.needle, np.array([5.0, 0.0, 0.0]), np.array([0.0, 0.0, -1.0]), far.home
        )


def test_home_outside_limits_is_refused(eye5dof):
    from rcmcal.robot.rcm import RcmController

    with pytest.raises(ManeuverError, match="home pose"):
        RcmController(eye5dof.needle, np.array([0.0, 0.0, 0.0, 1.0, 0.0]), 0.02)
