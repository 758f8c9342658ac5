"""The RCM estimator (pure functions) against closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rcmcal.geometry.estimate import (
    EstimationError,
    bootstrap_std,
    estimate_rcm,
    least_squares_point,
)


def rot(t):
    return np.array([[math.cos(t), -math.sin(t)], [math.sin(t), math.cos(t)]])


def pivot(rcm, direction0, shoulder_offset, angles, shoulder_to_rcm=15.0):
    """Needle lines pivoting about ``rcm``; each line offset sideways by ``shoulder_offset``."""
    normal0 = np.array([-direction0[1], direction0[0]])
    shoulders = np.array(
        [rcm + rot(t) @ (-shoulder_to_rcm * direction0 + shoulder_offset * normal0) for t in angles]
    )
    directions = np.array([rot(t) @ direction0 for t in angles])
    return shoulders, directions


ANGLES = np.radians(6) * np.sin(np.linspace(0, 4 * np.pi, 121))


def test_least_squares_point_of_lines_through_a_point():
    rng = np.random.default_rng(0)
    point = np.array([3.0, -2.0])
    dirs = rng.normal(size=(10, 2))
    pts = point + dirs * rng.uniform(-5, 5, (10, 1))
    np.testing.assert_allclose(least_squares_point(pts, dirs), point, atol=1e-12)


@pytest.mark.parametrize("heading", [0.0, 1.0, math.pi / 2, 2.5, -math.pi / 2])
def test_perfect_pivot_any_orientation(heading):
    d0 = np.array([math.cos(heading), math.sin(heading)])
    shoulders, directions = pivot(np.array([1.0, 2.0]), d0, 0.0, ANGLES)
    est = estimate_rcm(shoulders, directions, 35.0)
    np.testing.assert_allclose(est.rcm_point, [1.0, 2.0], atol=1e-9)
    assert est.rcm_to_tip == pytest.approx(20.0, abs=1e-9)
    assert est.deviation_rad == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize("offset", [-5.0, -1.8, 1.0, 5.0])
def test_sideways_offset_gives_deviation_of_the_closed_form(offset):
    """A perpendicular offset e tilts the trajectory by atan(e / (L - r)) = atan(e / 15 mm),
    signed (docs/analysis.md: o2 and l2 of eye5dof)."""
    d0 = np.array([0.0, -1.0])
    shoulders, directions = pivot(np.zeros(2), d0, offset, ANGLES)
    est = estimate_rcm(shoulders, directions, 35.0)
    assert est.rcm_to_tip == pytest.approx(20.0, abs=1e-6)
    # the least-squares point of lines tangent to a circle lies slightly outside it, which
    # adds 0.3 % to the angle at +-6 degrees
    assert abs(est.deviation_rad) == pytest.approx(math.atan(abs(offset) / 15.0), rel=4e-3)
    assert math.copysign(1, est.deviation_rad) == -math.copysign(1, offset)


def test_pivot_point_further_along_gives_the_position():
    d0 = np.array([1.0, 0.0])
    shoulders, directions = pivot(np.zeros(2), d0, 0.0, ANGLES, shoulder_to_rcm=13.0)
    assert estimate_rcm(shoulders, directions, 35.0).rcm_to_tip == pytest.approx(22.0, abs=1e-9)


def test_mirroring_flips_the_sign_of_the_deviation():
    d0 = np.array([0.0, -1.0])
    shoulders, directions = pivot(np.zeros(2), d0, 2.0, ANGLES)
    mirror = np.array([1.0, -1.0])
    a = estimate_rcm(shoulders, directions, 35.0).deviation_rad
    b = estimate_rcm(shoulders * mirror, directions * mirror, 35.0).deviation_rad
    assert a == pytest.approx(-b, rel=1e-9)


def test_degenerate_input_is_refused():
    d0 = np.array([1.0, 0.0])
    shoulders, directions = pivot(np.zeros(2), d0, 0.0, ANGLES)
    with pytest.raises(EstimationError, match="too few"):
        estimate_rcm(shoulders[:3], directions[:3], 35.0)
    flat = np.radians(0.2) * np.sin(np.linspace(0, 4 * np.pi, 50))
    s2, d2 = pivot(np.zeros(2), d0, 0.0, flat)
    with pytest.raises(EstimationError, match="angular spread"):
        estimate_rcm(s2, d2, 35.0)
    bad = shoulders.copy()
    bad[4] = np.nan
    with pytest.raises(EstimationError, match="NaN"):
        estimate_rcm(bad, directions, 35.0)


def test_bootstrap_reflects_noise():
    rng = np.random.default_rng(1)
    d0 = np.array([1.0, 0.0])
    shoulders, directions = pivot(np.zeros(2), d0, 0.0, ANGLES)
    quiet = bootstrap_std(shoulders, directions, 35.0, samples=50)
    noisy = bootstrap_std(
        shoulders + rng.normal(0, 0.01, shoulders.shape), directions, 35.0, samples=50
    )
    assert quiet[0] < 1e-9 and noisy[0] > 1e-4
