"""Accuracy of RCM measurement from simulated frames against the exact geometry.

Truth: :func:`rcmcal.geometry.estimate.estimate_rcm` on the exact 2-D geometry of the maneuver.
Target (issue 4): RCM distance within 0.02 mm, deviation within 0.05 degree.
Most cases run at half resolution (2012 x 1518 px at 0.032 mm/px: a 20 px wide needle);
one runs at the paper's full resolution.
"""

from __future__ import annotations

import numpy as np
import pytest
from rcmcal_plugins.opencv_segmenter import OpenCVSegmenter

from rcmcal.sim.looks import LOOKS
from rcmcal.sim.maneuver import render_plane_maneuver, stage_maneuver, truth_of
from rcmcal.vision.evaluate import evaluate_frames

#: What ``--segmenter opencv`` resolves to.
SEGMENTER = OpenCVSegmenter()

TOL_MM = 0.02
TOL_DEG = 0.05


def _check(maneuver, pixel_size_m, width, height, look, seed):
    truth = truth_of(maneuver)
    frames, camera, _ = render_plane_maneuver(
        maneuver, pixel_size_m, width, height, look=look, seed=seed
    )
    result = evaluate_frames(
        frames, pixel_size_mm=pixel_size_m * 1e3, needle_length_mm=35.0, segmenter=SEGMENTER
    )
    assert result["frames_used"] == len(frames)
    err_mm = result["rcm_to_tip_mm"] - truth["rcm_to_tip_mm"]
    err_deg = result["deviation_deg"] - truth["deviation_deg"]
    assert abs(err_mm) < TOL_MM, (err_mm, truth, result)
    assert abs(err_deg) < TOL_DEG, (err_deg, truth, result)
    # a hub face of many pixels: its rows clear of the shaft's blur, the 0.1 px term
    assert "small hub face" not in result["uncertainty"]["components"]["segmentation"]["basis"]
    return result, truth


@pytest.mark.slow
@pytest.mark.parametrize(
    "seed, angle_deg, offset_mm, rcm_mm, look",
    [
        (0, 180.0, 0.0, 20.0, "default"),  # paper-like: tip to the left
        (1, 0.0, 1.2, 18.5, "default"),  # tip to the right, deviation > 0
        (2, 90.0, -1.5, 21.5, "color-orange-hub"),  # tip up
        (3, 263.0, 0.8, 17.0, "dim-noisy"),  # tip down, near-vertical
        (4, 147.0, -0.6, 22.0, "color-blue-hub"),  # oblique
    ],
)
def test_half_resolution_accuracy(seed, angle_deg, offset_mm, rcm_mm, look):
    m = stage_maneuver(
        needle_angle=np.deg2rad(angle_deg),
        rcm_to_tip=rcm_mm * 1e-3,
        lateral_offset=offset_mm * 1e-3,
        frames=30,
    )
    lk = LOOKS[look]
    lk = lk.with_(blur_sigma_px=0.5 * lk.blur_sigma_px)  # same optics at half the resolution
    _check(m, 0.032e-3, 2012, 1518, lk, seed)


@pytest.mark.slow
def test_full_resolution_paper_settings():
    m = stage_maneuver(
        needle_angle=np.deg2rad(184.0), rcm_to_tip=0.0195, lateral_offset=-0.9e-3, frames=24
    )
    result, truth = _check(m, 0.016e-3, 4024, 3036, LOOKS["default"], 7)
    # the pipeline's own uncertainty estimate is small, as the accuracy is
    assert result["deviation_std_deg"] < 0.05


@pytest.mark.slow
def test_rotation_stage_validation_scenario():
    """The paper's Fig. 12: +-14 degrees three times about a known point (offset 0)."""
    m = stage_maneuver(
        needle_angle=np.pi, amplitude=np.deg2rad(14.0), cycles=3, frames=36, rcm_to_tip=0.020
    )
    result, truth = _check(m, 0.032e-3, 2012, 1518, LOOKS["default"].with_(blur_sigma_px=0.6), 11)
    assert abs(truth["rcm_to_tip_mm"] - 20.0) < 1e-9
    assert abs(truth["deviation_deg"]) < 1e-9


@pytest.mark.parametrize("blur", [0.4, 1.2])
@pytest.mark.parametrize("scale", [6, 8])
def test_coarse_pixels_stay_close_and_warn(scale, blur):
    """A needle only 5-7 px wide and a hub face of 7-9 px: the RCM within 0.15 px (the shoulder
    read beside the shaft, the face being too small for rows clear of its blur: its corner rows
    alone were 0.3-0.6 px behind at 0.4 px of blur, 1.9 px at 1.2), and a warning."""
    m = stage_maneuver(needle_angle=np.pi, lateral_offset=1e-3, frames=30)
    truth = truth_of(m)
    px = 0.016e-3 * scale
    look = LOOKS["default"].with_(blur_sigma_px=blur)
    frames, _, _ = render_plane_maneuver(m, px, 4024 // scale, 3036 // scale, look=look, seed=1)
    result = evaluate_frames(
        frames, pixel_size_mm=px * 1e3, needle_length_mm=35.0, segmenter=SEGMENTER
    )
    assert abs(result["rcm_to_tip_mm"] - truth["rcm_to_tip_mm"]) < 0.15 * px * 1e3
    assert abs(result["deviation_deg"] - truth["deviation_deg"]) < 0.2
    assert "small hub face" in result["uncertainty"]["components"]["segmentation"]["basis"]
    assert any("px wide" in w for w in result["warnings"])
