"""The live path: the needle's window followed from frame to frame (rcmcal.vision.live)."""

from __future__ import annotations

import numpy as np
import pytest
from rcmcal_plugins.opencv_segmenter import OpenCVSegmenter

from rcmcal.sim.looks import LOOKS
from rcmcal.sim.maneuver import render_plane_maneuver, stage_maneuver
from rcmcal.vision.evaluate import evaluate_frames
from rcmcal.vision.live import NeedleFollower, segment_and_observe

#: What ``--segmenter opencv`` resolves to.
SEGMENTER = OpenCVSegmenter()

PX_MM = 0.064  # quarter resolution keeps these tests fast
W, H = 1006, 759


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
    return SEGMENTER


def _same(a, b) -> None:  # noqa: ANN001
    """The followed observation is the full-frame one, to the last bit."""
    assert a.ok and b.ok, (a.reason, b.reason)
    np.testing.assert_array_equal(a.shoulder_px, b.shoulder_px)
    np.testing.assert_array_equal(a.direction_px, b.direction_px)
    np.testing.assert_array_equal(a.tip_px, b.tip_px)
    assert a.points == b.points and a.face_points == b.face_points


def test_followed_matches_full_frame(frames, segmenter):
    full = [segment_and_observe(f, segmenter) for f in frames]
    follower = NeedleFollower(segmenter)
    followed = [follower.observe(f) for f in frames]
    assert follower.stats.full == 1 and follower.stats.followed == len(frames) - 1
    assert follower.stats.fallbacks == 0
    # the first frame has nothing to follow: the full-frame path, identical
    np.testing.assert_array_equal(followed[0].shoulder_px, full[0].shoulder_px)
    for a, b in zip(full, followed):
        _same(a, b)


def test_followed_rcm_matches(frames):
    kw = {"pixel_size_mm": PX_MM, "needle_length_mm": 35.0, "bootstrap_samples": 20}
    a = evaluate_frames(frames, follow=False, **kw, segmenter=SEGMENTER)
    b = evaluate_frames(frames, **kw, segmenter=SEGMENTER)  # followed: the default
    assert b["frames_used"] == a["frames_used"] == len(frames)
    assert a["rcm_to_tip_mm"] == b["rcm_to_tip_mm"]
    assert a["deviation_deg"] == b["deviation_deg"]


def test_noise_set_threshold_still_exact(segmenter, look="dim-noisy"):
    """Where the noise, not the contrast floor, sets the threshold, each window takes the
    frame's own noise estimate: the masks, and so the observations, stay the full frame's."""
    m = stage_maneuver(needle_angle=np.pi, lateral_offset=0.8e-3, frames=12)
    fr, _, _ = render_plane_maneuver(m, PX_MM * 1e-3, W, H, look=LOOKS[look], seed=3)
    follower = NeedleFollower(segmenter)
    measured = 0
    for f in fr:
        full, followed = segment_and_observe(f, segmenter), follower.observe(f)
        if full.ok:
            _same(full, followed)
            measured += 1
        else:  # a frame this noisy can be rejected: then by both paths, for the same reason
            assert not followed.ok and followed.reason == full.reason
    assert measured >= len(fr) // 2 and follower.stats.followed >= measured - 1


def test_window_threshold_reused_only_below_the_floor(frames, segmenter):
    from rcmcal_plugins.opencv_segmenter import MIN_CONTRAST

    info = segmenter.segment(frames[0]).info
    assert info["threshold"] == MIN_CONTRAST and info["window_threshold"] == MIN_CONTRAST
    m = stage_maneuver(needle_angle=np.pi, lateral_offset=0.8e-3, frames=2)
    noisy, _, _ = render_plane_maneuver(m, PX_MM * 1e-3, W, H, look=LOOKS["dim-noisy"], seed=3)
    info = segmenter.segment(noisy[0]).info
    assert info["threshold"] > MIN_CONTRAST and info["window_threshold"] is None


def test_blank_frame_falls_back(frames, segmenter):
    seq = list(frames[:4]) + [np.zeros_like(frames[0])] + list(frames[4:8])
    follower = NeedleFollower(segmenter)
    obs = [follower.observe(f) for f in seq]
    blank = segment_and_observe(seq[4], segmenter)
    assert not obs[4].ok and obs[4].reason == blank.reason
    # after the blank frame the needle is searched on the whole frame again, then followed
    assert follower.stats.full == 3  # first frame, the blank's redo, the frame after it
    assert follower.stats.fallbacks == 1
    np.testing.assert_array_equal(
        obs[5].shoulder_px, segment_and_observe(seq[5], segmenter).shoulder_px
    )
    for f, o in zip(seq[6:], obs[6:]):
        _same(segment_and_observe(f, segmenter), o)


def test_jump_falls_back(frames, segmenter):
    jumped = _render(center=(-0.0175 + 0.010, 0.008), frames=30)
    seq = list(frames[:3]) + [jumped[3]] + [jumped[4]]
    follower = NeedleFollower(segmenter)
    obs = [follower.observe(f) for f in seq]
    assert follower.stats.fallbacks == 1
    ref = segment_and_observe(seq[3], segmenter)
    assert ref.ok
    np.testing.assert_array_equal(obs[3].shoulder_px, ref.shoulder_px)  # redone on the frame
    _same(segment_and_observe(seq[4], segmenter), obs[4])  # and followed from there


def test_first_frame_and_reset(frames, segmenter):
    follower = NeedleFollower(segmenter)
    o = follower.observe(frames[0])
    np.testing.assert_array_equal(
        o.shoulder_px, segment_and_observe(frames[0], segmenter).shoulder_px
    )
    assert follower.stats.full == 1 and follower.stats.followed == 0
    follower.reset()
    follower.observe(frames[1])
    assert follower.stats.full == 2


def test_colour_frames_followed(segmenter):
    m = stage_maneuver(needle_angle=np.pi, lateral_offset=0.5e-3, frames=8)
    fr, _, _ = render_plane_maneuver(m, PX_MM * 1e-3, W, H, look=LOOKS["color-orange-hub"], seed=4)
    follower = NeedleFollower(segmenter)
    for f in fr:
        _same(segment_and_observe(f, segmenter), follower.observe(f))
    assert follower.stats.followed == len(fr) - 1


def test_other_segmenters_use_the_full_frame(frames, segmenter):
    class Wrapped:  # a segmenter without a stride: never followed
        def segment(self, image):  # noqa: ANN001, ANN202
            return segmenter.segment(image)

    follower = NeedleFollower(Wrapped())
    for f in frames[:3]:
        o = follower.observe(f)
        np.testing.assert_array_equal(o.shoulder_px, segment_and_observe(f, segmenter).shoulder_px)
    assert follower.stats.full == 3 and follower.stats.followed == 0


class _Replay:
    """A frame session that replays one maneuver's frames (rendered once by the simulator)."""

    def __init__(self, session, plane, maneuver):  # noqa: ANN001
        camera = session.cameras[plane]
        camera.start()
        session.robot.execute(maneuver.joint_names, maneuver.times_s, maneuver.q)
        camera.stop()
        self.grabbed = list(camera.frames())
        self.pixel_size_mm, self.camera_model = camera.pixel_size_mm, None
        self.robot = self
        self.cameras = {plane: self}

    def execute(self, joint_names, times_s, q) -> None:  # noqa: ANN001
        pass

    def start(self) -> None:
        pass

    def frames(self):  # noqa: ANN201
        return iter(self.grabbed)

    def stop(self) -> None:
        pass

    def abort(self) -> None:
        pass


@pytest.mark.slow
def test_frame_measurement_follows_by_default_same_rcm(eye5dof, monkeypatch):
    """The calibration loop's frame measurement follows the needle by default; the RCM it
    measures on a rendered maneuver is the full-frame one, exactly."""
    import math

    from rcmcal.drivers.rig_session import RigMeasurement
    from rcmcal.sim.scene import CameraSettings
    from rcmcal.sim.world import SimulatedSession, parse_perturbation
    from rcmcal.vision import live

    session = SimulatedSession(
        eye5dof,
        parse_perturbation(eye5dof, "d5=2.65,o2=-1.8"),
        CameraSettings(width=1600, height=1200, pixel_size_mm=0.04),
    )
    spec = eye5dof.plane_specs[0]
    plane = spec.name
    maneuver = eye5dof.controller().maneuver(
        plane, spec.normal, amplitude_rad=math.radians(6.0), repetitions=1, samples_per_cycle=24
    )
    replay = _Replay(session, plane, maneuver)
    stats = []
    real = live.NeedleFollower.__init__

    def spy(self, *args, **kwargs):  # noqa: ANN001, ANN002, ANN003, ANN202
        real(self, *args, **kwargs)
        stats.append(self.stats)

    monkeypatch.setattr(live.NeedleFollower, "__init__", spy)
    length = eye5dof.needle_length_m * 1e3
    followed = RigMeasurement.of_session(replay, length, SEGMENTER).measure(plane, maneuver)
    unfollowed = RigMeasurement.of_session(replay, length, SEGMENTER, follow=False)
    full = unfollowed.measure(plane, maneuver)
    # one follower per lane (a lane per core by default), each following all but its first frame
    assert len(stats) >= 1
    assert sum(s.followed for s in stats) == len(replay.grabbed) - len(stats)
    assert full.details["frames_used"] == followed.details["frames_used"] == len(replay.grabbed)
    assert followed.rcm_to_tip_mm == full.rcm_to_tip_mm
    assert followed.deviation_deg == full.deviation_deg
    assert followed.details["observations"] == full.details["observations"]


def test_reused_threshold_is_rechecked(frames, segmenter, monkeypatch):
    from rcmcal.vision import live

    monkeypatch.setattr(live, "NOISE_RECHECK_FRAMES", 3)
    passed = []

    class Recording:
        def segment(self, image):  # noqa: ANN001, ANN202
            return segmenter.segment(image)

        def segment_window(self, image, rows, cols, threshold):  # noqa: ANN001, ANN202
            passed.append(threshold)
            return segmenter.segment_window(image, rows, cols, threshold)

    follower = NeedleFollower(Recording())
    for f in frames[:9]:
        _same(segment_and_observe(f, segmenter), follower.observe(f))
    # three reuses of the contrast floor, then the frame's own noise estimate, and again
    assert [t is None for t in passed] == [False, False, False, True] * 2
