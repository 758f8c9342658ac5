"""A bag of several maneuvers: found from pauses in the images or the joint states, each measured,
never one RCM fitted through two of them (issue 30)."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from tests.ros.conftest import NEEDLE_LENGTH_MM, PIXEL_SIZE_MM

pytest.importorskip("rosbags")
pytest.importorskip("mcap_ros2")

from tests.ros.test_bags import IMAGE_DEF, JOINT_STATE_DEF, TOPIC, _frames  # noqa: E402

START_NS = 1_700_000_000 * 10**9
PERIOD_NS = 50_000_000  # 20 fps
PAUSE_NS = 3 * 10**9


def write_bag(path: Path, frames: list, frame_ns: list[int], joint_ns: list[int]) -> None:
    """An MCAP of mono8 ``frames`` at log times ``frame_ns`` and joint states at ``joint_ns``."""
    from mcap_ros2.writer import Writer

    def header(t: int) -> dict:
        return {"stamp": {"sec": t // 10**9, "nanosec": t % 10**9}, "frame_id": "cam_xz"}

    events = [(t, "image", image) for t, image in zip(frame_ns, frames)]
    events += [(t, "joints", k) for k, t in enumerate(joint_ns)]
    with path.open("wb") as stream:
        writer = Writer(stream)
        images = writer.register_msgdef("sensor_msgs/msg/Image", IMAGE_DEF)
        joints = writer.register_msgdef("sensor_msgs/msg/JointState", JOINT_STATE_DEF)
        for t, kind, item in sorted(events, key=lambda e: (e[0], e[1])):
            if kind == "image":
                h, w = item.shape[:2]
                msg = {"header": header(t), "height": h, "width": w, "encoding": "mono8",
                       "is_bigendian": 0, "step": w, "data": item.tobytes()}  # fmt: skip
                writer.write_message(TOPIC, images, msg, log_time=t, publish_time=t)
            else:
                msg = {"header": header(t), "name": ["j1"], "position": [0.01 * item],
                       "velocity": [], "effort": []}  # fmt: skip
                writer.write_message("/joint_states", joints, msg, log_time=t, publish_time=t)
        writer.finish()


def _gray(frames: list) -> list:
    return [f if f.ndim == 2 else cv2.cvtColor(f, cv2.COLOR_BGR2GRAY) for f in frames]


@pytest.fixture(scope="module")
def paused_bag(tmp_path_factory, maneuver_folder) -> Path:
    """The 40 frames as two maneuvers of 20, 3 s apart (same frames twice over: same RCM)."""
    frames = _gray(_frames(maneuver_folder))
    half = frames[::2]
    times = [START_NS + k * PERIOD_NS for k in range(len(half))]
    times += [times[-1] + PAUSE_NS + k * PERIOD_NS for k in range(len(half))]
    path = tmp_path_factory.mktemp("bags") / "two.mcap"
    write_bag(path, half + half, times, times)
    return path


def _run(cli, bag: Path, *extra):
    args = ["evaluate", bag, "--pixel-size-mm", PIXEL_SIZE_MM]
    return cli(*args, "--needle-length-mm", NEEDLE_LENGTH_MM, *extra, "--json")


def test_each_maneuver_is_measured(cli, paused_bag):
    r = _run(cli, paused_bag)
    assert r.code == 0, r.err
    doc = json.loads(r.out)
    first, second = doc["maneuvers"]
    assert [m["found_by"] for m in doc["maneuvers"]] == ["pauses in the images"] * 2
    assert first["frames"] == second["frames"] == 20
    assert first["end_s"] < second["start_s"]
    # the same frames twice: the same reading; one fit through both is never made
    assert first["rcm_to_tip_mm"] == pytest.approx(second["rcm_to_tip_mm"], abs=1e-9)
    assert first["joint_states"]["/joint_states"]["messages"] == 20
    assert doc["camera"] == {"source": "pixel_size", "from": None, "pixel_size_mm": PIXEL_SIZE_MM}
    r = _run(cli, paused_bag, "--maneuver", "2")
    assert r.code == 0, r.err
    one = json.loads(r.out)
    assert one["maneuver"] == 2 and one["frames"] == 20
    assert one["rcm_to_tip_mm"] == second["rcm_to_tip_mm"]
    assert one["start_s"] == pytest.approx(second["start_s"])


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--start-s", "0", "--end-s", "10"], "the window spans 2 maneuvers"),
        (["--maneuver", "3"], "holds 2 maneuver(s)"),
        (["--maneuver", "1", "--start-s", "0"], "not both"),
    ],
)
def test_a_choice_across_maneuvers_is_refused(cli, paused_bag, argv, message):
    r = _run(cli, paused_bag, *argv)
    assert r.code == 2 and len(r.err_lines) == 1, r.err
    assert message in r.err
    if "spans" in message or "holds" in message:
        assert "1 [0.000, " in r.err and "2 [" in r.err  # each one's window


def test_joint_state_pauses_split_a_continuous_image_stream(tmp_path):
    from rcmcal.ros.bag_maneuvers import find_maneuvers
    from rcmcal.ros.bags import Bag

    frames = [np.zeros((8, 8), np.uint8)] * 40
    frame_ns = [START_NS + k * PERIOD_NS for k in range(40)]
    joint_ns = frame_ns[:15] + frame_ns[25:]  # the robot pauses from frame 15 to 25
    path = tmp_path / "joints.mcap"
    write_bag(path, frames, frame_ns, joint_ns)
    with Bag(path) as bag:
        windows = find_maneuvers(bag, TOPIC)
    assert [w.found_by for w in windows] == ["pauses in the joint states"] * 2
    assert windows[0].start_s == 0.0
    assert windows[0].end_s == pytest.approx(24 * PERIOD_NS / 1e9, abs=1e-6)  # its last frame
    assert windows[1].start_s == pytest.approx(25 * PERIOD_NS / 1e9)
    assert not windows[0].overlaps(windows[1].start_s, windows[1].end_s)


def test_the_camera_used_is_named_and_a_weak_file_warns(cli, paused_bag, tmp_path):
    camera = tmp_path / "weak.yaml"
    camera.write_text(
        "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\n"
        "camera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n"
        "   data: [ 1500.0, 0.0, 320.0, 0.0, 1500.0, 240.0, 0.0, 0.0, 1.0 ]\n"
        f'pixel_size_mm: {PIXEL_SIZE_MM}\nlens_model: "pinhole"\nquality: "weak"\n'
    )
    args = ["evaluate", paused_bag, "--camera", camera, "--needle-length-mm", NEEDLE_LENGTH_MM]
    r = cli(*args, "--maneuver", "1", "--json")
    assert r.code == 0, r.err
    doc = json.loads(r.out)
    assert doc["camera"]["source"] == "file" and doc["camera"]["from"] == str(camera)
    assert doc["camera"]["K"][0][0] == 1500.0 and doc["camera"]["lens_model"] == "pinhole"
    assert any("quality: weak" in w for w in doc["warnings"])


def test_logged_windows_are_preferred_and_bad_ones_ignored(tmp_path):
    from mcap_ros2.writer import Writer

    from rcmcal.ros.bag_maneuvers import find_maneuvers
    from rcmcal.ros.bags import Bag

    path = tmp_path / "logged.mcap"
    frame_ns = [START_NS + k * PERIOD_NS for k in range(10)]
    write_bag(path, [np.zeros((8, 8), np.uint8)] * 10, frame_ns, [])
    estimates = [
        {"image_topic": TOPIC, "start_s": 0.0, "end_s": 0.2, "rcm_to_tip_mm": 17.0},
        {"image_topic": TOPIC, "start_s": 0.2, "end_s": 0.5},
        {"image_topic": TOPIC, "start_s": float("nan"), "end_s": 1.0},  # ignored
        {"image_topic": TOPIC, "start_s": True, "end_s": 1e300},  # ignored
        {"image_topic": "/other", "start_s": 0.0, "end_s": 0.5},  # another topic's
    ]
    with path.open("wb") as stream:  # the same frames, and the log's estimates
        writer = Writer(stream)
        images = writer.register_msgdef("sensor_msgs/msg/Image", IMAGE_DEF)
        strings = writer.register_msgdef("std_msgs/msg/String", "string data\n")
        for t in frame_ns:
            msg = {"header": {"stamp": {"sec": t // 10**9, "nanosec": t % 10**9}, "frame_id": ""},
                   "height": 8, "width": 8, "encoding": "mono8", "is_bigendian": 0, "step": 8,
                   "data": bytes(64)}  # fmt: skip
            writer.write_message(TOPIC, images, msg, log_time=t, publish_time=t)
        for doc in estimates:
            t = frame_ns[-1] + 1
            writer.write_message("/rcmcal/xz/rcm_estimate", strings, {"data": json.dumps(doc)},
                                 log_time=t, publish_time=t)  # fmt: skip
        writer.finish()
    with Bag(path) as bag:
        windows = find_maneuvers(bag, TOPIC)
    assert [(w.start_s, w.end_s) for w in windows] == [(0.0, 0.2), (0.2, 0.5)]
    assert windows[0].found_by == "the log's rcm_estimate"
    assert windows[0].estimate["rcm_to_tip_mm"] == 17.0


def test_the_text_output_has_a_line_per_maneuver(cli, paused_bag):
    args = ["evaluate", paused_bag, "--pixel-size-mm", PIXEL_SIZE_MM]
    r = cli(*args, "--needle-length-mm", NEEDLE_LENGTH_MM)
    assert r.code == 0, r.err
    lines = [line for line in r.out.splitlines() if line.startswith("maneuver ")]
    assert len(lines) == 2 and "mm" in lines[0] and "20 of 20 frames" in lines[1]
