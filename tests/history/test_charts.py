"""The control charts against their closed forms, and the drift warning."""

from __future__ import annotations

from datetime import datetime, timezone

import numpy as np
import pytest

from rcmcal.history.charts import (
    D2,
    WARN_WITHIN_RUNS,
    ewma,
    individuals_limits,
    robot_series,
    runs_to_tolerance,
)
from rcmcal.history.summary import days_since_calibration, summary


def _runs(values, kind="verify", start_day=1):
    return [
        {
            "id": i + 1,
            "utc": f"2026-01-{start_day + i:02d}T00:00:00Z",
            "kind": "calibrate" if i == 0 else kind,
            "robot": "eye5dof",
            "robot_serial": None,
            "verdict": "within",
            "results": {
                "xz": {
                    "position_error_mm": v,
                    "deviation_deg": 0.0,
                    "uncertainty": {"position_mm": 0.01, "deviation_deg": 0.02, "kind": "expanded"},
                    "tolerance": {"position_mm": 0.5, "deviation_deg": 1.0},
                }
            },
        }
        for i, v in enumerate(values)
    ]


def test_the_individuals_limits_are_the_mean_plus_minus_three_moving_range_sigmas():
    x = np.array([0.1, 0.3, 0.2, 0.4])
    low, centre, high = individuals_limits(x)
    sigma = np.mean([0.2, 0.1, 0.2]) / D2
    assert centre == pytest.approx(0.25)
    assert (low, high) == pytest.approx((0.25 - 3 * sigma, 0.25 + 3 * sigma))
    assert individuals_limits(x[:2]) is None


def test_the_ewma_recursion():
    z = ewma(np.array([1.0, 0.0, 0.0]), 0.2)
    assert z == pytest.approx([1.0, 0.8, 0.64])


def test_a_linear_drift_reaches_the_tolerance_when_the_line_says():
    x = 0.1 * np.arange(4)  # 0, 0.1, 0.2, 0.3: 0.5 two runs after the last
    assert runs_to_tolerance(x, 0.5) == pytest.approx(2.0)
    assert runs_to_tolerance(-x, 0.5) == pytest.approx(2.0)  # towards -tolerance
    assert runs_to_tolerance(np.full(5, 0.2), 0.5) is None  # flat: never
    assert runs_to_tolerance(np.array([0.1, 0.6, 0.7]), 0.5) == 0.0  # beyond already


def test_the_series_and_the_warning_of_a_drifting_robot():
    series = robot_series(_runs([0.0, 0.1, 0.2, 0.3]))
    position = next(s for s in series if s.quantity == "position_error_mm")
    assert position.kinds == ("calibrate", "verify", "verify", "verify")
    assert position.error_kind == "expanded" and position.tolerance == 0.5
    assert position.errors == pytest.approx([0.01] * 4)
    assert "leaves the tolerance of ±0.5 mm within 2 runs" in position.warning()
    steady = robot_series(_runs([0.1, 0.12, 0.09, 0.11]))
    assert all(s.warning() is None for s in steady)
    far = 0.5 / (WARN_WITHIN_RUNS + 5)  # reaches the tolerance after more runs than warned of
    slow = robot_series(_runs([0.0, far / 10, 2 * far / 10, 3 * far / 10]))
    assert all(s.warning() is None for s in slow)


def test_days_since_the_last_good_calibration():
    runs = _runs([0.0, 0.1])
    now = datetime(2026, 1, 11, 12, tzinfo=timezone.utc)
    assert days_since_calibration(runs, now) == pytest.approx(10.5)
    runs[0]["verdict"] = "out"
    assert days_since_calibration(runs, now) is None
    assert summary(_runs([0.0, 0.1, 0.2, 0.3]), now)["robots"]["eye5dof"]["warnings"]
