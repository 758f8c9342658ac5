"""Light rims on a polished needle's silhouette (rcmcal.vision.needle_rims): a specular profile
gets an unknown depth with a stated range, a matte one a measured depth, and neither prints a
depth the data cannot support."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from rcmcal.vision.camera_model import CameraModel
from rcmcal.vision.needle_rims import is_specular
from rcmcal.vision.observe import observe_frame

PX_MM, Z_MM = 0.032, 150.0


def _frame(rim_px: float, seed: int = 0, diameter_px: float = 20.0) -> np.ndarray:
    """A backlit needle (background 240) along the rows, 20 px wide, dark core 107 and light
    rims (200) ``rim_px`` wide inside its silhouette (the issue's profile), a dark hub at its
    right end, blurred 0.7 px, read noise 1.5 DN; drawn at 4x and area-averaged."""
    s = 4
    h, w, yc = 300, 800, 150.3
    y, x = np.mgrid[0 : h * s, 0 : w * s].astype(np.float32) / s + 0.5 / s - 0.5
    d = np.abs(y - yc)
    img = np.full(y.shape, 240.0, np.float32)
    shaft = (x > 100) & (x < 600)
    img[shaft & (d < 0.5 * diameter_px)] = 200.0
    img[shaft & (d < 0.5 * diameter_px - rim_px)] = 107.0
    img[(x >= 600) & (x < 700) & (d < 35)] = 60.0
    img = cv2.resize(img, (w, h), interpolation=cv2.INTER_AREA)
    img = cv2.GaussianBlur(img, (0, 0), 0.7)
    img += np.random.default_rng(seed).normal(0, 1.5, img.shape).astype(np.float32)
    return np.clip(np.round(img), 0, 255).astype(np.uint8)


def _model(w: int = 800, h: int = 300) -> CameraModel:
    f = Z_MM / PX_MM
    K = np.array([[f, 0, (w - 1) / 2], [0, f, (h - 1) / 2], [0, 0, 1.0]])
    return CameraModel(w, h, K, np.zeros(5), np.zeros(3), np.array([0, 0, Z_MM * 1e-3]))


def _observe(frame: np.ndarray):
    from rcmcal.plugin.manager import default_registry

    seg = default_registry().segmenter("opencv").factory()
    return observe_frame(frame, seg.segment(frame), _model())


def test_rims_are_measured_and_mark_a_specular_profile():
    obs = _observe(_frame(2.5))
    assert obs.ok, obs.reason
    # the steepest points read the core (the 15 px), the rims their own width
    assert obs.diameter_px == pytest.approx(15.0, abs=0.4)
    # the rim reads low by about half the inner step's blur offset
    assert 1.4 < obs.rim_px < 2.8
    assert obs.foot_px > obs.rim_px
    assert is_specular(obs.rim_px, obs.blur_px)


def test_a_step_edge_has_no_rim():
    obs = _observe(_frame(0.0))
    assert obs.ok, obs.reason
    assert obs.diameter_px == pytest.approx(20.0, abs=0.3)
    assert abs(obs.rim_px) < 0.3
    assert not is_specular(obs.rim_px, obs.blur_px)


def test_specular_depth_is_unknown_with_a_range_and_no_depth_warning():
    from rcmcal.vision.evaluate import plane_map_for
    from rcmcal.vision.needle_depth import needle_depth

    plane_map = plane_map_for(None, _model(), None)
    rims = [_observe(_frame(2.5, seed)) for seed in range(5)]
    depth = needle_depth(rims, plane_map, 20.0 * PX_MM)
    assert depth.status == "unknown" and depth.depth_mm is None
    lo, hi = depth.range_mm
    assert lo < -30.0 and -1.0 < hi < 1.0  # the core's width says -50 mm; the truth is 0
    out = depth.as_dict()
    assert out["bound_mm"] == pytest.approx(max(abs(lo), abs(hi)))
    (line,) = depth.warnings(15.0)
    assert "unknown" in line and "off the calibrated plane" in line and "+-" not in line
    steps = [_observe(_frame(0.0, seed)) for seed in range(5)]
    measured = needle_depth(steps, plane_map, 20.0 * PX_MM)
    assert measured.status == "measured"
    assert abs(measured.depth_mm) < 3 * measured.depth_std_mm
