"""The example plugin's own tests, written with rcmcal's test kit (rcmcal.testing)."""

from __future__ import annotations

import math

import pytest
import rcmcal_example_arm

from rcmcal.testing import RobotContractError, check_plugin, check_robot_spec, registry_with


@pytest.fixture(scope="module")
def spec():
    return registry_with(rcmcal_example_arm).robot("example-arm")


def test_the_plugin_registers_one_robot():
    registry = registry_with(rcmcal_example_arm)  # only this plugin: no entry points
    assert list(registry.robots) == ["example-arm"]
    assert [info.hooks for info in registry.plugins] == [("rcmcal_robots",)]


def test_the_robot_meets_the_contract(spec):
    report = check_robot_spec(spec)
    assert report.ok and not report.warnings, report.summary()


def test_check_plugin_checks_every_robot():
    assert set(check_plugin(rcmcal_example_arm)) == {"example-arm"}


def test_the_needle_points_down_at_home(spec):
    report = check_robot_spec(spec)
    assert any("direction +0.000, +0.000, -1.000" in line for line in report.passed)


def test_a_home_outside_the_limits_breaks_the_contract(spec):
    from dataclasses import replace

    bad = replace(spec, home={**spec.home, "elbow": math.radians(170.0)})
    with pytest.raises(RobotContractError, match="elbow"):
        check_robot_spec(bad)
