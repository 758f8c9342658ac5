"""Units in what the operator reads (issue 35): the gains, the joint lag's keys, the
Gauss-Newton update on its own row, and the simulated robot named in the banner."""

from __future__ import annotations

import io

import numpy as np
import pytest

from rcmcal.cli.commands.calibrate_output import _iteration_rows, simulated_robot_words
from rcmcal.cli.commands.protocol import _print_steps
from rcmcal.drivers.rig_session import RigMeasurement
from rcmcal.sim.drivers import SimRobotDriver


def _protocol() -> dict:
    return {
        "tolerance": {"position_mm": 0.05, "deviation_deg": 0.1},
        "parameters": [{"name": "d5", "unit": "mm"}, {"name": "o2", "unit": "deg"}],
        "steps": [
            {
                "plane": "xz",
                "position": ["d5"],
                "deviation": ["o2"],
                "gains": {"position": {"d5": -1.0}, "deviation": {"o2": 0.5}},
            }
        ],
    }


def test_gains_print_as_the_parameters_unit_per_the_errors():
    out = io.StringIO()
    _print_steps(_protocol(), out)
    text = out.getvalue()
    assert "d5 (gain -1 mm/mm)" in text and "o2 (gain +0.5 deg/deg)" in text
    assert "per deg" not in text


def test_a_gauss_newton_update_is_its_own_row_not_the_first_planes():
    iteration = {"position_error_mm": 0.2, "deviation_deg": 0.3}
    doc = {
        "method": "gauss-newton",
        "maneuvers": {"xz": 2, "xy": 2},
        "iterations": [
            {"plane": "xz", **iteration, "updates": {"d5": 0.2}},
            {"plane": "xy", **iteration, "updates": {}},
        ],
    }
    rows = _iteration_rows(doc)  # fitted to both planes: shown after the round's xy
    assert rows[0][1] == "xz" and rows[0][-1] == "-"
    assert rows[1][1] == "xy" and rows[1][-1] == "-"
    assert rows[2][1] == "all: xz+xy" and rows[2][-1] == "d5 +0.200" and len(rows) == 3
    rules = _iteration_rows({**doc, "method": "rules"})  # a rule's update is its plane's
    assert rules[0][-1] == "d5 +0.200" and len(rules) == 2


def test_the_joint_lag_names_its_units(eye5dof):
    spec = eye5dof.plane_specs[0]
    maneuver = eye5dof.controller().maneuver(spec.name, np.asarray(spec.normal, float))
    types = {n: eye5dof.model.movable_joint(n).type for n in maneuver.joint_names}
    rig = RigMeasurement(None, {}, 35.0, None, joint_types=types)
    lag = rig.tracking_error(maneuver, maneuver.q + 0.002)  # 2 mm on x, y, z; 2 mrad on theta
    assert lag["tracking_error_max_mm"] == pytest.approx(2.0)
    assert lag["tracking_error_max_deg"] == pytest.approx(np.degrees(0.002))
    revolute_only = RigMeasurement(None, {}, 35.0, None).tracking_error(maneuver, maneuver.q)
    assert revolute_only == {"tracking_error_max_deg": 0.0}


def test_the_banner_names_the_simulated_assembly_and_gravity(eye5dof):
    assert simulated_robot_words(SimRobotDriver(eye5dof, seed=3)) == "assembly seed 3, gravity off"
    perturbed = simulated_robot_words(SimRobotDriver(eye5dof, perturb="d5=1.2"))
    assert perturbed == "assembly perturbed by d5=1.2, gravity off"
    assert simulated_robot_words(object()) == ""  # a real robot's driver: nothing to say
    pytest.importorskip("pybullet", reason="the pybullet extra is not installed")
    from rcmcal_plugins.pybullet_driver import PyBulletRobot

    words = simulated_robot_words(PyBulletRobot(eye5dof, seed=7, gravity=True))
    assert words == "assembly seed 7, gravity on (9.81 m/s^2)"
    perfect = simulated_robot_words(PyBulletRobot(eye5dof, perfect=True))
    assert perfect == "the nominal assembly (perfect), gravity off"
