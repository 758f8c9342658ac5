"""One small physically based render (Mitsuba 3, scalar_rgb) runs in every test run: the
renderer's cameras agree with the measurement's (OpenCV's pinhole, the window's intrinsics),
both cameras see the needle, and polished metal looks like polished metal."""

from __future__ import annotations

import importlib.util
import os
import time

import numpy as np
import pytest

from rcmcal.sim.pbr.rig import RigScene

if importlib.util.find_spec("mitsuba") is None:
    if os.environ.get("RCMCAL_CI"):  # CI installs the pbr extra: there it must not skip
        raise ImportError("mitsuba is missing: pip install -e '.[pbr]'")
    pytest.skip("the pbr extra (mitsuba) is not installed", allow_module_level=True)

#: A tiny rig: a 6 mm needle at 0.064 mm/px, small windows.
RIG = RigScene(
    pixel_size_mm=0.064,
    needle_length_mm=6.0,
    rcm_to_tip_mm=3.5,
    hub_length_mm=2.0,
    frames=3,
    depth_mm=1.0,
    margin_px=40,
)


@pytest.fixture(scope="module")
def frames() -> dict:
    from rcmcal.sim.pbr.mitsuba_render import expose, render_linear

    out = {}
    for name in "AB":
        t0 = time.perf_counter()
        linear = render_linear(RIG, name, 1, spp=4)
        out[name] = (linear, expose(linear, 7), time.perf_counter() - t0)
    return out


@pytest.mark.parametrize("name", ["A", "B"])
def test_the_render_puts_the_needle_where_the_camera_model_projects_it(frames, name):
    from rcmcal.plugin.manager import default_registry
    from rcmcal.vision.observe import observe_frame

    linear, image, seconds = frames[name]
    cam = RIG.camera(name)
    assert image.shape == (cam.height, cam.width) and seconds < 30
    seg = default_registry().segmenter("opencv").factory()
    obs = observe_frame(image, seg.segment(image), RIG.camera_model(name))
    assert obs.ok, obs.reason
    s, d = RIG.needle(1)
    truth = cam.project(np.stack([s, s + 3e-3 * d]), distort=False)
    along = (truth[1] - truth[0]) / np.linalg.norm(truth[1] - truth[0])
    across = np.array([-along[1], along[0]])
    # the centre line within 0.1 px across, the direction within 0.1 deg (a half-pixel shift
    # or a mirrored axis in the sensor's conventions would be pixels off)
    assert abs((obs.axis_px - truth[0]) @ across) < 0.1
    assert np.degrees(np.arccos(min(1.0, abs(obs.direction_px @ along)))) < 0.1
    assert obs.direction_px @ along > 0  # hub -> tip, not reversed
    # the diameter: 0.642 mm / 0.064 mm/px, magnified by the 1 mm depth in camera A
    assert obs.diameter_px == pytest.approx(0.642 / 0.064, abs=0.5)


def test_backlight_and_polished_metal(frames):
    linear, image, _ = frames["A"]
    assert np.median(linear) == pytest.approx(1.0, abs=1e-6)  # the backlight, exactly
    cam = RIG.camera("A")
    s, d = RIG.needle(1)
    mid = cam.project((s + 3e-3 * d)[None, :], distort=False)[0]
    u = int(round(mid[0]))
    column = linear[:, u]
    core = column[int(round(mid[1]))]
    # chrome mirrors the room (0.7 of the backlight) at about 0.6: a dark core, not black
    assert 0.3 < core < 0.6
    # ... and the other camera's backlight: part of the needle reads far brighter than its core
    inside = column[int(mid[1]) - 3 : int(mid[1]) + 4]
    assert inside.max() > core + 0.1
