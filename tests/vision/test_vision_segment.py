"""Segmentation and per-frame observation under deliberately varied looks.

The OpenCV backend must not be tuned to the renderer: colours, brightness, blur, noise, JPEG
compression, 16-bit frames, every orientation, the tip on either side.
"""

from __future__ import annotations

import functools
import zlib

import cv2
import numpy as np
import pytest
from rcmcal_plugins.opencv_segmenter import OpenCVSegmenter

from rcmcal.geometry.plane import Plane
from rcmcal.sim.looks import LOOKS, Look
from rcmcal.sim.render import NeedleRenderer
from rcmcal.vision.camera import plane_camera, plane_to_pixels
from rcmcal.vision.observation import REASON_BORDER, REASON_NO_HUB
from rcmcal.vision.observe import observe_frame
from rcmcal.vision.robust_line import huber_line_fit
from rcmcal.vision.segment import Segmentation

PLANE = Plane(np.zeros(3), np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]))
CAMERA = plane_camera(PLANE, pixel_size_m=0.032e-3, width=2012, height=1518)
SEG = OpenCVSegmenter()


@functools.lru_cache(maxsize=32)
def _renderer(look: Look, seed: int) -> NeedleRenderer:
    return NeedleRenderer(CAMERA, PLANE, look, seed)


def _frame(look: Look, angle_deg: float, seed: int = 0, center_mm=(0.0, 0.0)):
    d = np.array([np.cos(np.deg2rad(angle_deg)), np.sin(np.deg2rad(angle_deg))])
    shoulder = np.asarray(center_mm) * 1e-3 - 0.0175 * d
    img = _renderer(look, seed).render(shoulder, d, 0.035)
    return img, shoulder, d


def _errors(obs, shoulder, d):
    s_px = plane_to_pixels(CAMERA, PLANE, shoulder[None])[0]
    d_px = np.array([d[0], -d[1]])
    rel = obs.shoulder_px - s_px
    along = rel @ d_px
    across = rel @ np.array([-d_px[1], d_px[0]])
    angle = np.arctan2(
        d_px[0] * obs.direction_px[1] - d_px[1] * obs.direction_px[0], d_px @ obs.direction_px
    )
    return along, across, np.rad2deg(angle)


def _measure(img):
    return observe_frame(img, SEG.segment(img))


HALF = {name: lk.with_(blur_sigma_px=0.5 * lk.blur_sigma_px) for name, lk in LOOKS.items()}
EXTRA = {
    "pale-hub": Look(hub_transmittance=(0.85, 0.85, 0.85), hub_edge_dark=0.9, needle_in_hub=0.6),
    "green-hub-same-grey": Look(color=True, hub_transmittance=(0.2, 0.8, 0.15), needle_in_hub=0.0),
    "low-contrast-needle": Look(needle_level=0.55, needle_highlight=0.0, background_level=0.6),
    "heavy-vignetting": Look(vignetting=0.7, gradient=0.4, gradient_angle_deg=-70.0),
    "sixteen-bit": Look(bit_depth=16, noise_std=0.004),
    "no-blur": Look(blur_sigma_px=0.0),
}


@pytest.mark.parametrize("name", sorted(HALF) + sorted(EXTRA))
@pytest.mark.parametrize("angle_deg", [183.0, 31.0, 271.0])
def test_looks_and_orientations(name, angle_deg):
    look = HALF.get(name) or EXTRA[name]
    img, shoulder, d = _frame(look, angle_deg, seed=zlib.crc32(name.encode()) % 1000)
    obs = _measure(img)
    assert obs.ok, obs.reason
    along, across, angle = _errors(obs, shoulder, d)
    # at 0.032 mm/px: 0.4 px = 13 um along (a pale hub is the hardest), 0.1 px across
    assert abs(along) < 0.4, along
    assert abs(across) < 0.1, across
    assert abs(angle) < 0.01, angle
    assert obs.direction_px @ np.array([d[0], -d[1]]) > 0.99  # hub -> tip, the tip side found


@pytest.mark.parametrize("quality", [95, 70])
def test_jpeg_compression(quality):
    img, shoulder, d = _frame(HALF["color-orange-hub"], 12.0, seed=5)
    ok, buf = cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, quality])
    jpg = cv2.imdecode(buf, cv2.IMREAD_UNCHANGED)
    obs = _measure(jpg)
    assert obs.ok, obs.reason
    along, across, angle = _errors(obs, shoulder, d)
    assert abs(along) < 0.4 and abs(across) < 0.15 and abs(angle) < 0.02


def test_inverted_colour_order_and_gray_input():
    """RGB instead of BGR, and a grey conversion of a colour frame, measure the same."""
    img, shoulder, d = _frame(HALF["color-blue-hub"], 200.0, seed=8)
    for variant in (img[:, :, ::-1].copy(), cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)):
        obs = _measure(variant)
        assert obs.ok, obs.reason
        along, across, _ = _errors(obs, shoulder, d)
        assert abs(along) < 0.3 and abs(across) < 0.1


def test_masks_separate_needle_and_hub():
    img, shoulder, d = _frame(HALF["default"], 180.0)
    seg = SEG.segment(img)
    assert seg.reason is None
    needle = seg.to_image(np.argwhere(seg.needle_mask))
    hub = seg.to_image(np.argwhere(seg.shoulder_mask))
    s_px = plane_to_pixels(CAMERA, PLANE, shoulder[None])[0]
    d_px = np.array([d[0], -d[1]])
    # needle pixels lie on the tip side of the shoulder, hub pixels behind it
    assert np.percentile((needle - s_px) @ d_px, 1) > -3
    assert np.percentile((hub - s_px) @ d_px, 99) < 3


def test_blank_frame_rejected():
    black = np.zeros((1518, 2012), np.uint8)
    obs = _measure(black)
    assert not obs.ok and "blank" in obs.reason


def test_empty_backlight_rejected():
    img = _renderer(HALF["default"], 0)._bg_frame[:, :, 0].copy()
    obs = _measure(img)
    assert not obs.ok and "no needle" in obs.reason


def test_needle_cut_by_border_rejected():
    # tip beyond the right border
    img, _, _ = _frame(HALF["default"], 0.0, center_mm=(20.0, 0.0))
    obs = _measure(img)
    assert not obs.ok and obs.reason == REASON_BORDER


def test_no_hub_rejected():
    look = HALF["default"].with_(
        hub_transmittance=(1.0, 1.0, 1.0), hub_edge_dark=0.0, needle_in_hub=0.0
    )
    img, _, _ = _frame(look, 180.0)
    obs = _measure(img)
    assert not obs.ok and obs.reason == REASON_NO_HUB


def test_segmenter_rejection_passes_through():
    obs = observe_frame(np.zeros((20, 20), np.uint8), Segmentation.rejected("blank frame"))
    assert not obs.ok and obs.reason == "blank frame"


def test_huber_line_fit_is_orthogonal_and_robust():
    rng = np.random.default_rng(0)
    t = np.linspace(-100, 100, 400)
    for angle in (0.0, np.pi / 2, 1.0):  # horizontal, vertical (y-on-x fails), oblique
        d = np.array([np.cos(angle), np.sin(angle)])
        n = np.array([-d[1], d[0]])
        pts = t[:, None] * d + rng.normal(0, 0.05, (400, 1)) * n + np.array([3.0, -2.0])
        pts[::20] += 25 * n  # 5 % gross outliers
        c, e, rms, _ = huber_line_fit(pts)
        assert abs(e @ n) < 1e-3
        assert abs((c - np.array([3.0, -2.0])) @ n) < 0.02
        assert rms < 0.08


def test_ground_truth_masks_match_segmentation():
    """The renderer's ground-truth masks (for training backends) agree with the segmenter."""
    look = HALF["color-orange-hub"]
    img, shoulder, d = _frame(look, 160.0, seed=4)
    seg = SEG.segment(img)
    needle, hub = _renderer(look, 4).masks(shoulder, d, 0.035, stride=int(seg.scale))
    assert needle.shape == seg.needle_mask.shape

    def iou(a, b):
        return (a & b).sum() / (a | b).sum()

    assert iou(needle, seg.needle_mask) > 0.6
    assert iou(hub, seg.shoulder_mask) > 0.8
