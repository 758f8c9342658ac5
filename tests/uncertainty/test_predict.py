"""The prediction before moving against the bootstrap of the same maneuver (synthetic lines)."""

from __future__ import annotations

import pytest

from rcmcal.uncertainty.predict import frames_for, predict_camera
from rcmcal.vision.evaluate import evaluate_observations
from tests.uncertainty.test_camera_budget import camera, observations


def test_the_predicted_line_fit_is_within_30_percent_of_the_bootstrap():
    model = camera(None)
    pixel = model.nominal_pixel_size_mm()
    measured = evaluate_observations(observations(model, seed=3), pixel)
    noise_px = measured["line_residual_rms_mm"] / pixel
    predicted = predict_camera(pixel, measured["frames_used"], 6.0, 15.0, noise_px)
    line = next(c for c in predicted.components if c.name == "line_fit")
    assert line.mm == pytest.approx(measured["rcm_to_tip_std_mm"], rel=0.3)


def test_frames_for_a_target_and_a_target_no_frame_count_reaches():
    need = frames_for(0.002, 0.016, 6.0, 0.05)
    assert need is not None
    assert predict_camera(0.016, need, 6.0, 15.0, 0.05).u_mm <= 0.002
    assert predict_camera(0.016, need - 1, 6.0, 15.0, 0.05).u_mm > 0.002
    assert frames_for(0.001, 0.016, 6.0) is None  # the 0.1 px bias alone is 0.0016 mm
