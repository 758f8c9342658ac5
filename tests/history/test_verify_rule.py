"""``verify``'s verdict: calibrate's rule (guarded by default, or simple) on each plane's
mean over the repeats."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from rcmcal.analysis.analyzer import Tolerance
from rcmcal.calibration.loop import Measurement
from rcmcal.calibration.update import PlaneResidual
from rcmcal.cli.commands.verify import verify_document


def _plan():
    protocol = SimpleNamespace(plane_names=("xz", "xy"), tolerance=Tolerance(0.5, 1.0))
    return SimpleNamespace(protocol=protocol, setup=SimpleNamespace(name="eye5dof"))


def _m(plane, mm, deg):
    details = {"rcm_to_tip_std_mm": 0.01, "deviation_std_deg": 0.02}
    return Measurement(plane, PlaneResidual(mm, deg), details, {})


def test_the_mean_of_the_repeats_is_judged():
    measured = [_m("xz", 0.45, 0.1), _m("xy", 0.1, 0.2), _m("xz", 0.65, 0.1), _m("xy", 0.1, 0.4)]
    doc = verify_document(_plan(), measured, False, None, "cal.urdf", "simple")
    assert doc["final"]["xz"]["position_error_mm"] == pytest.approx(0.55)
    assert doc["final"]["xy"]["deviation_deg"] == pytest.approx(0.3)
    assert doc["verdict"] == "out" and doc["maneuvers"] == {"xz": 2, "xy": 2}
    assert len(doc["repeats"]) == 4 and doc["decision_rule"] == "simple"
    inside = [_m("xz", 0.45, 0.1), _m("xy", 0.1, -0.9), _m("xz", 0.35, 0.1), _m("xy", 0.1, -0.8)]
    assert verify_document(_plan(), inside, False, None, None, "simple")["verdict"] == "within"
    assert doc["final"]["xz"]["uncertainty"]["kind"] == "expanded"


def test_the_guarded_rule_counts_the_repeats_spread():
    """calibrate's default rule: the repeats' spread (0.14 mm) is the robot's repeatability,
    so a mean of 0.55 mm against 0.5 mm cannot be told out, nor 0.40 mm within."""
    measured = [_m("xz", 0.45, 0.1), _m("xy", 0.1, 0.2), _m("xz", 0.65, 0.1), _m("xy", 0.1, 0.4)]
    doc = verify_document(_plan(), measured, False, None, "cal.urdf")
    assert doc["decision_rule"] == "guarded" and doc["verdict"] == "undecided"
    budget = doc["verification"]["xz"]["uncertainty"]
    assert "repeatability" in budget["components"] and budget["U_mm"] > 0.2
    assert doc["final"]["xz"]["uncertainty"]["position_mm"] == pytest.approx(budget["U_mm"])
    near = [_m("xz", 0.45, 0.1), _m("xy", 0.1, 0.2), _m("xz", 0.35, 0.1), _m("xy", 0.1, 0.25)]
    assert verify_document(_plan(), near, False, None, None)["verdict"] == "undecided"
    clear = [_m("xz", 0.10, 0.1), _m("xy", 0.1, -0.2), _m("xz", 0.12, 0.1), _m("xy", 0.1, -0.25)]
    assert verify_document(_plan(), clear, False, None, None)["verdict"] == "within"


def test_a_measurement_that_is_not_a_number_is_undecided():
    doc = verify_document(_plan(), [_m("xz", 0.1, 0.1)], True, None, None)
    assert doc["verdict"] == "undecided" and "xy" not in doc["final"]
