"""The loop's verification: repeats, the repeatability, the verdict (exact geometry, fast)."""

from __future__ import annotations

import numpy as np
import pytest

from rcmcal.analysis.analyzer import AnalysisSettings, analyse
from rcmcal.analysis.protocol import build_protocol
from rcmcal.calibration import (
    GeometricMeasurement,
    LoopSettings,
    MeasurementSource,
    run_calibration,
)
from rcmcal.calibration.measure import PlaneReading
from rcmcal.calibration.verdict import (
    decide_calibration,
    mark_unconverged,
    verdict_document,
    verifications,
)
from rcmcal.errors import RcmcalError
from rcmcal.sim.world import parse_perturbation
from rcmcal.uncertainty import Budget, Component


class Noisy(MeasurementSource):
    """The exact geometry plus a seeded scatter of ``sigma_mm`` per maneuver (a robot's
    repeatability), each reading carrying a budget of a line fit of ``line_mm``."""

    def __init__(self, setup, physical, sigma_mm: float, line_mm: float, seed: int = 0) -> None:
        self.exact = GeometricMeasurement(setup, physical)
        self.rng = np.random.default_rng(seed)
        self.sigma_mm, self.line_mm = sigma_mm, line_mm

    def measure(self, plane, maneuver):
        r = self.exact.measure(plane, maneuver)
        budget = Budget.of([Component("line_fit", self.line_mm, 0.01, "test")]).as_dict()
        noisy = r.rcm_to_tip_mm + self.rng.normal(0, self.sigma_mm)
        return PlaneReading(noisy, r.deviation_deg, {"uncertainty": {**budget, "weak": []}})


@pytest.fixture(scope="module")
def eye(eye5dof):
    return eye5dof, build_protocol(analyse(eye5dof, AnalysisSettings(samples_per_cycle=24)))


def test_repeats_give_the_repeatability_and_the_mean(eye):
    setup, protocol = eye
    physical = setup.model.with_deltas(parse_perturbation(setup, "d5=1.0"))
    source = Noisy(setup, physical, sigma_mm=0.05, line_mm=0.001)
    result = run_calibration(setup, protocol, source, LoopSettings(verify_repeats=4))
    assert result.converged and result.maneuvers == {"xz": 5, "xy": 5}
    planes = verifications(result)
    assert [len(p.readings) for p in planes] == [4, 4]
    for p in planes:
        parts = {c.name: c for c in p.budget.components}
        spread = np.std([r[0] for r in p.readings], ddof=1)
        assert parts["repeatability"].mm == pytest.approx(np.sqrt(spread**2 - 0.001**2))
        assert parts["line_fit"].mm == pytest.approx(0.001 / 2)  # over sqrt(4) repeats
        assert p.position_error_mm == pytest.approx(np.mean([r[0] for r in p.readings]))
    doc = verdict_document(planes, decide_calibration(planes, 0.5, 1.0, "guarded"))
    assert doc["verdict"] == "within" and len(doc["verification"]["xz"]["repeats"]) == 4


def test_a_reading_near_the_tolerance_is_undecided_and_the_simple_rule_passes_it(eye):
    setup, protocol = eye
    physical = setup.model.with_deltas(parse_perturbation(setup, "o1=0.45"))  # not absorbable
    source = Noisy(setup, physical, sigma_mm=0.0, line_mm=0.05)
    result = run_calibration(setup, protocol, source, LoopSettings(max_iterations=1))
    planes = verifications(result)
    guarded = decide_calibration(planes, 0.5, 1.0, "guarded")
    simple = decide_calibration(planes, 0.5, 1.0, "simple")
    assert result.converged and simple.verdict == "within"
    assert guarded.verdict == "undecided" and "cannot tell" in guarded.reason()


def test_verify_repeats_is_bounded():
    with pytest.raises(RcmcalError, match="verify_repeats"):
        LoopSettings(verify_repeats=0)


def test_an_unconverged_urdf_is_marked_after_the_declaration():
    text = mark_unconverged('<?xml version="1.0"?>\n<robot/>', "limit --- reached (--max-x) -")
    assert text.startswith('<?xml version="1.0"?>\n<!-- NOT CONVERGED')
    comment = text.split("<!--", 1)[1].split("-->", 1)[0]
    assert "--" not in comment and "limit - reached (-max-x)" in comment
    import xml.dom.minidom

    xml.dom.minidom.parseString(text)  # well-formed


def test_the_diagnosis_ranks_what_explains_both_planes(eye):
    setup, protocol = eye
    physical = setup.model.with_deltas(parse_perturbation(setup, "o1=2"))  # not an instrument's
    result = run_calibration(setup, protocol, GeometricMeasurement(setup, physical))
    assert not result.converged and result.diagnosis
    best = result.diagnosis[0]
    assert best["parameters"] == ["o1"] and best["residual_mm"] < 1e-6 and best["tied"]
    norms = [abs(c["residual_mm"]) + abs(c["residual_deg"]) for c in result.diagnosis]
    assert all(np.isfinite(norms)) and len(result.diagnosis) <= 5
