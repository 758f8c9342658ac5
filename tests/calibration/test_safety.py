"""The safety envelope holds whatever goes in: property tests over random protocols (gains,
hand-edited steps), measurements (NaN, inf, huge, booleans) and step bounds.

The invariant: an update either raises an :class:`RcmcalError` (the CLI's one line, exit 2) or
returns a model whose values are finite, whose every change is within the bounds, and that
moves instrument parameters only.
"""

from __future__ import annotations

import dataclasses
import json
import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rcmcal.analysis.analyzer import AnalysisSettings, analyse
from rcmcal.analysis.protocol import build_protocol
from rcmcal.analysis.protocol_io import dump_yaml
from rcmcal.calibration import (
    PlaneResidual,
    StepBounds,
    UnsafeUpdateError,
    check_update,
    gauss_newton_step,
    rules_updates,
)
from rcmcal.errors import RcmcalError
from rcmcal.robot.model import RobotModel
from rcmcal.units import user_scale

FIXTURES = [HealthCheck.function_scoped_fixture, HealthCheck.too_slow]

#: Hostile numbers: NaN, infinities, huge, tiny, booleans, integers.
hostile = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([1e6, -1e6, 1e300, -1e300, 5.0 + 1e-6, -5.0 - 1e-6, 0.0, -0.0]),
    st.integers(-(10**12), 10**12),
    st.booleans(),
)
plausible = st.floats(-50.0, 50.0, allow_nan=False)
bounds_strategy = st.builds(
    StepBounds,
    st.floats(1e-3, 20.0, allow_nan=False),
    st.floats(1e-3, 20.0, allow_nan=False),
)


@pytest.fixture(scope="module")
def protocol(eye5dof):
    return build_protocol(analyse(eye5dof, AnalysisSettings(samples_per_cycle=24)))


def assert_safe(before: RobotModel, after: RobotModel, bounds: StepBounds, allowed) -> None:
    for name, value in after.values.items():
        assert math.isfinite(value), name
        change = (value - before.values[name]) / user_scale(before, name)
        if name not in allowed:
            assert change == 0.0, name
        else:
            assert abs(change) <= bounds.limit(before, name) + 1e-9, (name, change)


@pytest.mark.slow
@settings(max_examples=1500, deadline=None, suppress_health_check=FIXTURES)
@given(
    changes=st.dictionaries(
        st.sampled_from(["d5.x", "o2.z", "l2.y", "o1.x", "d1.z", "d3.y"]), hostile, max_size=4
    ),
    bounds=bounds_strategy,
)
def test_check_update_lets_nothing_unsafe_through(eye5dof, protocol, changes, bounds):
    allowed = protocol.instrument_parameters
    try:
        after = check_update(eye5dof.model, changes, bounds, allowed)
    except UnsafeUpdateError:
        return
    assert_safe(eye5dof.model, after, bounds, allowed)
    assert RobotModel.from_xml(after.to_xml()).values == pytest.approx(after.values, abs=1e-12)


def hostile_protocol(protocol, gains, extra):
    """``protocol`` with random gains, and (bypassing the loader) ``extra`` non-instrument
    parameters listed in its steps."""
    steps = []
    for step, gain in zip(protocol.steps, gains):
        position = step.position + tuple(extra)
        table = {
            role: {n: gain for n in (position if role == "position" else step.deviation)}
            for role in ("position", "deviation")
        }
        steps.append(dataclasses.replace(step, position=position, gains=table))
    return dataclasses.replace(protocol, steps=tuple(steps))


@pytest.mark.slow
@settings(max_examples=1500, deadline=None, suppress_health_check=FIXTURES)
@given(
    gains=st.lists(hostile, min_size=2, max_size=2),
    errors=st.lists(st.tuples(hostile, hostile), min_size=2, max_size=2),
    extra=st.sampled_from([(), ("o1.x",), ("d1.z",)]),
    bounds=bounds_strategy,
)
def test_rules_updates_never_leave_the_envelope(eye5dof, protocol, gains, errors, extra, bounds):
    bad = hostile_protocol(protocol, gains, extra)
    measured = {p: PlaneResidual(*e) for p, e in zip(bad.plane_names, errors)}
    allowed = bad.instrument_parameters
    try:
        changes = rules_updates(bad, measured, bounds, eye5dof.model)
        after = check_update(eye5dof.model, changes, bounds, allowed)
    except RcmcalError:
        return
    assert_safe(eye5dof.model, after, bounds, allowed)


@pytest.mark.slow
@settings(max_examples=25, deadline=None, suppress_health_check=FIXTURES)
@given(
    errors=st.lists(st.tuples(st.one_of(hostile, plausible), plausible), min_size=2, max_size=2),
    bounds=bounds_strategy,
)
def test_gauss_newton_never_leaves_the_envelope(eye5dof, protocol, errors, bounds):
    measured = {p: PlaneResidual(*e) for p, e in zip(protocol.plane_names, errors)}
    allowed = protocol.instrument_parameters
    try:
        changes, _ = gauss_newton_step(eye5dof, eye5dof.model, protocol, measured, bounds)
        after = check_update(eye5dof.model, changes, bounds, allowed)
    except RcmcalError:
        return
    assert_safe(eye5dof.model, after, bounds, allowed)


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf, 0.0, -1.0, True, "5"])
def test_step_bounds_must_be_finite_and_positive(value):
    with pytest.raises(RcmcalError, match="max_step_mm must be a finite positive number"):
        StepBounds(max_step_mm=value)


def test_a_huge_gain_is_bounded(eye5dof, protocol):
    bad = hostile_protocol(protocol, [1e6, 1e6], ())
    changes = rules_updates(bad, {"xz": PlaneResidual(1.0, 0.0)}, StepBounds(), eye5dof.model)
    assert changes[eye5dof.canonical("d5")] == pytest.approx(5.0)


def test_a_non_instrument_parameter_is_refused(eye5dof, protocol):
    with pytest.raises(UnsafeUpdateError, match="o1.x: not an instrument parameter"):
        check_update(eye5dof.model, {"o1.x": 0.1}, StepBounds(), protocol.instrument_parameters)


@pytest.fixture(scope="module")
def protocol_file(tmp_path_factory, protocol):
    path = tmp_path_factory.mktemp("safety") / "eye.yaml"
    path.write_text(dump_yaml(protocol))
    return path


@pytest.mark.slow
@settings(max_examples=40, deadline=None, suppress_health_check=FIXTURES)
@given(
    rcm=st.one_of(hostile, plausible),
    deviation=st.one_of(hostile, plausible),
    method=st.sampled_from(["rules", "gauss-newton"]),
    step=st.sampled_from(["0.5", "5", "nan", "inf", "-1", "0", "1e6"]),
)
def test_the_update_command_writes_only_safe_urdfs(
    cli, tmp_path_factory, eye5dof, protocol, protocol_file, rcm, deviation, method, step
):
    folder = tmp_path_factory.mktemp("update")
    measured = folder / "xz.json"
    measured.write_text(json.dumps({"rcm_to_tip_mm": rcm, "deviation_deg": deviation}))
    out = folder / "next.urdf"
    res = cli("update", "--protocol", protocol_file, "--measured", f"xz={measured}",
              "--method", method, "--max-step-mm", step, "-o", out)  # fmt: skip
    if res.code != 0:
        assert res.code == 2 and len(res.err_lines) == 1 and not out.exists(), res.err
        return
    limit = float(step)
    assert math.isfinite(limit) and limit > 0
    after = RobotModel.load(out)
    assert_safe(eye5dof.model, after, StepBounds(max_step_mm=limit), protocol.instrument_parameters)
