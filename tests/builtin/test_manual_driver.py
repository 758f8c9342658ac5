"""The ``manual`` robot driver: written trajectories (CSV, ROS YAML), the operator's wait."""

from __future__ import annotations

import csv
import io
import json
import sys

import numpy as np
import pytest
import yaml
from rcmcal_plugins import manual_driver
from rcmcal_plugins.manual_driver import ManualRobot, rcmcal_robot_drivers

from rcmcal.drivers.options import DriverOptionError, parse_options
from rcmcal.errors import RcmcalError
from rcmcal.units import joint_scale


@pytest.fixture(scope="module")
def maneuver(eye5dof):
    spec = eye5dof.plane_specs[0]
    return eye5dof.controller().maneuver(spec.name, spec.normal)


def spec():
    (driver,) = rcmcal_robot_drivers()
    return driver


def robot(setup, tmp_path, **given):
    options = parse_options(spec().options, {"folder": str(tmp_path / "out"), **given}, "manual")
    return spec().factory(setup=setup, **options)


def test_files_hold_the_trajectory(eye5dof, maneuver, tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(sys, "stdin", io.StringIO("\n"))
    driver = robot(eye5dof, tmp_path)
    assert driver.execute(maneuver.joint_names, maneuver.times_s, maneuver.q) is None
    folder = tmp_path / "out"
    assert sorted(p.name for p in folder.iterdir()) == ["maneuver_001.csv", "maneuver_001.yaml"]

    types = [eye5dof.model.movable_joint(n).type for n in maneuver.joint_names]
    rows = list(csv.reader((folder / "maneuver_001.csv").open()))
    units = ["mm" if t == "prismatic" else "deg" for t in types]
    assert rows[0] == ["time_s", *(f"{n}_{u}" for n, u in zip(maneuver.joint_names, units))]
    table = np.array(rows[1:], dtype=float)
    assert table.shape == (len(maneuver.times_s), 1 + len(maneuver.joint_names))
    np.testing.assert_allclose(table[:, 0], maneuver.times_s - maneuver.times_s[0], atol=5e-7)
    scales = np.array([joint_scale(t) for t in types])
    np.testing.assert_allclose(table[:, 1:], maneuver.q / scales, atol=5e-7)  # 6 decimals

    document = yaml.safe_load((folder / "maneuver_001.yaml").read_text())
    assert document["joint_names"] == list(maneuver.joint_names)
    points = document["points"]
    assert len(points) == len(maneuver.q)
    np.testing.assert_array_equal([p["positions"] for p in points], maneuver.q)  # SI, exact
    stamps = [p["time_from_start"]["sec"] + p["time_from_start"]["nanosec"] * 1e-9 for p in points]
    assert all(0 <= p["time_from_start"]["nanosec"] < 10**9 for p in points)
    assert np.all(np.diff(stamps) > 0) and stamps[0] == 0
    np.testing.assert_allclose(stamps, maneuver.times_s - maneuver.times_s[0], atol=1e-9)

    err = capsys.readouterr()
    assert err.out == ""  # stdout stays clean for --json
    assert "maneuver_001.yaml" in err.err and "Enter" in err.err


def test_numbering_continues_and_never_overwrites(eye5dof, maneuver, tmp_path, monkeypatch):
    monkeypatch.setattr(sys, "stdin", io.StringIO("\n\n\n"))
    robot(eye5dof, tmp_path).execute(maneuver.joint_names, maneuver.times_s, maneuver.q)
    second = robot(eye5dof, tmp_path)  # a later run into the same folder
    second.execute(maneuver.joint_names, maneuver.times_s, maneuver.q)
    second.execute(maneuver.joint_names, maneuver.times_s, maneuver.q)
    names = sorted(p.name for p in (tmp_path / "out").iterdir())
    assert names == [f"maneuver_00{i}.{e}" for i in (1, 2, 3) for e in ("csv", "yaml")]


def test_enter_is_waited_for(eye5dof, maneuver, tmp_path, monkeypatch):
    stdin = io.StringIO("\nrest\n")
    monkeypatch.setattr(sys, "stdin", stdin)
    robot(eye5dof, tmp_path).execute(maneuver.joint_names, maneuver.times_s, maneuver.q)
    assert stdin.read() == "rest\n"  # exactly one line consumed


def test_eof_on_stdin_is_one_line(eye5dof, maneuver, tmp_path, monkeypatch):
    monkeypatch.setattr(sys, "stdin", io.StringIO(""))
    with pytest.raises(RcmcalError) as info:
        robot(eye5dof, tmp_path).execute(maneuver.joint_names, maneuver.times_s, maneuver.q)
    message = str(info.value)
    assert "\n" not in message and "stdin" in message and "terminal" in message


def test_wait_frames_returns_at_once(eye5dof, maneuver, tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(sys, "stdin", io.StringIO(""))  # would fail if read
    driver = robot(eye5dof, tmp_path, wait="frames")
    assert driver.execute(maneuver.joint_names, maneuver.times_s, maneuver.q) is None
    assert "frames" in capsys.readouterr().err


def test_stop_tells_the_operator(eye5dof, tmp_path, capsys):
    robot(eye5dof, tmp_path).stop()
    assert "stop the robot" in capsys.readouterr().err


def test_unwritable_folder_is_one_line(eye5dof, maneuver, tmp_path):
    (tmp_path / "out").write_text("a file, not a folder")
    with pytest.raises(RcmcalError) as info:
        robot(eye5dof, tmp_path).execute(maneuver.joint_names, maneuver.times_s, maneuver.q)
    assert "\n" not in str(info.value) and "folder" in str(info.value)


def test_options_are_declared_and_checked():
    options = parse_options(spec().options, {}, "manual")
    assert options == {"folder": "rcmcal-maneuvers", "wait": "enter", "timeout_s": 0.0}
    with pytest.raises(DriverOptionError, match="did you mean 'folder'"):
        parse_options(spec().options, {"foldr": "x"}, "manual")
    with pytest.raises(DriverOptionError, match="not one of enter, frames"):
        parse_options(spec().options, {"wait": "forever"}, "manual")
    with pytest.raises(DriverOptionError, match="below"):
        parse_options(spec().options, {"timeout_s": "-1"}, "manual")


def test_duration_message_carries_nanoseconds():
    assert manual_driver.duration_msg(1.9999999999) == {"sec": 2, "nanosec": 0}
    assert manual_driver.duration_msg(0.25) == {"sec": 0, "nanosec": 250_000_000}


def test_listed_by_rcmcal_plugins(cli):
    result = cli("plugins", "--json")
    assert result.code == 0
    rows = json.loads(result.out)
    drivers = [d for row in rows for d in row.get("drivers", [])]
    manual = [d for d in drivers if d["name"] == "manual"]
    assert len(manual) == 1 and manual[0]["kind"] == "robot driver"
    assert {o["name"] for o in manual[0]["options"]} == {"folder", "wait", "timeout_s"}


def test_factory_refuses_a_bad_wait(eye5dof, tmp_path):
    with pytest.raises(RcmcalError):
        ManualRobot(eye5dof, folder=str(tmp_path), wait="later")


class FolderCamera:
    """A camera that delivers a recorded maneuver's frames once ``stop()`` is called (as
    ``wait=frames`` expects of a camera that waits for them)."""

    pixel_size_mm = camera_model = None

    def __init__(self, folder):
        import threading

        self.folder, self.started, self.stopped = folder, 0, threading.Event()

    def open(self):
        pass

    def close(self):
        pass

    def start(self):
        self.started += 1
        self.stopped.clear()

    def frames(self):
        import cv2

        from rcmcal.drivers.frames import Frame

        self.stopped.wait()
        for i, p in enumerate(sorted(self.folder.glob("frame_*.png"))):
            yield Frame(cv2.imread(str(p), cv2.IMREAD_UNCHANGED), i, float(i))

    def stop(self):
        self.stopped.set()

    def abort(self):
        self.stopped.set()


@pytest.fixture(scope="module")
def recorded(maneuver, tmp_path_factory):
    """A simulated maneuver's frames (small, 30 of them), recorded once."""
    from rcmcal.cli.main import main

    frames = tmp_path_factory.mktemp("frames")
    args = ["--frames", "30", "--width", "800", "--height", "600", "--pixel-size-mm", "0.08"]
    assert (
        main(["simulate", "eye5dof", "--plane", maneuver.plane_name, *args, "-o", str(frames)]) == 0
    )
    return frames


@pytest.mark.slow
@pytest.mark.parametrize("wait", ["enter", "frames"])
def test_composes_with_the_rig_measurement(
    eye5dof, maneuver, recorded, tmp_path, monkeypatch, wait
):
    from rcmcal_plugins.opencv_segmenter import OpenCVSegmenter

    from rcmcal.drivers.rig_session import PlaneCamera, RigMeasurement

    frames = recorded
    monkeypatch.setattr(sys, "stdin", io.StringIO("\n" if wait == "enter" else ""))
    camera = FolderCamera(frames)
    rig = RigMeasurement(
        robot(eye5dof, tmp_path, wait=wait),
        {maneuver.plane_name: PlaneCamera(camera, pixel_size_mm=0.08)},
        needle_length_mm=35.0,
        segmenter=OpenCVSegmenter(),
    )
    with rig:
        reading = rig.measure(maneuver.plane_name, maneuver)
    assert camera.started == 1
    assert (tmp_path / "out" / "maneuver_001.yaml").is_file()
    # the manual robot reports no states
    assert not any(k.startswith("tracking_error_max") for k in reading.details)
    truth = json.loads((frames / "truth.json").read_text())
    assert reading.details["rcm_to_tip_mm"] == pytest.approx(truth["rcm_to_tip_mm"], abs=0.1)


def test_ctrl_c_while_waiting_tells_the_operator(eye5dof, maneuver, tmp_path, monkeypatch, capsys):
    def interrupted(*args):
        raise KeyboardInterrupt

    monkeypatch.setattr("builtins.input", interrupted)
    with pytest.raises(KeyboardInterrupt):
        robot(eye5dof, tmp_path).execute(maneuver.joint_names, maneuver.times_s, maneuver.q)
    assert "stop the robot" in capsys.readouterr().err
    assert (tmp_path / "out" / "maneuver_001.yaml").is_file()  # whole files, kept


def test_the_rig_files_of_the_hardware_doc_are_valid(tmp_path):
    """Every ```yaml rig block of docs/hardware.md loads, and its options fit the drivers."""
    import re
    from pathlib import Path

    from rcmcal_plugins import basler_camera

    from rcmcal.drivers.rig import load_rig
    from rcmcal.testing import registry_with

    doc = (Path(__file__).resolve().parents[2] / "docs" / "hardware.md").read_text()
    rigs = [b for b in re.findall(r"^```yaml\n(.*?)^```", doc, re.M | re.S) if "cameras:" in b]
    assert rigs
    registry = registry_with(manual_driver, basler_camera)
    for index, text in enumerate(rigs):
        for name in re.findall(r"camera_file:\s*(\S+)", text):
            (tmp_path / name).write_text("camera file stand-in\n")
        (tmp_path / f"rig{index}.yaml").write_text(text)
        rig = load_rig(tmp_path / f"rig{index}.yaml")
        driver = registry.robot_driver(rig.robot.driver)
        parse_options(driver.options, rig.robot.options, driver.name)
        assert set(rig.cameras) == {"xz", "xy"}
        for camera in rig.cameras.values():
            spec = registry.camera_driver(camera.driver)
            parse_options(spec.options, camera.options, spec.name)


def test_no_enter_within_the_timeout_is_one_line(eye5dof, maneuver, tmp_path, monkeypatch):
    import os

    read, write = os.pipe()  # a real descriptor that never becomes readable
    with os.fdopen(read) as stdin, os.fdopen(write, "w"):
        monkeypatch.setattr(sys, "stdin", stdin)
        driver = robot(eye5dof, tmp_path, timeout_s="0.05")
        with pytest.raises(RcmcalError, match=r"no Enter within 0.05 s") as info:
            driver.execute(maneuver.joint_names, maneuver.times_s, maneuver.q)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("stdin", ["", None], ids=["stdin-ended", "timeout"])
def test_a_failed_wait_leaves_no_files(eye5dof, maneuver, tmp_path, monkeypatch, stdin):
    """No Enter (stdin at its end, or the timeout): the maneuver's files and the folder the
    driver made are removed; files of earlier maneuvers stay."""
    if stdin is None:
        import os

        read, write = os.pipe()  # a terminal nobody types into
        monkeypatch.setattr(sys, "stdin", os.fdopen(read))
        given = {"timeout_s": "0.05"}
    else:
        monkeypatch.setattr(sys, "stdin", io.StringIO(stdin))
        given = {}
    with pytest.raises(RcmcalError):
        robot(eye5dof, tmp_path, **given).execute(
            maneuver.joint_names, maneuver.times_s, maneuver.q
        )
    assert not (tmp_path / "out").exists()
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "maneuver_001.csv").write_text("an earlier maneuver")
    with pytest.raises(RcmcalError):
        robot(eye5dof, tmp_path, **given).execute(
            maneuver.joint_names, maneuver.times_s, maneuver.q
        )
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["maneuver_001.csv"]
    if stdin is None:
        os.close(write)


def test_a_folder_that_cannot_be_written_is_refused_when_made(eye5dof, tmp_path):
    (tmp_path / "file").write_text("not a folder")
    with pytest.raises(RcmcalError) as info:
        ManualRobot(eye5dof, folder=str(tmp_path / "file" / "out"))
    assert "option folder" in str(info.value) and "\n" not in str(info.value)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]
