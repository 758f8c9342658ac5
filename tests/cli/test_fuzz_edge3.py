"""The edge, third pass (issue 36), as a careless or hostile user meets it: every case is one
line on stderr and exit code 2 (130 for a signal), within 10 s, with nothing written half-way.

- pose files at scale: a file over the size limit (sparse), more lines than poses, a pose
  1e300 mm away (refused before they are parsed, with the bound named);
- network drivers: servers that are not rosbridges (closed, garbage handshake, binary frames,
  malformed JSON, silent), a malformed URL, an absurd timeout;
- absurd values: NaN and infinite bag windows, 1e300 lengths and offsets, a 1e300 board,
  a million workers;
- checks before work: a full file system, a camera file of another frame size;
- signals: an inherited ignored SIGINT stays ignored (SIGTERM still ends the run with 130).

The device-node outputs of the same pass are tests/cli/test_output_devices.py; empty driver
names tests/cli/test_empty_driver_names.py.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from tests.signals import default_signals

ROOT = Path(__file__).resolve().parents[2]
MOST_S = 10.0
URDF = """<robot name="r"><link name="base"/><link name="arm"/>
<joint name="j" type="revolute"><parent link="base"/><child link="arm"/>
<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>"""


def _snapshot(folder: Path) -> set[str]:
    return {str(p.relative_to(folder)) for p in folder.rglob("*")}


def _refused(done, folder: Path, before: set[str], started: float, *words: str) -> None:  # noqa: ANN001
    assert done.code == 2, (done.code, done.err)
    assert len(done.err_lines) == 1, done.err
    line = done.err_lines[0]
    assert line.startswith("rcmcal: error: ") and "Traceback" not in done.err, line
    assert time.monotonic() - started < MOST_S
    assert _snapshot(folder) == before, "a file was written"
    for word in words:
        assert word in line, (word, line)


# -- inputs -----------------------------------------------------------------------------------


def _pose_text(translation: str) -> str:
    return f"1 0 0 {translation}\n0 1 0 0\n0 0 1 0\n0 0 0 1\n"


def _inputs(folder: Path) -> dict[str, Path]:
    """Every input file the cases name, written once into ``folder``."""
    import cv2

    from rcmcal.tracking.pose_files import MAX_FILE_BYTES
    from tests.tracking.synthetic import pivot_poses, write_ndi_csv

    folder.mkdir()
    made = {
        "far": folder / "far.txt",
        "huge": folder / "huge.csv",
        "poses": write_ndi_csv(folder / "poses.csv", pivot_poses(20)),
        "urdf": folder / "r.urdf",
        "image": folder / "board.png",
        "tool": folder / "tool.yaml",
    }
    made["far"].write_text(_pose_text("1e300"))
    with made["huge"].open("wb") as out:  # sparse: no disk, no time
        out.truncate(MAX_FILE_BYTES + 1)
    made["urdf"].write_text(URDF)
    cv2.imwrite(str(made["image"]), np.full((48, 64), 128, np.uint8))
    made["tool"].write_text(
        "tool: t\ntip_in_marker_mm: [0, 0, 0]\naxis_in_marker: [1, 0, 0]\nneedle_length_mm: 35\n"
    )
    frames = folder / "frames"
    frames.mkdir()
    for k in range(3):
        cv2.imwrite(str(frames / f"frame_{k:04d}.png"), np.full((48, 64), 200, np.uint8))
    made["frames"] = frames
    made["camera"] = _camera_file(folder / "camera_640x480.yaml", 640, 480)
    return made


def _camera_file(path: Path, width: int, height: int) -> Path:
    from rcmcal.geometry.plane import Plane
    from rcmcal.vision.camera import plane_camera
    from rcmcal.vision.camera_files import save_camera_model
    from rcmcal.vision.camera_model import CameraModel

    plane = Plane(np.zeros(3), np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]))
    save_camera_model(path, CameraModel.from_camera(plane_camera(plane, 1e-4, width, height, 0.15)))
    return path


#: name -> (argv with {INPUT} and {out} fields, words the line must hold).
CASES: dict[str, tuple[list[str], tuple[str, ...]]] = {
    # pose files
    "pivot: a pose 1e300 mm away": (["pivot", "{far}"], ("beyond 10000 mm",)),
    "evaluate --poses: a pose 1e300 mm away": (
        ["evaluate", "--poses", "{far}", "--tool", "{tool}"],
        ("beyond 10000 mm",),
    ),
    "pivot: a file over the size limit": (["pivot", "{huge}"], ("larger than 256 MiB",)),
    "pivot -o: a file over the size limit": (
        ["pivot", "{huge}", "-o", "{out}/tool.yaml", "--needle-length-mm", "35", "--axis", "z"],
        ("larger than 256 MiB",),
    ),
    # bag windows
    "evaluate --start-s nan": (
        ["evaluate", "{out}/x.mcap", "--image-topic", "/c", "--start-s", "nan"],
        ("--start-s", "finite"),
    ),
    "evaluate --end-s inf": (
        ["evaluate", "{out}/x.mcap", "--image-topic", "/c", "--end-s", "inf"],
        ("--end-s", "finite"),
    ),
    "evaluate --end-s 1e300": (
        ["evaluate", "{out}/x.mcap", "--image-topic", "/c", "--end-s", "1e300"],
        ("--end-s", "2.592e+06 s"),
    ),
    "evaluate --start-s -1": (
        ["evaluate", "{out}/x.mcap", "--image-topic", "/c", "--start-s", "-1"],
        ("--start-s", "between 0"),
    ),
    # magnitudes
    "mount --needle-length-mm 1e300": (
        ["mount", "{urdf}", "--link", "arm", "--needle-length-mm", "1e300", "-o", "{out}/m.urdf"],
        ("--needle-length-mm", "10000 mm"),
    ),
    "mount --needle-diameter-mm 1e300": (
        ["mount", "{urdf}", "--link", "arm", "--needle-diameter-mm", "1e300", "-o", "{out}/m.urdf"],
        ("--needle-diameter-mm", "10000 mm"),
    ),
    "mount --offset-mm 0,0,1e300": (
        ["mount", "{urdf}", "--link", "arm", "--offset-mm", "0,0,1e300", "-o", "{out}/m.urdf"],
        ("--offset-mm", "10000 mm"),
    ),
    "evaluate --needle-length-mm 1e300": (
        ["evaluate", "{frames}", "--pixel-size-mm", "0.1", "--needle-length-mm", "1e300"],
        ("--needle-length-mm", "10000 mm"),
    ),
    "camera-calibrate: a 1e300 charuco board": (
        ["camera-calibrate", "{image}", "--board", "charuco:5x7:1e300:1e299:DICT_6X6_250"],
        ("1000 mm",),
    ),
    "camera-calibrate: a 1e-300 chessboard": (
        ["camera-calibrate", "{image}", "--board", "chessboard:9x7:1e-300"],
        ("0.1 and 1000 mm",),
    ),
    "camera-calibrate --square-mm 1e300": (
        ["camera-calibrate", "{image}", "--square-mm", "1e300"],
        ("--square-mm", "1000 mm"),
    ),
    "study --workers 1000000": (
        ["study", "eye5dof", "--samples", "2", "-o", "{out}/study", "--workers", "1000000"],
        ("--workers", "256"),
    ),
    "evaluate --workers 1000000": (
        ["evaluate", "{frames}", "--pixel-size-mm", "0.1", "--needle-length-mm", "35",
         "--workers", "1000000"],
        ("--workers", "256"),
    ),
    # the ros drivers' options
    "record: a malformed url": (
        ["record", "--camera-driver", "ros", "--camera-option", "url=ws://[::1",
         "--camera-option", "topic=/c/image_raw", "--frames", "1", "-o", "{out}/rec"],
        ("ws://[::1", "is not ws://HOST:PORT"),
    ),
    "record: timeout_s=1e9": (
        ["record", "--camera-driver", "ros", "--camera-option", "url=ws://127.0.0.1:9",
         "--camera-option", "topic=/c/image_raw", "--camera-option", "timeout_s=1e9",
         "--frames", "1", "-o", "{out}/rec"],
        ("timeout_s", "600"),
    ),
    # checks before work
    "evaluate: a camera file of another frame size": (
        ["evaluate", "{frames}", "--camera", "{camera}", "--needle-length-mm", "35"],
        ("640x480",),
    ),
}  # fmt: skip


@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    return _inputs(tmp_path_factory.mktemp("edge3") / "inputs")


@pytest.mark.parametrize("name", sorted(CASES))
def test_an_absurd_input_is_one_line_and_writes_nothing(cli, tmp_path, inputs, name):
    argv, words = CASES[name]
    fields = {key: str(path) for key, path in inputs.items()} | {"out": str(tmp_path)}
    before, started = _snapshot(tmp_path), time.monotonic()
    done = cli(*(a.format(**fields) for a in argv))
    _refused(done, tmp_path, before, started, *words)


def test_a_report_onto_a_full_file_system_is_refused_before_work(cli, tmp_path, monkeypatch):
    """statvfs says 4 KiB free (a real full file system needs a mount, and root)."""
    import rcmcal.cli.preflight as preflight

    real = os.statvfs

    class Full:
        f_bavail, f_frsize = 1, 4096

    full = tmp_path / "full"
    full.mkdir()
    monkeypatch.setattr(
        preflight.os, "statvfs", lambda p: Full() if str(p).startswith(str(full)) else real(p)
    )
    before, started = _snapshot(tmp_path), time.monotonic()
    done = cli("calibrate", "eye5dof", "--report", full / "r.html", "-o", tmp_path / "a.urdf")
    _refused(done, tmp_path, before, started, "--report", "file system is full", "nothing was run")
    assert "maneuver" not in done.err and "calibrating" not in done.err


def test_a_file_of_more_lines_than_poses_is_refused_before_it_is_parsed(cli, tmp_path, monkeypatch):
    import rcmcal.tracking.pose_csv as pose_csv

    monkeypatch.setattr(pose_csv, "MAX_POSES", 100)
    monkeypatch.setattr(pose_csv, "_fast", lambda *a: pytest.fail("parsed"))
    path = tmp_path / "many.csv"
    path.write_text("0,1,2,3,1,0,0,0\n" * 102)
    before, started = _snapshot(tmp_path), time.monotonic()
    _refused(cli("pivot", path), tmp_path, before, started, "102 lines: more than 100 poses")


# -- hostile servers --------------------------------------------------------------------------

SERVERS = {
    "closed": "closed the connection before the WebSocket opened",
    "garbage_handshake": "its handshake broke the WebSocket protocol",
    "binary": "sent a binary frame",
    "malformed_json": "not rosbridge's JSON",
    "silent": "no rosbridge answers at",
}


@pytest.mark.parametrize("kind", sorted(SERVERS))
def test_record_from_a_server_that_is_not_a_rosbridge_is_one_line(cli, tmp_path, kind):
    pytest.importorskip("roslibpy")
    from tests.ros.hostile_servers import HostileServer

    with HostileServer(kind) as server:
        before, started = _snapshot(tmp_path), time.monotonic()
        done = cli(
            "record", "--camera-driver", "ros", "--camera-option", f"url={server.url}",
            "--camera-option", "topic=/cam/image_raw", "--camera-option", "timeout_s=1",
            "--frames", "3", "-o", tmp_path / "out",
        )  # fmt: skip
        _refused(done, tmp_path, before, started, server.url, SERVERS[kind])
    assert time.monotonic() - started < 5  # not 40 s: the capture ends on the first bad frame


# -- signals ----------------------------------------------------------------------------------


def _ignoring_sigint() -> None:
    default_signals()
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _ready(pid: int) -> bool:
    """rcmcal runs with its SIGTERM handler in place (SigCgt of /proc/PID/status)."""
    try:
        argv = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return False
    mask = next(line.split()[1] for line in status.splitlines() if line.startswith("SigCgt"))
    return b"rcmcal" in argv and bool(int(mask, 16) >> (signal.SIGTERM - 1) & 1)


@pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="needs /proc")
@pytest.mark.parametrize(
    ("signum", "code"), [(signal.SIGINT, 0), (signal.SIGTERM, 130)], ids=["sigint", "sigterm"]
)
def test_an_inherited_ignored_sigint_stays_ignored(tmp_path, signum, code):
    """Started with SIGINT ignored (a background job), rcmcal ignores it and finishes; SIGTERM
    still ends it with 130 and one line. (With the default disposition, SIGINT ends every
    command with 130: tests/cli/test_fuzz_flow.py.)"""
    poses = tmp_path / "poses.csv"
    from tests.tracking.synthetic import pivot_poses, write_ndi_csv

    write_ndi_csv(poses, pivot_poses(3000, noise_mm=0.05))
    process = subprocess.Popen(
        [sys.executable, "-m", "rcmcal", "pivot", str(poses), "--method", "ransac", "--json"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
        preexec_fn=_ignoring_sigint,
    )
    deadline = time.monotonic() + MOST_S
    while not _ready(process.pid) and process.poll() is None and time.monotonic() < deadline:
        time.sleep(0.002)
    process.send_signal(signum)
    _, err = process.communicate(timeout=MOST_S)
    assert process.returncode == code, (process.returncode, err)
    if code == 130:
        assert err.strip() == "rcmcal: interrupted"
    else:
        assert err.strip() == ""


def test_an_interrupted_cluster_start_closes_quietly_at_exit():
    """Ctrl-C in study's first seconds left distributed's exit-time close failing with a
    traceback after ``rcmcal: interrupted``: that close now keeps its failure off stderr."""
    pytest.importorskip("distributed")
    from rcmcal.study.executor import _import_distributed

    _import_distributed()
    from distributed.deploy import spec

    quiet = spec.close_clusters
    assert getattr(quiet, "_rcmcal_quiet", False)
    _import_distributed()
    assert spec.close_clusters is quiet  # wrapped once only
