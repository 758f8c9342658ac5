"""The plane-decomposition analysis reproduces the paper's Tables 1 and 2 and the closed form."""

from __future__ import annotations

import math

import pytest

from rcmcal.analysis.analyzer import AnalysisSettings, analyse, classify, coupled_groups

TABLE1 = {  # paper Table 1: XZ, XY
    "d1": ("none", "none"),
    "d3": ("none", "none"),
    "d5": ("pos", "pos"),
    "o1": ("pos", "none"),
    "o2": ("dev", "none"),
    "l1": ("dev", "none"),
    "l2": ("none", "dev"),
}
TABLE2_INSTRUMENT = {"d4": ("dev", "none"), "d6": ("pos", "pos"), "d7": ("none", "dev")}
CLOSED_FORM_DEV_DEG = math.degrees(math.atan(5.0 / 15.0))  # 18.43


@pytest.fixture(scope="module")
def eye_analysis(eye5dof):
    return analyse(eye5dof)


@pytest.fixture(scope="module")
def vs_analysis(vs060):
    return analyse(vs060)


def effect(setup, analysis, alias, plane):
    return analysis.effects[setup.canonical(alias)][plane]


def test_planes_are_named_as_spec(eye_analysis, vs_analysis):
    assert [p.name for p in eye_analysis.planes] == ["xz", "xy"]
    assert [p.name for p in vs_analysis.planes] == ["xz", "yz"]


def test_table1_exactly(eye5dof, eye_analysis):
    for alias, classes in TABLE1.items():
        got = tuple(effect(eye5dof, eye_analysis, alias, p).cls for p in ("xz", "xy"))
        assert got == classes, alias


def test_table1_magnitudes_match_the_closed_form(eye5dof, eye_analysis):
    for alias, plane in (("d5", "xz"), ("d5", "xy"), ("o1", "xz")):
        e = effect(eye5dof, eye_analysis, alias, plane)
        assert e.position_mm == pytest.approx(5.0, abs=1e-6)  # along the needle: +delta
        assert e.deviation_deg == pytest.approx(0.0, abs=1e-6)
    for alias, plane in (("o2", "xz"), ("l1", "xz"), ("l2", "xy")):
        e = effect(eye5dof, eye_analysis, alias, plane)
        assert e.position_mm == pytest.approx(0.0, abs=1e-6)
        assert abs(e.deviation_deg) == pytest.approx(CLOSED_FORM_DEV_DEG, abs=0.08)
    o2 = effect(eye5dof, eye_analysis, "o2", "xz").deviation_deg
    l1 = effect(eye5dof, eye_analysis, "l1", "xz").deviation_deg
    assert o2 == pytest.approx(-l1, rel=1e-9)  # opposite signs, same size
    for alias in ("d1", "d3"):
        for plane in ("xz", "xy"):
            e = effect(eye5dof, eye_analysis, alias, plane)
            assert abs(e.position_mm) < 1e-9 and abs(e.deviation_deg) < 1e-9


def test_table2_instrument_parameters_exactly(vs060, vs_analysis):
    for alias, classes in TABLE2_INSTRUMENT.items():
        got = tuple(effect(vs060, vs_analysis, alias, p).cls for p in ("xz", "yz"))
        assert got == classes, alias
    assert effect(vs060, vs_analysis, "d6", "xz").position_mm == pytest.approx(5.0, abs=1e-6)
    assert abs(effect(vs060, vs_analysis, "d4", "xz").deviation_deg) == pytest.approx(
        CLOSED_FORM_DEV_DEG, abs=0.08
    )
    assert effect(vs060, vs_analysis, "d1", "xz").cls == "none"


def test_o2_and_l1_are_found_coupled(eye5dof, eye_analysis):
    o2, l1 = eye5dof.canonical("o2"), eye5dof.canonical("l1")
    assert any(o2 in group and l1 in group for group in eye_analysis.coupled)
    d5, o1 = eye5dof.canonical("d5"), eye5dof.canonical("o1")
    assert not any(d5 in group and o1 in group for group in eye_analysis.coupled)


def test_identifiability_of_instrument_parameters(eye5dof, eye_analysis, vs_analysis):
    ident = eye_analysis.identifiability
    assert ident["rank"] == 3
    assert set(ident["identifiable"]) == set(eye5dof.instrument_parameters)
    assert ident["condition_number"] < 2.0
    observed = ident["observed_by"]
    assert {"d5.x", "o1.x"} <= set(observed["xz.position_mm"])  # XZ position sees d5 + o1
    assert "d5.x" in observed["xy.position_mm"] and "o1.x" not in observed["xy.position_mm"]
    assert vs_analysis.identifiability["rank"] == 3


def test_sensitivity_matches_the_closed_form(eye5dof, eye_analysis):
    cols = eye_analysis.parameters
    rows = eye_analysis.sensitivity_rows
    s = eye_analysis.sensitivity
    d5 = cols.index(eye5dof.canonical("d5"))
    l2 = cols.index(eye5dof.canonical("l2"))
    assert s[rows.index(("xz", "position_mm")), d5] == pytest.approx(1.0, abs=1e-6)
    assert s[rows.index(("xy", "position_mm")), d5] == pytest.approx(1.0, abs=1e-6)
    # d atan(e / 15) / d e at e = 0: 1/15 rad per mm = 3.82 deg per mm
    assert abs(s[rows.index(("xy", "deviation_deg")), l2]) == pytest.approx(
        math.degrees(1 / 15), rel=5e-3
    )


def test_thresholds_are_overridable(eye5dof):
    settings = AnalysisSettings(position_threshold_mm=6.0)
    result = analyse(eye5dof, settings)
    assert result.effects[eye5dof.canonical("d5")]["xz"].cls == "none"


def test_classify_and_coupling_helpers():
    assert classify(0.5, 0.0) == "pos" and classify(0.0, 2.0) == "dev"
    assert classify(0.5, 2.0) == "pos+dev" and classify(0.01, 0.01) == "none"
    import numpy as np

    m = np.array([[1.0, -2.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]])
    assert coupled_groups(["a", "b", "c", "d"], m) == [["a", "b"]]
