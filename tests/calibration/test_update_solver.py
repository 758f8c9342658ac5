"""The Gauss-Newton update's solver and the shortcuts that make a calibration cheap.

- The update (cached software-model sensitivity, Broyden updates) reaches the same fit as the
  textbook Gauss-Newton that re-evaluates the Jacobian at every iterate.
- A :class:`PlaneAnalyzer` computes its at-software sensitivity once, and returns copies.
- ``RobotModel.within_limits`` agrees with the per-joint ``limit_violations``.
- ``verified_urdf`` refuses a URDF text that would not load.
"""

from __future__ import annotations

import numpy as np
import pytest

from rcmcal.analysis.analyzer import AnalysisSettings, PlaneAnalyzer, analyse
from rcmcal.analysis.protocol import build_protocol
from rcmcal.calibration import (
    PlaneResidual,
    StepBounds,
    UnsafeUpdateError,
    gauss_newton_step,
    verified_urdf,
)
from rcmcal.units import user_scale


@pytest.fixture(scope="module")
def protocol(eye5dof):
    return build_protocol(analyse(eye5dof, AnalysisSettings(samples_per_cycle=24)))


def textbook_gauss_newton(setup, protocol, errors, iterations=20):
    """Undamped, unbounded Gauss-Newton with the Jacobian re-evaluated at every iterate."""
    names = [
        n for n in protocol.identifiability.identifiable if n in protocol.instrument_parameters
    ]
    analyzer = PlaneAnalyzer(setup, protocol.maneuver)
    rows = analyzer.sensitivity_rows()
    weight = 1.0 / protocol.tolerance.scale(rows)
    target = np.array([errors[p].of(q) for p, q in rows])
    scale = np.array([user_scale(setup.model, n) for n in names])

    def physical(x):
        return setup.model.with_deltas({n: v * s for n, v, s in zip(names, x, scale)})

    def residual(x):
        measured = analyzer.measure(physical(x))
        return weight * (np.array([getattr(measured[p], q) for p, q in rows]) - target)

    x = np.zeros(len(names))
    for _ in range(iterations):
        jac = weight[:, None] * analyzer.sensitivity(names, around=physical(x))
        x = x - np.linalg.lstsq(jac, residual(x), rcond=None)[0]
    return dict(zip(names, x)), float(np.max(np.abs(residual(x))))


@pytest.mark.parametrize(
    "errors_mm_deg",
    [
        {"xz": (0.8, 0.5), "xy": (-0.6, 0.3)},
        {"xz": (-2.5, 1.5), "xy": (2.0, -1.0)},  # far from linear: several inner iterations
    ],
)
def test_update_reaches_the_textbook_gauss_newton_fit(eye5dof, protocol, errors_mm_deg):
    errors = {p: PlaneResidual(*v) for p, v in errors_mm_deg.items()}
    assert set(errors) == {s.plane for s in protocol.steps}
    bounds = StepBounds(50.0, 50.0)  # wide: nothing is clipped, the fits must agree
    updates, unexplained = gauss_newton_step(eye5dof, eye5dof.model, protocol, errors, bounds)
    reference, reference_unexplained = textbook_gauss_newton(eye5dof, protocol, errors)
    assert updates.keys() == reference.keys()
    for name, value in reference.items():
        assert abs(value) > 1e-3, name  # a real update, not a trivial zero
        assert updates[name] == pytest.approx(value, abs=1e-4), name
    assert unexplained == pytest.approx(reference_unexplained, abs=1e-3)


def test_analyzer_computes_its_software_sensitivity_once(eye5dof, protocol, monkeypatch):
    analyzer = PlaneAnalyzer(eye5dof, protocol.maneuver)
    names = list(protocol.instrument_parameters)
    first = analyzer.sensitivity(names)
    calls = []
    original = type(analyzer).measure
    monkeypatch.setattr(
        type(analyzer), "measure", lambda self, p: calls.append(1) or original(self, p)
    )
    again = analyzer.sensitivity(names)
    assert calls == []
    np.testing.assert_array_equal(first, again)
    again[:] = 0.0  # a copy: the cache is not corrupted by a caller
    np.testing.assert_array_equal(analyzer.sensitivity(names), first)
    recomputed = analyzer.sensitivity(names, around=eye5dof.model.with_deltas({}))
    assert calls  # an explicit physical robot is measured
    np.testing.assert_allclose(recomputed, first, rtol=1e-9, atol=1e-12)


def test_within_limits_agrees_with_limit_violations(eye5dof):
    model = eye5dof.model
    rng = np.random.default_rng(3)
    span = model.upper - model.lower
    for _ in range(200):
        q = model.lower - 0.1 * span + 1.2 * span * rng.random(len(span))
        assert model.within_limits(q) == (model.limit_violations(q) == [])
    inside = 0.5 * (model.lower + model.upper)
    assert model.within_limits(np.vstack([inside, inside]))
    assert not model.within_limits(np.vstack([inside, model.upper + 1.0]))
    assert not model.within_limits(np.full(len(span), np.nan))
    assert model.limit_violations(np.full(len(span), np.nan))


def test_verified_urdf_reloads_the_text(eye5dof, monkeypatch):
    model = eye5dof.model.with_deltas({})
    text = verified_urdf(model)
    assert text == model.to_xml()
    monkeypatch.setattr(type(model), "to_xml", lambda self: "<robot name='x'><link")
    with pytest.raises(UnsafeUpdateError, match="does not load"):
        verified_urdf(model)
