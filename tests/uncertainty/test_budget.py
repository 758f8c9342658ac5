"""The budget's arithmetic and the guard-banded decision (pure, fast)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rcmcal.uncertainty import Budget, Component, decide, decide_plane
from rcmcal.uncertainty.decision import Decision
from rcmcal.uncertainty.propagate import linearised, rectangular, scale_mm, spread


def budget(*pairs: tuple[str, float, float]) -> Budget:
    return Budget.of(Component(n, mm, deg) for n, mm, deg in pairs)


def test_components_combine_by_root_sum_of_squares_and_expand_by_k():
    b = budget(("line_fit", 0.03, 0.2), ("camera_intrinsics", 0.04, 0.0))
    assert b.u_mm == pytest.approx(0.05) and b.U_mm == pytest.approx(0.10)
    assert b.u_deg == pytest.approx(0.2) and b.U_deg == pytest.approx(0.4) and b.k == 2
    doc = b.as_dict()
    assert set(doc) >= {"components", "u_mm", "U_mm", "u_deg", "U_deg", "k"}
    assert Budget.from_dict(doc).as_dict() == doc
    assert b.dominant().name == "line_fit"  # 0.2 of 0.2 deg beats 0.04 of 0.05 mm


@pytest.mark.parametrize("mm", [-0.1, math.nan, math.inf])
def test_a_component_is_finite_and_not_negative(mm):
    with pytest.raises(ValueError, match="finite and >= 0"):
        Component("x", mm, 0.0)


@pytest.mark.parametrize(
    "error, big_u, verdict",
    [
        (0.30, 0.10, "within"),  # 0.40 <= 0.5
        (-0.40, 0.10, "within"),  # at the edge: |e| + U == T
        (0.45, 0.10, "undecided"),  # 0.49 passes the simple rule, not the guard band
        (0.55, 0.10, "undecided"),
        (0.61, 0.10, "out"),
        (-0.70, 0.10, "out"),
    ],
)
def test_the_guard_band(error, big_u, verdict):
    assert decide(error, big_u, 0.5) == verdict


def test_the_simple_rule_ignores_the_uncertainty():
    assert decide(0.49, 10.0, 0.5, "simple") == "within"
    assert decide(0.5, 0.0, 0.5, "simple") == "out"
    with pytest.raises(ValueError, match="guarded or simple"):
        decide(0.1, 0.1, 0.5, "lenient")


def test_an_undecided_plane_says_why_and_what_would_decide_it():
    b = budget(("line_fit", 0.05, 0.1))
    p = decide_plane("xz", 0.45, 0.1, b, 0.5, 1.0)
    assert p.verdict == "undecided"
    assert "position +0.450 +- 0.100 mm" in p.reasons[0]
    assert "more frames or a wider sweep" in p.remedies and any("repeats" in r for r in p.remedies)
    clear = decide_plane("xy", 0.01, 0.1, b, 0.5, 1.0)
    text = Decision("guarded", (p, clear)).reason()
    assert Decision("guarded", (p, clear)).verdict == "undecided"
    assert text.startswith("undecided: this measurement cannot tell") and "plane xz" in text
    assert "plane xy" not in text


def test_a_weak_camera_turns_a_pass_into_undecided_but_not_a_fail():
    b = budget(("line_fit", 0.01, 0.01))
    weak = ["cam.yaml: focal sigma fx 1.5 % exceeds 1 % (a weak camera calibration)"]
    p = decide_plane("xz", 0.01, 0.01, b, 0.5, 1.0, weak=weak)
    assert p.verdict == "undecided" and weak[0] in p.reasons
    assert any("camera calibration" in r for r in p.remedies)
    assert decide_plane("xz", 2.0, 0.01, b, 0.5, 1.0, weak=weak).verdict == "out"
    assert decide_plane("xz", 0.01, 0.01, b, 0.5, 1.0, "simple", weak).verdict == "within"


def test_out_in_one_quantity_beats_undecided_in_the_other():
    b = budget(("line_fit", 0.1, 0.1))
    assert decide_plane("xz", 0.45, 2.0, b, 0.5, 1.0).verdict == "out"


def test_linearised_propagation_is_exact_for_a_linear_function():
    def f(d):
        x, y = d.get("x", 0.0), d.get("y", 0.0)
        return np.array([3.0 * x - 2.0 * y, 0.5 * y])

    out = linearised(f, {"x": 0.1, "y": 0.2, "z": 0.0})
    assert out["x"] == pytest.approx([0.3, 0.0]) and out["y"] == pytest.approx([0.4, 0.1])
    assert not out["z"].any()


def test_scale_rectangular_and_spread():
    assert scale_mm(-15.0, 0.01) == pytest.approx(0.15)
    assert rectangular(math.sqrt(3)) == pytest.approx(1.0)
    assert spread([1.0]) == 0.0 and spread([1.0, 3.0]) == pytest.approx(math.sqrt(2))


def test_a_tracked_sweep_counts_the_tracker_noise_and_notes_the_tip():
    from rcmcal.tracking.sweep import tracker_budget

    doc = tracker_budget(0.01, math.radians(0.05), 500)
    assert doc["components"]["tracker"]["mm"] == pytest.approx(0.01)
    assert doc["U_deg"] == pytest.approx(0.1) and doc["weak"] == []
    assert any("tip sigma" in n for n in doc["notes"])
    assert tracker_budget(math.nan, math.nan, 3)["u_mm"] == 0.0
