"""The needle's depth from its apparent diameter, through the pinhole renderer at the paper's
full resolution (4024 x 3036 px, 0.016 mm/px at Z = 150 mm): +-2 mm off the board plane and
in it."""

from __future__ import annotations

import numpy as np
import pytest
from rcmcal_plugins.opencv_segmenter import OpenCVSegmenter

from rcmcal.geometry.plane import Plane
from rcmcal.sim.looks import LOOKS
from rcmcal.sim.maneuver import stage_maneuver
from rcmcal.sim.render import NeedleRenderer
from rcmcal.vision.camera import plane_camera
from rcmcal.vision.camera_model import CameraModel
from rcmcal.vision.evaluate import evaluate_frames
from rcmcal.vision.needle_depth import NeedleDepth

W, H, PX, Z = 4024, 3036, 0.016e-3, 0.150
BOARD = Plane(np.zeros(3), np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]))


@pytest.fixture(scope="module")
def maneuver() -> tuple:
    m = stage_maneuver(needle_angle=np.pi, lateral_offset=0.8e-3, frames=6)
    return m, tuple(np.mean(m.shoulders + 0.5 * m.needle_length * m.directions, axis=0))


@pytest.mark.parametrize(
    ("depth_mm", "tilt_deg"),
    [(2.0, (0.0, 0.0)), (0.0, (0.0, 0.0)), (-2.0, (0.0, 0.0)), (-2.0, (10.0, 5.0))],
)
def test_depth_from_diameter_at_full_resolution(
    maneuver: tuple, depth_mm: float, tilt_deg: tuple[float, float]
) -> None:
    m, mid = maneuver
    cam = plane_camera(BOARD, PX, W, H, Z, mid, tilt_deg)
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


def _strip(
    width: float, sigma: float, edge_level: float, shading: float, half: int = 40
) -> np.ndarray:
    """A strip across a needle (rows) and along it (400 columns, its centre drifting by one
    row as on a tilted needle): transmission ``edge_level + shading * sqrt(1 - x^2)`` inside
    (x: -1..1 across), Gaussian blur ``sigma`` px, integrated over each pixel."""
    step = 0.05
    fine = np.arange(-0.5, 2 * half + 0.5, step) + 0.5 * step  # sub-samples of the rows
    reach = int(6 * sigma / step)
    kern = np.exp(-0.5 * (np.arange(-reach, reach + 1) * step / sigma) ** 2)
    kern /= kern.sum()
    cols = []
    for centre in half + 0.3 + np.linspace(0.0, 1.0, 400):
        x = (fine - centre) / (0.5 * width)
        inside = np.abs(x) < 1
        t = edge_level + shading * np.sqrt(np.clip(1 - x * x, 0, 1))
        f = 1.0 + np.convolve(np.where(inside, t - 1.0, 0.0), kern, mode="same")
        cols.append(f.reshape(2 * half + 1, -1).mean(axis=1))
    return (200.0 * np.array(cols).T).astype(np.float32)


def _widths(strip: np.ndarray) -> tuple[float, float]:
    """(half-level width, steepest-point width) of a strip across the needle, px."""
    from rcmcal.vision.needle_strips import edge_centers as _edge_centers
    from rcmcal.vision.needle_strips import silhouette_width

    c, w, ok, blur = _edge_centers(strip, 40, 10.0)
    return float(np.median(w[ok])), silhouette_width(strip, 40 + c - 0.5 * w, w, ok, blur)


@pytest.mark.parametrize("sigma", [0.5, 1.2, 3.0])
@pytest.mark.parametrize("edge_level", [0.07, 1.6])  # a dark needle and a bright one
def test_silhouette_width_of_a_blurred_silhouette(sigma: float, edge_level: float) -> None:
    _, steepest = _widths(_strip(20.3, sigma, edge_level, 0.0))
    assert abs(steepest - 20.3) < 0.05


@pytest.mark.parametrize("sigma", [1.2, 3.0])  # sharper, both read within 0.1 px
def test_silhouette_width_of_shaded_metal(sigma: float) -> None:
    # shaded like the renderer's default needle (brighter inwards): the half-level edges move
    # out with the core level, the steepest points much less
    half_level, steepest = _widths(_strip(20.3, sigma, 0.066, 0.054))
    assert abs(steepest - 20.3) < 0.12
    assert abs(steepest - 20.3) < 0.6 * abs(half_level - 20.3)
