"""``record --format mcap`` and ``trajectory --format mcap|bag``: bags that other readers open
and that rcmcal reads back as it wrote them."""

from __future__ import annotations

import csv
import io
import json

import cv2
import numpy as np
import pytest

from tests.ros.conftest import NEEDLE_LENGTH_MM, PIXEL_SIZE_MM
from tests.ros.test_session_log import read_log

pytest.importorskip("rosbags")
pytest.importorskip("mcap_ros2")


def test_record_writes_an_mcap_that_evaluates_like_the_folder(cli, tmp_path, maneuver_folder):
    out = tmp_path / "recording.mcap"
    source = f"source={maneuver_folder}/frame_%04d.png"
    result = cli(
        "record",
        "--camera-driver",
        "opencv",
        "--camera-option",
        source,
        "--frames",
        "40",
        "--format",
        "mcap",
        "-o",
        out,
    )
    assert result.code == 0, result.err
    images = read_log(out)["/rcmcal/image_raw"]
    assert len(images) == 40 and images[0][0] == "sensor_msgs/msg/Image"
    first = images[0][1]
    expected = cv2.imread(str(maneuver_folder / "frame_0000.png"), cv2.IMREAD_UNCHANGED)
    got = np.frombuffer(bytes(first.data), np.uint8).reshape(first.height, first.width)
    assert first.encoding == "mono8" and np.array_equal(got, expected)
    args = ["--pixel-size-mm", PIXEL_SIZE_MM, "--needle-length-mm", NEEDLE_LENGTH_MM, "--json"]
    from_bag = json.loads(cli("evaluate", out, *args).out)
    from_folder = json.loads(cli("evaluate", maneuver_folder, *args).out)
    assert abs(from_bag["rcm_to_tip_mm"] - from_folder["rcm_to_tip_mm"]) < 1e-6


def test_a_failed_recording_leaves_no_bag(cli, tmp_path, maneuver_folder):
    out = tmp_path / "recording.mcap"
    source = f"source={maneuver_folder}/frame_%04d.png"
    result = cli(
        "record",
        "--camera-driver",
        "opencv",
        "--camera-option",
        source,
        "--frames",
        "500",
        "--format",
        "mcap",
        "-o",
        out,
    )  # the folder holds 40
    assert result.code == 2 and "stopped after 40 of 500 frames" in result.err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("fmt", ["mcap", "bag"])
def test_the_trajectory_as_a_bag_matches_the_csv(cli, tmp_path, fmt):
    from rcmcal.ros.bags import Bag

    table = cli("trajectory", "eye5dof", "--plane", "xz")
    rows = list(csv.reader(io.StringIO(table.out)))
    out = tmp_path / f"maneuver.{fmt}"
    result = cli("trajectory", "eye5dof", "--plane", "xz", "--format", fmt, "-o", out)
    assert result.code == 0, result.err
    with Bag(out) as bag:
        (message,) = list(bag.messages(["/joint_trajectory_controller/joint_trajectory"]))
    msg = message.msg
    assert message.msgtype == "trajectory_msgs/msg/JointTrajectory"
    # the CSV's columns name each joint with its unit (issue 35): x_m, theta2_rad, ...
    assert [f"{n}_{'rad' if n.startswith('theta') else 'm'}" for n in msg.joint_names] == rows[0][
        2:
    ]
    q = np.array([[float(v) for v in row[2:]] for row in rows[1:]])
    positions = np.array([p.positions for p in msg.points])
    assert np.array_equal(positions, q)
    times = [p.time_from_start.sec + 1e-9 * p.time_from_start.nanosec for p in msg.points]
    assert times == pytest.approx([float(row[0]) for row in rows[1:]], abs=1e-6)
    if fmt == "mcap":  # and the independent reader opens it
        assert (
            read_log(out)["/joint_trajectory_controller/joint_trajectory"][0][0] == message.msgtype
        )


def test_a_bag_format_needs_an_output(cli):
    result = cli("trajectory", "eye5dof", "--plane", "xz", "--format", "mcap")
    assert result.code == 2 and "give -o FILE" in result.err
