"""Camera drivers (OpenCV, Basler through pylon's emulation), declared options, `rcmcal record`."""

from __future__ import annotations

import itertools
import json
import os
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
from rcmcal_plugins.opencv_segmenter import OpenCVSegmenter

from rcmcal.drivers.options import (
    DriverOption,
    DriverOptionError,
    parse_options,
    split_plane_option,
)
from rcmcal.vision.evaluate import evaluate_folder

PX_MM = 0.04
NEEDLE_MM = 35.0


@pytest.fixture(scope="module")
def maneuver_dir(tmp_path_factory):
    """Frames of one simulated eye5dof maneuver (small images, to keep the tests quick)."""
    from rcmcal.cli.main import main

    folder = tmp_path_factory.mktemp("sim") / "frames"
    argv = ["simulate", "eye5dof", "--plane", "xz", "--frames", "40", "--width", "1600"]
    argv += ["--height", "1200", "--pixel-size-mm", str(PX_MM), "-o", str(folder)]
    assert main(argv) == 0
    return folder


def _measure(folder: Path) -> tuple[float, float]:
    result = evaluate_folder(
        folder, pixel_size_mm=PX_MM, needle_length_mm=NEEDLE_MM, segmenter=OpenCVSegmenter()
    )
    return result["rcm_to_tip_mm"], result["deviation_deg"]


# -- options -------------------------------------------------------------------------------

OPTIONS = (
    DriverOption("serial", "str"),
    DriverOption("exposure_us", "float", 1000.0, "us", minimum=1.0),
    DriverOption("count", "int", 3, minimum=1, maximum=10),
    DriverOption("trigger", "str", "off", choices=("off", "software")),
    DriverOption("flip", "bool", False),
)


def test_options_are_typed_and_defaulted():
    values = parse_options(
        OPTIONS, [("exposure_us", "2500"), ("flip", "yes"), ("serial", "40")], "cam"
    )
    assert values == {
        "serial": "40",
        "exposure_us": 2500.0,
        "count": 3,
        "trigger": "off",
        "flip": True,
    }


@pytest.mark.parametrize(
    "key, value, message",
    [
        ("exposur_us", "1", "did you mean 'exposure_us'"),
        ("exposure_us", "nan", "not a finite number"),
        ("exposure_us", "0.5", "below 1"),
        ("count", "2.5", "not an integer"),
        ("count", "11", "above 10"),
        ("trigger", "hardware", "not one of off, software"),
        ("flip", "maybe", "not a boolean"),
        ("exposure_us", True, "a boolean, not a number"),
    ],
)
def test_bad_options_name_driver_key_and_value(key, value, message):
    with pytest.raises(DriverOptionError, match=message) as info:
        parse_options(OPTIONS, {key: value}, "cam")
    assert "'cam'" in str(info.value)


def test_plane_options_split():
    assert split_plane_option("xz:serial=40", "--camera-option") == ("xz", "serial", "40")
    assert split_plane_option("source=rtsp://h:554/x", "--camera-option") == (
        None,
        "source",
        "rtsp://h:554/x",
    )
    with pytest.raises(DriverOptionError, match="KEY=VALUE"):
        split_plane_option("xz:serial", "--camera-option")


def test_plugins_list_driver_options(cli):
    result = cli("plugins", "--json")
    assert result.code == 0
    drivers = {d["name"]: d for row in json.loads(result.out) for d in row.get("drivers", [])}
    assert {"basler", "opencv"} <= set(drivers)
    basler = {o["name"]: o for o in drivers["basler"]["options"]}
    assert {"serial", "pfs", "exposure_us", "gain_db", "pixel_format", "trigger"} <= set(basler)
    assert basler["exposure_us"]["unit"] == "us" and basler["gain_db"]["unit"] == "dB"


# -- OpenCV capture ---------------------------------------------------------------------------


def _write_video(folder: Path, path: Path) -> None:
    files = sorted(folder.glob("frame_*.png"))
    first = cv2.imread(str(files[0]))
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"FFV1"), 15.0, first.shape[1::-1])
    assert writer.isOpened()
    for name in files:
        writer.write(cv2.imread(str(name)))
    writer.release()


@pytest.mark.slow
def test_opencv_video_measures_like_the_folder(cli, maneuver_dir, tmp_path):
    video = tmp_path / "maneuver.mkv"
    _write_video(maneuver_dir, video)
    out = tmp_path / "recorded"
    result = cli(
        "record",
        "--camera-driver",
        "opencv",
        "--camera-option",
        f"source={video}",
        "--frames",
        "40",
        "-o",
        out,
        "--json",
    )
    assert result.code == 0, result.err
    document = json.loads(result.out)
    times = [f["camera_time_s"] for f in document["frames"]]
    assert len(times) == 40 and all(b > a for a, b in zip(times[1:], times[2:]))
    assert np.diff(times[1:]).mean() == pytest.approx(1 / 15.0, rel=1e-3)
    assert _measure(out) == pytest.approx(_measure(maneuver_dir), abs=1e-9)


@pytest.mark.slow
def test_opencv_image_pattern_and_short_source(cli, maneuver_dir, tmp_path):
    pattern = str(maneuver_dir / "frame_%04d.png")
    out = tmp_path / "pattern"
    assert (
        cli(
            "record",
            "--camera-driver",
            "opencv",
            "--camera-option",
            f"source={pattern}",
            "--frames",
            "5",
            "-o",
            out,
        ).code
        == 0
    )
    assert len(list(out.glob("frame_*.png"))) == 5
    short = tmp_path / "short"
    result = cli(
        "record",
        "--camera-driver",
        "opencv",
        "--camera-option",
        f"source={pattern}",
        "--frames",
        "41",
        "-o",
        short,
    )
    assert result.code == 2 and "stopped after 40 of 41" in result.err
    assert len(result.err_lines) == 1 and not short.exists()
    assert [p.name for p in tmp_path.iterdir()] == ["pattern"]  # no staging folder left


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--camera-option", "source=/nonexistent/video.mp4"], "no such file or device"),
        (["--camera-option", "sorce=0"], "did you mean 'source'"),
        ([], "needs source="),
        (["--camera-option", "source"], "is not KEY=VALUE"),
    ],
)
def test_opencv_bad_input_is_one_line(cli, tmp_path, argv, message):
    out = tmp_path / "out"
    result = cli("record", "--camera-driver", "opencv", *argv, "--frames", "3", "-o", out)
    assert result.code == 2 and message in result.err and len(result.err_lines) == 1
    assert not out.exists()


@pytest.mark.slow
def test_record_refuses_a_folder_with_files(cli, maneuver_dir):
    pattern = str(maneuver_dir / "frame_%04d.png")
    result = cli(
        "record",
        "--camera-driver",
        "opencv",
        "--camera-option",
        f"source={pattern}",
        "--frames",
        "3",
        "-o",
        maneuver_dir,
    )
    assert result.code == 2 and "not empty" in result.err


def test_unknown_camera_driver(cli, tmp_path):
    result = cli("record", "--camera-driver", "nope", "--frames", "1", "-o", tmp_path / "x")
    assert result.code == 2 and "unknown camera driver 'nope'" in result.err


def test_a_simulated_camera_does_not_record_on_its_own(cli, tmp_path):
    result = cli("record", "--camera-driver", "sim", "--frames", "1", "-o", tmp_path / "x")
    assert result.code == 2 and len(result.err_lines) == 1
    assert "captures only inside `rcmcal calibrate`" in result.err


# -- Basler through pylon's camera emulation --------------------------------------------------

pypylon = pytest.importorskip("pypylon", reason="the basler extra is not installed")

PFS_HEADER = "# {05D8C294-F295-4dfb-9D01-096BD04049F4}\n# GenApi persistence file (version 3.5.0)\n"


def _rcmcal(*argv: str, cameras: int | None = 1) -> subprocess.CompletedProcess:
    """``rcmcal ARGV`` in a fresh process: pylon reads PYLON_CAMEMU once per process."""
    env = dict(os.environ)
    env.pop("PYLON_CAMEMU", None)
    if cameras:
        env["PYLON_CAMEMU"] = str(cameras)
    return subprocess.run(
        [sys.executable, "-m", "rcmcal", *map(str, argv)],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )


def _replay_pfs(tmp_path: Path, folder: Path, width: int = 1600, height: int = 1200) -> Path:
    """A feature file that replays ``folder``'s frames; pylon's emulation reads every file of
    its image folder as an image, so the frames are copied into one of their own."""
    import shutil

    images = tmp_path / "replay-images"
    images.mkdir(exist_ok=True)
    for frame in folder.glob("frame_*.png"):
        shutil.copy(frame, images / frame.name)
    folder = images
    pfs = tmp_path / "replay.pfs"
    pfs.write_text(
        PFS_HEADER + f"Width\t{width}\nHeight\t{height}\nPixelFormat\tMono8\n"
        f"TestImageSelector\tOff\nImageFileMode\tOn\nImageFilename\t{folder}\n"
    )
    return pfs


@pytest.mark.slow
@pytest.mark.parametrize("trigger", ["software", "off"])
def test_basler_emulation_measures_like_the_folder(maneuver_dir, tmp_path, trigger):
    pfs = _replay_pfs(tmp_path, maneuver_dir)
    out = tmp_path / "basler"
    done = _rcmcal(
        "record",
        "--camera-driver",
        "basler",
        "--camera-option",
        f"pfs={pfs}",
        "--camera-option",
        f"trigger={trigger}",
        "--camera-option",
        "serial=0815-0000",
        "--frames",
        "40",
        "-o",
        out,
    )
    assert done.returncode == 0, done.stderr
    frames = json.loads((out / "frames.json").read_text())["frames"]
    assert [f["index"] for f in frames] == list(range(40))
    assert all(b["host_time_s"] >= a["host_time_s"] for a, b in zip(frames, frames[1:]))
    assert _measure(out) == pytest.approx(_measure(maneuver_dir), abs=1e-9)


@pytest.mark.slow
def test_basler_wrong_serial_and_no_camera_are_one_line(tmp_path):
    out = tmp_path / "out"
    wrong = _rcmcal(
        "record",
        "--camera-driver",
        "basler",
        "--camera-option",
        "serial=40012345",
        "--frames",
        "2",
        "-o",
        out,
        cameras=2,
    )
    assert wrong.returncode == 2 and "serial 40012345" in wrong.stderr
    assert "0815-0000" in wrong.stderr and len(wrong.stderr.strip().splitlines()) == 1
    absent = _rcmcal(
        "record",
        "--camera-driver",
        "basler",
        "--camera-option",
        "serial=40012345",
        "--frames",
        "2",
        "-o",
        out,
        cameras=None,
    )
    assert absent.returncode == 2 and "serial 40012345" in absent.stderr
    assert not out.exists()


@pytest.mark.slow
def test_basler_two_cameras_need_a_serial(tmp_path):
    done = _rcmcal(
        "record", "--camera-driver", "basler", "--frames", "1", "-o", tmp_path / "o", cameras=2
    )
    assert done.returncode == 2 and "give serial=" in done.stderr


@pytest.mark.slow
def test_basler_timeout_names_the_serial(maneuver_dir, tmp_path):
    pfs = _replay_pfs(tmp_path, maneuver_dir)
    done = _rcmcal(
        "record",
        "--camera-driver",
        "basler",
        "--camera-option",
        f"pfs={pfs}",
        "--camera-option",
        "trigger=hardware",
        "--camera-option",
        "timeout_s=0.3",
        "--frames",
        "2",
        "-o",
        tmp_path / "out",
    )
    assert (
        done.returncode == 2
        and "0815-0000" in done.stderr
        and "no frame within 0.3 s" in done.stderr
    )
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_basler_pixel_formats(maneuver_dir, tmp_path):
    """BayerRG8 and RGB8 arrive as BGR through pylon's converter; Mono8 as gray."""
    from rcmcal_plugins.basler_camera import BaslerCamera

    script = (
        "import sys; from rcmcal_plugins.basler_camera import BaslerCamera\n"
        "for fmt in ('Mono8', 'BayerRG8', 'RGB8'):\n"
        "    cam = BaslerCamera(pixel_format=fmt, trigger='software'); cam.open()\n"
        "    cam.start(); f = next(cam.frames()); cam.stop(); cam.close()\n"
        "    print(fmt, f.image.ndim, f.image.dtype)\n"
    )
    env = {**os.environ, "PYLON_CAMEMU": "1"}
    done = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, env=env, timeout=120
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.split("\n")[:3] == ["Mono8 2 uint8", "BayerRG8 3 uint8", "RGB8 3 uint8"]
    assert BaslerCamera  # importable without a camera


def test_third_party_drivers_register_through_the_hooks():
    import types

    from rcmcal.plugin import CameraDriverSpec, RobotDriverSpec, hookimpl
    from rcmcal.testing import registry_with

    plugin = types.SimpleNamespace(
        rcmcal_camera_drivers=hookimpl(
            lambda: [CameraDriverSpec("labcam", "lab camera", object, (DriverOption("ip", "str"),))]
        ),
        rcmcal_robot_drivers=hookimpl(lambda: [RobotDriverSpec("labarm", "lab arm", object)]),
    )
    plugin.rcmcal_camera_drivers.__name__ = "rcmcal_camera_drivers"
    plugin.rcmcal_robot_drivers.__name__ = "rcmcal_robot_drivers"
    registry = registry_with(plugin)
    assert registry.camera_driver("labcam").options[0].name == "ip"
    assert registry.robot_driver("labarm").description == "lab arm"
    with pytest.raises(Exception, match="unknown camera driver 'nope'"):
        registry.camera_driver("nope")


def test_a_background_capture_is_bounded_in_memory(monkeypatch):
    import time

    from rcmcal.drivers import frames as frames_module
    from rcmcal.drivers.frames import BackgroundCapture, CameraDeviceError, Frame, now_s

    class Endless(BackgroundCapture):
        def grab(self, count, timeout_s=None):
            return [Frame(np.zeros((100, 100), np.uint8), 0, now_s())]

    monkeypatch.setattr(frames_module, "MAX_BACKGROUND_BYTES", 10 * 100 * 100)
    camera = Endless()
    camera.start()
    time.sleep(0.2)  # nobody consumes: the frames pile up until the bound
    camera.stop()
    frames = camera.frames()
    assert [f.index for f in itertools.islice(frames, 10)] == list(range(10))
    with pytest.raises(CameraDeviceError, match="holds 10 frames"):
        next(frames)
