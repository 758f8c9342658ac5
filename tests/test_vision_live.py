"""The live path: the needle's window tracked from frame to frame (rcmcal.vision.live)."""

from __future__ import annotations

import numpy as np
import pytest

from rcmcal.vision.evaluate import evaluate_frames, segment_and_observe
from rcmcal.vision.live import LiveTracker
from rcmcal.vision.maneuver import render_plane_maneuver, stage_maneuver
from rcmcal.vision.render import LOOKS
from rcmcal.vision.segment import get_segmenter

PX_MM = 0.064  # quarter resolution keeps these tests fast
W, H = 1006, 759
# the tracked masks come from a background fitted in the window, not on the whole sensor: a
# boundary mask pixel may differ, which moves the strips and the result by noise-level amounts
SHOULDER_TOL_PX = 0.05
DIRECTION_TOL = 1e-4


def _render(center=None, frames=30, offset=0.8e-3):  # noqa: ANN001, ANN202
    m = stage_maneuver(needle_angle=np.pi, lateral_offset=offset, frames=frames)
    look = LOOKS["default"].with_(blur_sigma_px=0.4)
    fr, _, _ = render_plane_maneuver(m, PX_MM * 1e-3, W, H, look=look, seed=3, center=center)
    return fr


@pytest.fixture(scope="module")
def frames():
    return _render()


@pytest.fixture(scope="module")
def segmenter():
    return get_segmenter("opencv")


def _same(a, b, tol=SHOULDER_TOL_PX) -> None:  # noqa: ANN001
    assert a.ok and b.ok, (a.reason, b.reason)
    assert np.abs(a.shoulder_px - b.shoulder_px).max() < tol
    assert np.abs(a.direction_px - b.direction_px).max() < DIRECTION_TOL
    assert np.abs(a.tip_px - b.tip_px).max() < 2.0


def test_tracked_matches_full_frame(frames, segmenter):
    full = [segment_and_observe(f, segmenter) for f in frames]
    tracker = LiveTracker(segmenter)
    tracked = [tracker.observe(f) for f in frames]
    assert tracker.stats.full == 1 and tracker.stats.tracked == len(frames) - 1
    assert tracker.stats.fallbacks == 0
    # the first frame has nothing to track: the full-frame path, identical
    np.testing.assert_array_equal(tracked[0].shoulder_px, full[0].shoulder_px)
    for a, b in zip(full, tracked):
        _same(a, b)


def test_tracked_rcm_matches(frames):
    kw = {"pixel_size_mm": PX_MM, "needle_length_mm": 35.0, "bootstrap_samples": 20}
    a = evaluate_frames(frames, **kw)
    b = evaluate_frames(frames, track=True, **kw)
    assert b["frames_used"] == a["frames_used"] == len(frames)
    assert abs(a["rcm_to_tip_mm"] - b["rcm_to_tip_mm"]) < 5e-3
    assert abs(a["deviation_deg"] - b["deviation_deg"]) < 5e-3


def test_blank_frame_falls_back(frames, segmenter):
    seq = list(frames[:4]) + [np.zeros_like(frames[0])] + list(frames[4:8])
    tracker = LiveTracker(segmenter)
    obs = [tracker.observe(f) for f in seq]
    blank = segment_and_observe(seq[4], segmenter)
    assert not obs[4].ok and obs[4].reason == blank.reason
    # after the blank frame the needle is searched on the whole frame again, then tracked
    assert tracker.stats.full == 3  # first frame, the blank's redo, the frame after it
    assert tracker.stats.fallbacks == 1
    np.testing.assert_array_equal(
        obs[5].shoulder_px, segment_and_observe(seq[5], segmenter).shoulder_px
    )
    for f, o in zip(seq[6:], obs[6:]):
        _same(segment_and_observe(f, segmenter), o)


def test_jump_falls_back(frames, segmenter):
    jumped = _render(center=(-0.0175 + 0.010, 0.008), frames=30)
    seq = list(frames[:3]) + [jumped[3]] + [jumped[4]]
    tracker = LiveTracker(segmenter)
    obs = [tracker.observe(f) for f in seq]
    assert tracker.stats.fallbacks == 1
    ref = segment_and_observe(seq[3], segmenter)
    assert ref.ok
    np.testing.assert_array_equal(obs[3].shoulder_px, ref.shoulder_px)  # redone on the frame
    _same(segment_and_observe(seq[4], segmenter), obs[4])  # and tracked from there


def test_first_frame_and_reset(frames, segmenter):
    tracker = LiveTracker(segmenter)
    o = tracker.observe(frames[0])
    np.testing.assert_array_equal(
        o.shoulder_px, segment_and_observe(frames[0], segmenter).shoulder_px
    )
    assert tracker.stats.full == 1 and tracker.stats.tracked == 0
    tracker.reset()
    tracker.observe(frames[1])
    assert tracker.stats.full == 2


def test_colour_frames_tracked(segmenter):
    m = stage_maneuver(needle_angle=np.pi, lateral_offset=0.5e-3, frames=8)
    fr, _, _ = render_plane_maneuver(m, PX_MM * 1e-3, W, H, look=LOOKS["color-orange-hub"], seed=4)
    tracker = LiveTracker(segmenter)
    for f in fr:
        _same(segment_and_observe(f, segmenter), tracker.observe(f))
    assert tracker.stats.tracked == len(fr) - 1


def test_other_segmenters_use_the_full_frame(frames, segmenter):
    class Wrapped:  # a segmenter without a stride: never tracked
        def segment(self, image):  # noqa: ANN001, ANN202
            return segmenter.segment(image)

    tracker = LiveTracker(Wrapped())
    for f in frames[:3]:
        o = tracker.observe(f)
        np.testing.assert_array_equal(o.shoulder_px, segment_and_observe(f, segmenter).shoulder_px)
    assert tracker.stats.full == 3 and tracker.stats.tracked == 0
