"""``rcmcal evaluate`` end to end, its JSON contract, and bad input (exit 2, one line)."""

from __future__ import annotations

import json
import subprocess
import sys

import cv2
import numpy as np
import pytest
from rcmcal_plugins.opencv_segmenter import OpenCVSegmenter

from rcmcal.sim.frame_files import write_frames
from rcmcal.sim.looks import LOOKS
from rcmcal.sim.maneuver import render_plane_maneuver, stage_maneuver, truth_of
from rcmcal.vision.camera import Camera
from rcmcal.vision.camera_files import save_camera
from rcmcal.vision.evaluate import VisionInputError, evaluate_folder, evaluate_frames

#: What ``--segmenter opencv`` resolves to.
SEGMENTER = OpenCVSegmenter()

PX_MM = 0.064  # quarter resolution keeps these tests fast
W, H = 1006, 759
KEYS = {
    "frames",
    "frames_used",
    "rcm_to_tip_mm",
    "deviation_deg",
    "rcm_px",
    "rcm_to_tip_std_mm",
    "deviation_std_deg",
    "warnings",
}


@pytest.fixture(scope="module")
def maneuver():
    m = stage_maneuver(needle_angle=np.pi, lateral_offset=0.8e-3, frames=20)
    frames, camera, _ = render_plane_maneuver(
        m, PX_MM * 1e-3, W, H, look=LOOKS["default"].with_(blur_sigma_px=0.4), seed=2
    )
    return m, frames, camera


@pytest.fixture()
def frames_dir(tmp_path, maneuver):
    write_frames(tmp_path / "frames", maneuver[1])
    return tmp_path / "frames"


def run_cli(cli, args):
    r = cli(*args)
    return r.code, r.out, r.err


def test_cli_json_contract(frames_dir, maneuver, cli):
    code, out, err = run_cli(
        cli,
        [
            "evaluate",
            str(frames_dir),
            "--pixel-size-mm",
            str(PX_MM),
            "--needle-length-mm",
            "35",
            "--json",
        ],
    )
    assert code == 0, err
    doc = json.loads(out)
    assert KEYS <= set(doc)
    assert doc["frames"] == doc["frames_used"] == 20
    truth = truth_of(maneuver[0])
    assert abs(doc["rcm_to_tip_mm"] - truth["rcm_to_tip_mm"]) < 0.03
    assert abs(doc["deviation_deg"] - truth["deviation_deg"]) < 0.1
    # rcm_px is the RCM in image pixels (u right, v down)
    rcm_px = maneuver[2].project(np.array([[*truth["rcm_m"], 0.0]]))[0]
    assert np.allclose(doc["rcm_px"], rcm_px, atol=1.0)
    assert doc["rcm_to_tip_std_mm"] >= 0 and doc["deviation_std_deg"] >= 0


def test_cli_human_output(frames_dir, cli):
    code, out, _ = run_cli(
        cli,
        ["evaluate", str(frames_dir), "--pixel-size-mm", str(PX_MM), "--needle-length-mm", "35"],
    )
    assert code == 0 and "RCM to tip" in out


def test_other_formats_and_order(tmp_path, maneuver):
    """JPEG and TIFF frames, unpadded numbers sorted as numbers, other files ignored."""
    folder = tmp_path / "mixed"
    folder.mkdir()
    for i, frame in enumerate(maneuver[1]):
        ext = ".jpg" if i % 2 else ".tif"
        params = [cv2.IMWRITE_JPEG_QUALITY, 95] if ext == ".jpg" else []
        cv2.imwrite(str(folder / f"f{i}{ext}"), frame, params)
    (folder / "notes.txt").write_text("not a frame")
    (folder / "truth.json").write_text("{}")
    res = evaluate_folder(folder, pixel_size_mm=PX_MM, needle_length_mm=35.0, segmenter=SEGMENTER)
    truth = truth_of(maneuver[0])
    assert res["frames"] == 20
    assert abs(res["rcm_to_tip_mm"] - truth["rcm_to_tip_mm"]) < 0.05
    assert abs(res["deviation_deg"] - truth["deviation_deg"]) < 0.15


@pytest.mark.slow
def test_camera_file_gives_pixel_size(tmp_path, frames_dir, maneuver, cli):
    cam = maneuver[2].with_pixel_size(PX_MM * 1e-3)
    save_camera(
        tmp_path / "cam.yaml", Camera(cam.width, cam.height, cam.K, pixel_size_m=cam.pixel_size_m)
    )
    code, out, err = run_cli(
        cli,
        [
            "evaluate",
            str(frames_dir),
            "--camera",
            str(tmp_path / "cam.yaml"),
            "--needle-length-mm",
            "35",
            "--json",
        ],
    )
    assert code == 0, err
    ref = evaluate_folder(
        frames_dir, pixel_size_mm=PX_MM, needle_length_mm=35.0, segmenter=SEGMENTER
    )
    assert json.loads(out)["rcm_to_tip_mm"] == pytest.approx(ref["rcm_to_tip_mm"], abs=1e-9)


@pytest.mark.slow
def test_camera_undistorts(maneuver):
    """Frames through a distorting lens, evaluated with that lens's camera, stay accurate."""
    m, frames, cam = maneuver
    dist = np.array([-0.08, 0.02, 0.0, 0.0, 0.0])
    lens = Camera(cam.width, cam.height, cam.K, dist=dist, pixel_size_m=PX_MM * 1e-3)
    # distort each ideal frame: every distorted pixel samples the ideal image at its ideal point
    u, v = np.meshgrid(np.arange(W, dtype=np.float32), np.arange(H, dtype=np.float32))
    ideal = lens.undistort_pixels(np.stack([u.ravel(), v.ravel()], 1)).astype(np.float32)
    mx, my = ideal[:, 0].reshape(H, W), ideal[:, 1].reshape(H, W)
    warped = [
        cv2.remap(f, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE) for f in frames
    ]
    truth = truth_of(m)
    good = evaluate_frames(warped, needle_length_mm=35.0, camera=lens, segmenter=SEGMENTER)
    naive = evaluate_frames(warped, pixel_size_mm=PX_MM, needle_length_mm=35.0, segmenter=SEGMENTER)
    err_good = abs(good["rcm_to_tip_mm"] - truth["rcm_to_tip_mm"])
    err_naive = abs(naive["rcm_to_tip_mm"] - truth["rcm_to_tip_mm"])
    assert err_good < 0.05
    assert err_good < err_naive


def _expect_exit2(cli, args, fragment):
    code, out, err = run_cli(cli, args)
    assert code == 2
    assert out == ""
    assert "Traceback" not in err and fragment in err, err
    assert len(err.strip().splitlines()) == 1


def test_empty_folder(tmp_path, cli):
    (tmp_path / "empty").mkdir()
    _expect_exit2(
        cli,
        [
            "evaluate",
            str(tmp_path / "empty"),
            "--pixel-size-mm",
            "0.016",
            "--needle-length-mm",
            "35",
        ],
        "no image files",
    )


def test_missing_folder(tmp_path, cli):
    _expect_exit2(
        cli,
        [
            "evaluate",
            str(tmp_path / "nope"),
            "--pixel-size-mm",
            "0.016",
            "--needle-length-mm",
            "35",
        ],
        "does not exist",
    )


def test_all_corrupt(tmp_path, cli):
    d = tmp_path / "bad"
    d.mkdir()
    for i in range(4):
        (d / f"frame_{i:04d}.png").write_bytes(b"\x89PNG not really" * 10)
    _expect_exit2(
        cli,
        ["evaluate", str(d), "--pixel-size-mm", "0.016", "--needle-length-mm", "35"],
        "could be decoded",
    )


def test_some_corrupt_are_counted(frames_dir, cli):
    (frames_dir / "frame_0003.png").write_bytes(b"garbage")
    (frames_dir / "frame_0100.png").write_bytes(b"")
    res = evaluate_folder(
        frames_dir, pixel_size_mm=PX_MM, needle_length_mm=35.0, segmenter=SEGMENTER
    )
    assert res["frames"] == 21 and res["frames_used"] == 19
    assert res["frames_rejected"]["unreadable or corrupt image"] == 2
    assert any("could not be decoded" in w for w in res["warnings"])


def test_different_sizes(frames_dir, cli):
    cv2.imwrite(str(frames_dir / "frame_0007.png"), np.full((100, 120), 200, np.uint8))
    _expect_exit2(
        cli,
        ["evaluate", str(frames_dir), "--pixel-size-mm", str(PX_MM), "--needle-length-mm", "35"],
        "different sizes",
    )


def test_all_black(tmp_path, cli):
    write_frames(tmp_path / "black", [np.zeros((H, W), np.uint8)] * 8)
    _expect_exit2(
        cli,
        [
            "evaluate",
            str(tmp_path / "black"),
            "--pixel-size-mm",
            str(PX_MM),
            "--needle-length-mm",
            "35",
        ],
        "blank frame",
    )


def test_no_hub(tmp_path, cli):
    m = stage_maneuver(needle_angle=np.pi, frames=8)
    look = LOOKS["default"].with_(
        hub_transmittance=(1.0,) * 3, hub_edge_dark=0.0, needle_in_hub=0.0
    )
    frames, _, _ = render_plane_maneuver(m, PX_MM * 1e-3, W, H, look=look)
    write_frames(tmp_path / "nohub", frames)
    _expect_exit2(
        cli,
        [
            "evaluate",
            str(tmp_path / "nohub"),
            "--pixel-size-mm",
            str(PX_MM),
            "--needle-length-mm",
            "35",
        ],
        "no hub",
    )


def test_some_frames_rejected_rest_used(maneuver):
    frames = list(maneuver[1])
    frames[2] = np.zeros_like(frames[2])
    frames[5] = np.zeros_like(frames[5])
    res = evaluate_frames(frames, pixel_size_mm=PX_MM, needle_length_mm=35.0, segmenter=SEGMENTER)
    assert res["frames"] == 20 and res["frames_used"] == 18
    assert sum(res["frames_rejected"].values()) == 2
    assert res["warnings"]


def test_too_little_spread(tmp_path, maneuver, cli):
    write_frames(tmp_path / "still", [maneuver[1][0]] * 6)
    _expect_exit2(
        cli,
        [
            "evaluate",
            str(tmp_path / "still"),
            "--pixel-size-mm",
            str(PX_MM),
            "--needle-length-mm",
            "35",
        ],
        "spread",
    )


def test_bad_settings(frames_dir, cli, tmp_path):
    _expect_exit2(
        cli,
        ["evaluate", str(frames_dir), "--pixel-size-mm", "-1", "--needle-length-mm", "35"],
        "--pixel-size-mm",
    )
    _expect_exit2(
        cli,
        ["evaluate", str(frames_dir), "--pixel-size-mm", "0.06", "--needle-length-mm", "0"],
        "--needle-length-mm",
    )
    (tmp_path / "c.yaml").write_text("image_width: 10\n")
    _expect_exit2(
        cli,
        [
            "evaluate",
            str(frames_dir),
            "--camera",
            str(tmp_path / "c.yaml"),
            "--needle-length-mm",
            "35",
        ],
        "missing key",
    )
    _expect_exit2(
        cli,
        [
            "evaluate",
            str(frames_dir),
            "--pixel-size-mm",
            "0.06",
            "--needle-length-mm",
            "35",
            "--segmenter",
            "nope",
        ],
        "unknown segmenter",
    )


def test_python_api_rejects_empty():
    with pytest.raises(VisionInputError):
        evaluate_frames([], pixel_size_mm=0.016, needle_length_mm=35.0, segmenter=SEGMENTER)


@pytest.mark.slow
def test_entry_point_subprocess(frames_dir):
    """The installed console script answers with one JSON document (no traceback, no noise)."""
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "rcmcal",
            "evaluate",
            str(frames_dir),
            "--pixel-size-mm",
            str(PX_MM),
            "--needle-length-mm",
            "35",
            "--json",
        ],
        capture_output=True,
        text=True,
        check=True,
    )
    assert KEYS <= set(json.loads(out.stdout))


@pytest.mark.slow
def test_no_follow_measures_the_same(frames_dir, cli, monkeypatch):
    from rcmcal.vision.live import NeedleFollower

    followed_frames = []
    observe = NeedleFollower.observe
    monkeypatch.setattr(
        NeedleFollower, "observe", lambda self, f: followed_frames.append(1) or observe(self, f)
    )
    argv = ("evaluate", frames_dir, "--pixel-size-mm", PX_MM, "--needle-length-mm", 35, "--json")
    argv += ("--workers", 1)  # the spy sees this process only
    followed = cli(*argv)
    assert followed_frames  # the default follows the needle's window
    followed_frames.clear()
    full = cli(*argv, "--no-follow")
    assert not followed_frames
    assert followed.code == full.code == 0, full.err
    a, b = json.loads(followed.out), json.loads(full.out)
    for key in ("rcm_to_tip_mm", "deviation_deg", "frames_used"):
        assert a[key] == b[key], key
