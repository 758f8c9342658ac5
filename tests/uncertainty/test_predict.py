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


def _sweep_scatter(amplitude_deg, lines, radius_mm, across_mm, along_mm, sine, repeats=300):
    """The standard deviations (mm, deg) of the estimator's RCM distance and deviation over
    ``repeats`` synthetic sweeps whose lines scatter ``across_mm`` at the RCM (a pivot of the
    direction about the shoulder) and whose shoulders scatter ``along_mm`` along the needle."""
    import numpy as np

    from rcmcal.geometry.estimate import estimate_rcm

    rng = np.random.default_rng(7)
    phase = np.arange(lines) / (lines - 1)
    theta = np.radians(amplitude_deg) * (
        np.sin(2 * np.pi * phase) if sine else np.linspace(-1, 1, lines)
    )
    d = np.stack([np.sin(theta), -np.cos(theta)], axis=1)
    n = np.stack([np.cos(theta), np.sin(theta)], axis=1)  # across the needle
    distances, deviations = [], []
    for _ in range(repeats):
        shoulders = np.array([1.0, 2.0]) - radius_mm * d
        shoulders += d * rng.normal(0, along_mm, (lines, 1))
        tilt = rng.normal(0, across_mm / radius_mm, (lines, 1))  # offset at the RCM
        est = estimate_rcm(shoulders, d + tilt * n, radius_mm + 20.0)
        distances.append(est.rcm_to_tip)
        deviations.append(np.degrees(est.deviation_rad))
    return float(np.std(distances)), float(np.std(deviations))


@pytest.mark.parametrize("sine", [False, True])
def test_the_line_fit_and_the_deviation_against_a_monte_carlo_of_the_estimator(sine):
    import math

    from rcmcal.uncertainty.predict import UNIFORM_SWEEP_RMS

    rms = 1 / math.sqrt(2) if sine else UNIFORM_SWEEP_RMS
    pixel, across, along = 0.016, 0.5, 0.2  # px
    measured = _sweep_scatter(8.0, 121, 15.0, across * pixel, along * pixel, sine)
    predicted = predict_camera(
        pixel, 121, 8.0, 15.0, across, sweep_rms=rms, shoulder_noise_px=along
    ).components[0]
    assert predicted.mm == pytest.approx(measured[0], rel=0.3)
    assert predicted.deg == pytest.approx(measured[1], rel=0.3)
    # without the shoulder's own figure the line noise stands for it: larger
    assert predict_camera(pixel, 121, 8.0, 15.0, across, sweep_rms=rms).components[0].deg > (
        1.5 * predicted.deg
    )


def test_a_tracker_prediction_counts_the_lever_and_the_tool_tip():
    from rcmcal.uncertainty.predict import predict_tracker, tracker_line_noise_mm

    s_e, s_r = tracker_line_noise_mm(0.1, 0.05, 70.0)
    assert s_r == pytest.approx(0.1 / 3**0.5)
    assert s_e > s_r  # the orientation noise over the 70 mm lever adds to the position's
    assert tracker_line_noise_mm(0.1, 0.0, 70.0)[0] == pytest.approx(s_r)
    bare = predict_tracker(0.1, 0.05, 70.0, 480, 6.0, 15.0)
    tipped = predict_tracker(0.1, 0.05, 70.0, 480, 6.0, 15.0, tip_sigma_mm=0.05)
    assert "tool_tip" not in bare.as_dict()["components"] and bare.notes
    assert tipped.as_dict()["components"]["tool_tip"]["mm"] == 0.05
    assert tipped.u_mm == pytest.approx((bare.u_mm**2 + 0.05**2) ** 0.5)
    more = predict_tracker(0.1, 0.05, 70.0, 4 * 480, 6.0, 15.0)
    assert more.u_mm == pytest.approx(bare.u_mm / 2)


def test_a_small_hub_face_is_predicted_as_the_measurement_reads_it():
    """The renderer's hub (a 1.8 mm face on a 0.642 mm needle, 1.2 px of blur) leaves rows clear
    of the blur at 0.064 mm/px and not at 0.08 (docs/vision.md: the measured shoulder changed
    from 0.08 mm/px on): there the shoulder term is 0.25 px per px of blur, as the budget's."""
    from rcmcal.uncertainty.face_size import SHOULDER_BIAS_PX, FaceSize, near_face_bias_px

    face = FaceSize(0.642, 1.8, 1.2)
    assert not face.is_small(0.064) and face.is_small(0.08) and face.is_small(0.1)
    assert face.shoulder_bias_px(0.064) == SHOULDER_BIAS_PX
    assert face.shoulder_bias_px(0.1) == pytest.approx(near_face_bias_px(1.2)) == 0.3
    plain = predict_camera(0.1, 121, 6.0, 15.0)
    small = predict_camera(0.1, 121, 6.0, 15.0, face=face)
    [seg] = [c for c in small.components if c.name == "segmentation"]
    [seg_plain] = [c for c in plain.components if c.name == "segmentation"]
    assert seg.mm == pytest.approx(0.3 * 0.1) and "small hub face" in seg.basis
    assert seg_plain.mm == pytest.approx(SHOULDER_BIAS_PX * 0.1)
    large = predict_camera(0.1, 121, 6.0, 15.0, face=FaceSize(0.642, 5.0, 1.2))
    assert large.u_mm == pytest.approx(plain.u_mm)


def test_protocol_predicts_a_small_hub_face_and_refuses_one_narrower_than_the_needle(cli):
    import json

    argv = ["protocol", "eye5dof", "--pixel-size-mm", "0.1", "--json"]
    plain = json.loads(cli(*argv).out)["prediction"]
    small = json.loads(cli(*argv, "--hub-face-diameter-mm", "1.8").out)["prediction"]
    assert small["hub_face_diameter_mm"] == 1.8 and small["blur_px"] == 1.2
    seg = small["uncertainty"]["components"]["segmentation"]
    assert seg["mm"] == pytest.approx(0.03) and small["uncertainty"]["U_mm"] > 2 * plain[
        "uncertainty"]["U_mm"]  # fmt: skip
    done = cli(*argv, "--hub-face-diameter-mm", "0.5")
    assert done.code == 2 and done.err_lines == [
        "rcmcal: error: --hub-face-diameter-mm 0.5: the hub's face must be wider than the "
        "needle (0.642 mm)"
    ]
