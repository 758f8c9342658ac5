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


def _stripe_frame(seed: int = 0) -> np.ndarray:
    """The physically based polished profile, drawn like :func:`_frame`: a backlit needle 20 px
    wide (background 240, core 111) whose half towards the other camera's backlight mirrors it
    (157, from the edge to 1 px short of the axis) and whose far quarter mirrors its own
    backlight (157, 2.4 px wide at the edge)."""
    s = 4
    h, w, yc = 300, 800, 150.3
    y, x = np.mgrid[0 : h * s, 0 : w * s].astype(np.float32) / s + 0.5 / s - 0.5
    d = y - yc
    img = np.full(y.shape, 240.0, np.float32)
    shaft = (x > 100) & (x < 600)
    img[shaft & (np.abs(d) < 10.0)] = 111.0
    img[shaft & (((d > -10.0) & (d < -1.0)) | ((d > 7.6) & (d < 10.0)))] = 157.0
    img[(x >= 600) & (x < 700) & (np.abs(d) < 35)] = 60.0
    img = cv2.resize(img, (w, h), interpolation=cv2.INTER_AREA)
    img = cv2.GaussianBlur(img, (0, 0), 0.7)
    img += np.random.default_rng(seed).normal(0, 1.5, img.shape).astype(np.float32)
    return np.clip(np.round(img), 0, 255).astype(np.uint8)


def test_a_mirrored_light_stripe_marks_a_specular_profile_with_a_range_holding_the_truth():
    from rcmcal.vision.evaluate import plane_map_for
    from rcmcal.vision.needle_depth import needle_depth
    from rcmcal.vision.needle_rims import STRIPE_FRACTION

    obs = [_observe(_stripe_frame(seed)) for seed in range(4)]
    assert all(o.ok for o in obs)
    # no rim plateau at either edge (the rim rule stays silent), but a lit interior
    assert all(not is_specular(o.rim_px, o.blur_px) for o in obs)
    assert all(o.stripe_frac > STRIPE_FRACTION for o in obs)
    depth = needle_depth(obs, plane_map_for(None, _model(), None), 20.0 * PX_MM)
    assert depth.status == "unknown" and depth.depth_mm is None and depth.scale is None
    lo, hi = depth.range_mm
    assert lo <= 0.0 <= hi  # the needle lies in the plane
    out = depth.as_dict()
    assert "stripe" in out["reason"] and out["bound_mm"] == pytest.approx(max(-lo, hi))
    (line,) = depth.warnings(15.0)
    assert "unknown" in line and "stripe" in line and "+-" not in line


def test_a_matte_needle_with_a_highlight_has_no_stripe():
    # the renderer's default look: edges darker than the axis, a narrow highlight off-centre
    from rcmcal.vision.needle_rims import STRIPE_FRACTION

    s = 4
    h, w, yc = 300, 800, 150.3
    y, x = np.mgrid[0 : h * s, 0 : w * s].astype(np.float32) / s + 0.5 / s - 0.5
    u = (y - yc) / 10.0
    inside = (np.abs(u) < 1) & (x > 100) & (x < 600)
    level = 0.12 * (0.55 + 0.45 * np.sqrt(np.clip(1 - u * u, 0, 1)))
    level = level + 0.3 * np.exp(-0.5 * ((u + 0.3) / 0.15) ** 2)
    img = np.where(inside, 240.0 * level / 0.82, 240.0).astype(np.float32)
    img[(x >= 600) & (x < 700) & (np.abs(y - yc) < 35)] = 60.0
    img = cv2.GaussianBlur(cv2.resize(img, (w, h), interpolation=cv2.INTER_AREA), (0, 0), 1.2)
    frame = np.clip(np.round(img), 0, 255).astype(np.uint8)
    obs = _observe(frame)
    assert obs.ok, obs.reason
    assert 0.0 <= obs.stripe_frac < STRIPE_FRACTION
    assert not is_specular(obs.rim_px, obs.blur_px, obs.stripe_frac)


@pytest.mark.slow
@pytest.mark.parametrize("px_mm", [0.032, 0.064])
def test_every_look_of_the_renderer_gets_a_measured_depth(px_mm):
    """A matte needle always gets a measured depth: every look of the project's renderer
    (its highlight looks included), +-2 mm off the board plane and in it."""
    from rcmcal.geometry.plane import Plane
    from rcmcal.sim.looks import LOOKS
    from rcmcal.sim.maneuver import stage_maneuver
    from rcmcal.sim.render import NeedleRenderer
    from rcmcal.vision.camera import plane_camera
    from rcmcal.vision.evaluate import plane_map_for
    from rcmcal.vision.needle_depth import needle_depth

    board = Plane(np.zeros(3), np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]))
    m = stage_maneuver(needle_angle=np.pi, lateral_offset=0.8e-3, frames=2)
    mid = tuple(np.mean(m.shoulders + 0.5 * m.needle_length * m.directions, axis=0))
    scale = px_mm / 0.016
    cam = plane_camera(board, px_mm * 1e-3, int(4024 / scale), int(3036 / scale), 0.150, mid)
    model = CameraModel.from_camera(cam)
    plane_map = plane_map_for(None, model, None)
    for name, look in LOOKS.items():
        for depth_mm in (-2.0, 0.0, 2.0):
            plane = Plane(np.array([0.0, 0.0, depth_mm * 1e-3]), board.e1, board.e2)
            renderer = NeedleRenderer(cam, plane, look, seed=3, solids=True)
            frames = [
                renderer.render(s, d, m.needle_length) for s, d in zip(m.shoulders, m.directions)
            ]
            obs = [_observe_with(f, model) for f in frames]
            assert all(o.ok for o in obs), (name, depth_mm)
            depth = needle_depth(obs, plane_map, 2e3 * look.needle_radius_m)
            assert depth.status == "measured", (name, depth_mm, depth)


def _observe_with(frame: np.ndarray, model: CameraModel):
    from rcmcal.plugin.manager import default_registry

    seg = default_registry().segmenter("opencv").factory()
    return observe_frame(frame, seg.segment(frame), model)
