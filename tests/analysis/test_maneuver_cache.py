"""The shared maneuver cache: a maneuver or an analyzer per software model, computed once; the
least recently used one leaves first; NO_CACHE keeps nothing."""

from __future__ import annotations

import numpy as np

from rcmcal.analysis.analyzer import AnalysisSettings, PlaneAnalyzer
from rcmcal.analysis.maneuver_cache import NO_CACHE, ManeuverCache

SETTINGS = AnalysisSettings(samples_per_cycle=16, repetitions=1)


def _plane(setup):  # noqa: ANN001, ANN202
    spec = setup.plane_specs[0]
    return spec.name, np.asarray(spec.normal, float)


def test_a_maneuver_is_solved_once_per_software_model(eye5dof):
    cache = ManeuverCache()
    name, normal = _plane(eye5dof)
    first = cache.maneuver(eye5dof.controller(), name, normal, repetitions=1, joint_limits=None)
    again = cache.maneuver(eye5dof.controller(), name, normal, repetitions=1)
    assert again is first  # a setting left at None is the same maneuver
    moved = eye5dof.model.with_deltas({eye5dof.instrument_parameters[0]: 1e-3})
    other = cache.maneuver(eye5dof.controller(model=moved), name, normal, repetitions=1)
    assert other is not first and len(cache) == 2
    np.testing.assert_array_equal(
        first.q, eye5dof.controller().maneuver(name, normal, repetitions=1).q
    )


def test_an_analyzer_shares_its_maneuvers_and_sensitivity(eye5dof):
    cache = ManeuverCache()
    analyzer = cache.analyzer(eye5dof, SETTINGS)
    assert cache.analyzer(eye5dof, SETTINGS, eye5dof.model) is analyzer
    plain = PlaneAnalyzer(eye5dof, SETTINGS)
    for plane, maneuver in plain.maneuvers.items():
        np.testing.assert_array_equal(analyzer.maneuvers[plane].q, maneuver.q)
    assert len(cache) == 3  # the analyzer and its two maneuvers


def test_the_least_recently_used_entry_leaves_first(eye5dof):
    cache = ManeuverCache(size=1)
    name, normal = _plane(eye5dof)
    first = cache.maneuver(eye5dof.controller(), name, normal, repetitions=1)
    cache.maneuver(eye5dof.controller(), name, normal, repetitions=2)
    assert len(cache) == 1
    assert cache.maneuver(eye5dof.controller(), name, normal, repetitions=1) is not first


def test_no_cache_computes_every_time(eye5dof):
    name, normal = _plane(eye5dof)
    first = NO_CACHE.maneuver(eye5dof.controller(), name, normal, repetitions=1)
    assert NO_CACHE.maneuver(eye5dof.controller(), name, normal, repetitions=1) is not first
    assert NO_CACHE.analyzer(eye5dof, SETTINGS) is not NO_CACHE.analyzer(eye5dof, SETTINGS)
    assert len(NO_CACHE) == 0
