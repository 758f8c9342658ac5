"""``evaluate`` on JPEG folders: the followed path (the default) is the per-frame one, exactly;
corrupt JPEGs are one line and exit 2."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from rcmcal_plugins.opencv_segmenter import OpenCVSegmenter

from rcmcal.sim.looks import LOOKS
from rcmcal.sim.maneuver import render_plane_maneuver, stage_maneuver
from rcmcal.vision.evaluate import evaluate_folder

#: What ``--segmenter opencv`` resolves to.
SEGMENTER = OpenCVSegmenter()

PX_MM = 0.064  # quarter resolution keeps these tests fast
W, H = 1006, 759
KW = {"pixel_size_mm": PX_MM, "needle_length_mm": 35.0, "bootstrap_samples": 20}


@pytest.fixture(scope="module")
def jpeg_dir(tmp_path_factory):
    m = stage_maneuver(needle_angle=np.pi, lateral_offset=0.8e-3, frames=16)
    look = LOOKS["color-orange-hub"]
    frames, _, _ = render_plane_maneuver(m, PX_MM * 1e-3, W, H, look=look, seed=5)
    d = tmp_path_factory.mktemp("jpeg")
    for i, f in enumerate(frames):
        assert cv2.imwrite(str(d / f"frame_{i:04d}.jpg"), f, [cv2.IMWRITE_JPEG_QUALITY, 90])
    return d


@pytest.mark.slow
@pytest.mark.parametrize("workers", [1, 2])
def test_followed_folder_is_the_per_frame_result(jpeg_dir, workers):
    full = evaluate_folder(jpeg_dir, follow=False, workers=workers, **KW, segmenter=SEGMENTER)
    followed = evaluate_folder(jpeg_dir, workers=workers, **KW, segmenter=SEGMENTER)
    assert followed["frames_used"] == full["frames_used"] == 16
    for key in ("rcm_to_tip_mm", "deviation_deg", "rcm_px", "line_residual_rms_mm"):
        assert followed[key] == full[key], key


def test_unreadable_frame_in_the_middle(jpeg_dir, tmp_path):
    d = tmp_path / "some-bad"
    d.mkdir()
    for p in sorted(jpeg_dir.iterdir()):
        (d / p.name).write_bytes(p.read_bytes())
    (d / "frame_0005.jpg").write_bytes(b"\xff\xd8\xff\xe0 not a JPEG after all" * 4)
    full = evaluate_folder(d, follow=False, **KW, segmenter=SEGMENTER)
    followed = evaluate_folder(d, **KW, segmenter=SEGMENTER)
    assert (
        followed["frames_rejected"] == full["frames_rejected"] == {"unreadable or corrupt image": 1}
    )
    assert followed["rcm_to_tip_mm"] == full["rcm_to_tip_mm"]


def test_corrupt_jpegs_exit_2(tmp_path, cli):
    d = tmp_path / "corrupt"
    d.mkdir()
    for i in range(3):  # a JPEG start-of-image marker, then garbage
        (d / f"frame_{i:04d}.jpg").write_bytes(b"\xff\xd8\xff\xdb" + bytes(range(256)) * 8)
    r = cli("evaluate", d, "--pixel-size-mm", "0.016", "--needle-length-mm", "35")
    assert r.code == 2
    assert len(r.err_lines) == 1 and "could be decoded" in r.err_lines[0]
    assert "Traceback" not in r.err
