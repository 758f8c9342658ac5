"""Decode what the segmenter needs, and every core: ``--workers N`` gives one worker's result,
in the same order (rcmcal.vision.frames, rcmcal.vision.parallel)."""

from __future__ import annotations

import threading

import cv2
import numpy as np
import pytest
from rcmcal_plugins.opencv_segmenter import OpenCVSegmenter

from rcmcal.sim.looks import LOOKS
from rcmcal.sim.maneuver import render_plane_maneuver, stage_maneuver
from rcmcal.vision import frames as frames_module
from rcmcal.vision.evaluate import evaluate_folder, evaluate_frames
from rcmcal.vision.frames import VisionInputError, as_needed, image_need, read_frame
from rcmcal.vision.parallel import _runs, resolve_workers

SEGMENTER = OpenCVSegmenter()
PX_MM = 0.128  # an eighth of the paper's resolution: fast
W, H = 503, 380
KW = {"pixel_size_mm": PX_MM, "needle_length_mm": 35.0, "bootstrap_samples": 20}
KEYS = ("rcm_to_tip_mm", "deviation_deg", "rcm_px", "line_residual_rms_mm", "frames_used")


@pytest.fixture(scope="module")
def maneuver():
    m = stage_maneuver(needle_angle=np.pi, lateral_offset=0.8e-3, frames=14)
    frames, _, _ = render_plane_maneuver(
        m, PX_MM * 1e-3, W, H, look=LOOKS["color-orange-hub"], seed=4
    )
    return frames


@pytest.fixture(scope="module")
def jpeg_dir(tmp_path_factory, maneuver):
    d = tmp_path_factory.mktemp("colour-jpeg")
    for i, f in enumerate(maneuver):
        assert cv2.imwrite(str(d / f"frame_{i:04d}.jpg"), f, [cv2.IMWRITE_JPEG_QUALITY, 92])
    return d


def test_grey_need_decodes_luma_only(jpeg_dir):
    path = sorted(jpeg_dir.iterdir())[0]
    grey = read_frame(path, "grey")
    stored = read_frame(path)
    assert stored.ndim == 3 and grey.ndim == 2 and grey.dtype == np.uint8
    np.testing.assert_array_equal(grey, cv2.imread(str(path), cv2.IMREAD_GRAYSCALE))
    assert image_need(SEGMENTER) == "grey"

    class Bare:  # declares no image_need: the contract's default
        def segment(self, image): ...

    assert image_need(Bare()) == "stored"


def test_sixteen_bit_grey_keeps_its_depth(tmp_path):
    img = (np.arange(64 * 48 * 3, dtype=np.uint32).reshape(48, 64, 3) * 7 % 65535).astype(np.uint16)
    assert cv2.imwrite(str(tmp_path / "a.png"), img)
    grey = read_frame(tmp_path / "a.png", "grey")
    assert grey.dtype == np.uint16 and grey.ndim == 2
    np.testing.assert_array_equal(as_needed(img, "grey"), cv2.cvtColor(img, cv2.COLOR_BGR2GRAY))


def test_bad_need_is_one_clear_error():
    class Odd:
        image_need = "infrared"

    with pytest.raises(VisionInputError, match="image_need"):
        image_need(Odd())


def test_folder_and_memory_agree_and_workers_change_nothing(jpeg_dir):
    one = evaluate_folder(jpeg_dir, workers=1, **KW, segmenter=SEGMENTER)
    seen: list[tuple[int, int]] = []
    two = evaluate_folder(
        jpeg_dir, workers=2, **KW, segmenter=SEGMENTER, on_frame=lambda d, t: seen.append((d, t))
    )
    assert seen == [(i + 1, 14) for i in range(14)]
    for key in KEYS:
        assert one[key] == two[key], key
    decoded = [cv2.imread(str(p)) for p in sorted(jpeg_dir.iterdir())]
    mem1 = evaluate_frames(decoded, workers=1, **KW, segmenter=SEGMENTER)
    mem3 = evaluate_frames(decoded, workers=3, **KW, segmenter=SEGMENTER)
    for key in KEYS:  # colour frames in memory are measured as the files' luma
        assert mem1[key] == one[key] == mem3[key], key


def test_unpicklable_segmenter_runs_in_threads(jpeg_dir):
    class Local(OpenCVSegmenter):  # a local class cannot be pickled into a worker process
        pass

    one = evaluate_folder(jpeg_dir, workers=1, **KW, segmenter=Local())
    two = evaluate_folder(jpeg_dir, workers=2, **KW, segmenter=Local())
    for key in KEYS:
        assert one[key] == two[key], key


def test_runs_cover_every_frame_in_order():
    paths = list(range(11))
    for workers in (1, 2, 3, 8):
        runs = _runs(paths, workers)
        assert [p for run in runs for p in run] == paths
        assert len(runs) <= 2 * workers
    assert resolve_workers(0) == 1 and resolve_workers(5) == 5


def test_decodes_are_not_serialised(jpeg_dir, monkeypatch):
    """Two threads are inside the stderr guard at once (it used to be a lock)."""
    inside, both = [0], threading.Event()
    guard = threading.Lock()
    real = frames_module.quiet_stderr

    class Probe:
        def __enter__(self):
            self._cm = real()
            self._cm.__enter__()
            with guard:
                inside[0] += 1
                if inside[0] == 2:
                    both.set()
            both.wait(5)

        def __exit__(self, *exc):
            return self._cm.__exit__(*exc)

    monkeypatch.setattr(frames_module, "quiet_stderr", Probe)
    path = sorted(jpeg_dir.iterdir())[0]
    threads = [threading.Thread(target=read_frame, args=(path,)) for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(10)
    assert both.is_set()
