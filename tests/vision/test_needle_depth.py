"""The needle's depth from its apparent diameter, through the pinhole renderer at the paper's
full resolution (4024 x 3036 px, 0.016 mm/px at Z = 150 mm): +-2 mm off the board plane and
in it."""

from __future__ import annotations

import numpy as np
import pytest

from rcmcal.geometry.plane import Plane
from rcmcal.sim.maneuver import stage_maneuver
from rcmcal.sim.render import LOOKS, NeedleRenderer
from rcmcal.vision.camera import plane_camera
from rcmcal.vision.camera_model import CameraModel
from rcmcal.vision.evaluate import evaluate_frames
from rcmcal.vision.needle_depth import NeedleDepth
from rcmcal_builtin.opencv_segmenter import OpenCVSegmenter

W, H, PX, Z = 4024, 3036, 0.016e-3, 0.150
BOARD = Plane(np.zeros(3), np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]))


@pytest.fixture(scope="module")
def rig() -> tuple:
    m = stage_maneuver(needle_angle=np.pi, lateral_offset=0.8e-3, frames=6)
    mid = np.mean(m.shoulders + 0.5 * m.needle_length * m.directions, axis=0)
    return m, plane_camera(BOARD, PX, W, H, Z, tuple(mid))


@pytest.mark.parametrize("depth_mm", [2.0, 0.0, -2.0])
def test_depth_from_diameter_at_full_resolution(rig: tuple, depth_mm: float) -> None:
    m, cam = rig
    # the needle's plane: the board plane shifted along its normal (towards the camera: +)
    needle_plane = Plane(np.array([0.0, 0.0, depth_mm * 1e-3]), BOARD.e1, BOARD.e2)
    renderer = NeedleRenderer(cam, needle_plane, LOOKS["default"], seed=3, solids=True)
    frames = [renderer.render(s, d, m.needle_length) for s, d in zip(m.shoulders, m.directions)]
    res = evaluate_frames(
        frames,
        needle_length_mm=35.0,
        camera_model=CameraModel.from_camera(cam),
        segmenter=OpenCVSegmenter(),
        bootstrap_samples=20,
    )
    assert res["frames_used"] == len(frames)
    assert abs(res["needle_depth_mm"] - depth_mm) < 0.5
    assert 0.0 < res["needle_depth_std_mm"] < 1.0
    warned = [w for w in res["warnings"] if "off the calibrated plane" in w]
    if depth_mm == 0.0:
        assert not warned
    else:
        assert len(warned) == 1
        assert "RCM distance" in warned[0] and "other plane's camera" in warned[0]
        # lengths read 0.67 % per mm too long or short: the stated cost has the matching sign
        cost = float(warned[0].split("about ")[1].split(" mm on the RCM")[0])
        assert np.sign(cost) == -np.sign(depth_mm) and 0.1 < abs(cost) < 0.3


def test_warning_rules() -> None:
    near = NeedleDepth(0.643, 0.642, 0.643 / 0.642, 0.2, 0.6)
    assert not near.significant() and near.warnings(15.0) == []
    far = NeedleDepth(0.651, 0.642, 0.651 / 0.642, 2.1, 0.6)
    assert far.significant() and len(far.warnings(15.0)) == 1
    sure = NeedleDepth(0.647, 0.642, 0.647 / 0.642, 0.9, 0.2)  # under 1 mm, but 4.5 sigma
    assert sure.significant()
    no_distance = NeedleDepth(0.70, 0.642, 0.70 / 0.642, None)
    assert not no_distance.significant()  # 9 %: only a gross mismatch without a distance
    assert NeedleDepth(0.80, 0.642, 0.80 / 0.642, None).warnings(15.0)
