"""``rcmcal evaluate BAG``: a ROS 1 bag, a ROS 2 sqlite3 bag and MCAP files evaluate exactly
like the same frames in a folder. The MCAP files are written by ``mcap-ros2-support`` (an
implementation independent of the ``rosbags`` reader), the ROS 1 and sqlite3 bags by
``rosbags``."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from tests.ros.conftest import NEEDLE_LENGTH_MM, PIXEL_SIZE_MM

pytest.importorskip("rosbags")

TOPIC = "/cam_xz/image_raw"
START_NS = 1_700_000_000 * 10**9
PERIOD_NS = 50_000_000  # 20 fps

TIME = "int32 sec\nuint32 nanosec\n"
HEADER = "builtin_interfaces/Time stamp\nstring frame_id\n"
SEP = "=" * 80 + "\n"
IMAGE_DEF = (
    "std_msgs/Header header\nuint32 height\nuint32 width\nstring encoding\nuint8 is_bigendian\n"
    f"uint32 step\nuint8[] data\n{SEP}MSG: std_msgs/Header\n{HEADER}{SEP}"
    f"MSG: builtin_interfaces/Time\n{TIME}"
)
COMPRESSED_DEF = (
    f"std_msgs/Header header\nstring format\nuint8[] data\n{SEP}MSG: std_msgs/Header\n{HEADER}"
    f"{SEP}MSG: builtin_interfaces/Time\n{TIME}"
)
JOINT_STATE_DEF = (
    "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\n"
    f"float64[] effort\n{SEP}MSG: std_msgs/Header\n{HEADER}{SEP}MSG: builtin_interfaces/Time\n{TIME}"
)


def _frames(folder: Path) -> list[np.ndarray]:
    return [cv2.imread(str(p), cv2.IMREAD_UNCHANGED) for p in sorted(folder.glob("frame_*.png"))]


def _stamp(k: int) -> dict:
    t = START_NS + k * PERIOD_NS
    return {"sec": t // 10**9, "nanosec": t % 10**9}


def write_mcap_ros2(path: Path, frames: list[np.ndarray], compressed: bool = False) -> None:
    """An MCAP file of ``frames`` (and joint states) through mcap-ros2-support."""
    from mcap_ros2.writer import Writer

    with path.open("wb") as stream:
        writer = Writer(stream)
        kind = "sensor_msgs/msg/CompressedImage" if compressed else "sensor_msgs/msg/Image"
        schema = writer.register_msgdef(kind, COMPRESSED_DEF if compressed else IMAGE_DEF)
        joints = writer.register_msgdef("sensor_msgs/msg/JointState", JOINT_STATE_DEF)
        for k, image in enumerate(frames):
            header = {"stamp": _stamp(k), "frame_id": "cam_xz"}
            if compressed:
                data = cv2.imencode(".png", image)[1].tobytes()
                msg = {"header": header, "format": "png", "data": data}
            else:
                h, w = image.shape[:2]
                msg = {
                    "header": header,
                    "height": h,
                    "width": w,
                    "encoding": "mono8",
                    "is_bigendian": 0,
                    "step": w,
                    "data": image.tobytes(),
                }
            time = START_NS + k * PERIOD_NS
            topic = TOPIC.replace("image_raw", "image_raw/compressed") if compressed else TOPIC
            writer.write_message(topic, schema, msg, log_time=time, publish_time=time)
            state = {
                "header": header,
                "name": ["j1", "j2"],
                "position": [0.01 * k, -0.5],
                "velocity": [],
                "effort": [],
            }
            writer.write_message("/joint_states", joints, state, log_time=time, publish_time=time)
        writer.finish()


def write_rosbags(path: Path, frames: list[np.ndarray], ros1: bool) -> None:
    """A ROS 1 bag or a ROS 2 sqlite3 bag of ``frames`` through rosbags."""
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    Image, Header = store.types["sensor_msgs/msg/Image"], store.types["std_msgs/msg/Header"]
    Time = store.types["builtin_interfaces/msg/Time"]
    if ros1:
        from rosbags.rosbag1 import Writer

        writer = Writer(path)
    else:
        from rosbags.rosbag2 import Writer

        writer = Writer(path, version=9)
    with writer:
        connection = writer.add_connection(TOPIC, "sensor_msgs/msg/Image", typestore=store)
        for k, image in enumerate(frames):
            extra = {"seq": k} if ros1 else {}
            header = Header(stamp=Time(**_stamp(k)), frame_id="cam_xz", **extra)
            h, w = image.shape[:2]
            msg = Image(
                header=header,
                height=h,
                width=w,
                encoding="mono8",
                is_bigendian=0,
                step=w,
                data=np.frombuffer(image.tobytes(), np.uint8),
            )
            raw = (
                store.serialize_ros1(msg, Image.__msgtype__)
                if ros1
                else store.serialize_cdr(msg, Image.__msgtype__)
            )
            writer.write(connection, START_NS + k * PERIOD_NS, raw)


def _evaluate(cli, source: Path, *extra: str) -> dict:
    args = ["evaluate", source, "--pixel-size-mm", PIXEL_SIZE_MM]
    result = cli(*args, "--needle-length-mm", NEEDLE_LENGTH_MM, *extra, "--json")
    assert result.code == 0, result.err
    return json.loads(result.out)


@pytest.fixture(scope="module")
def folder_result(maneuver_folder: Path) -> dict:
    from rcmcal_plugins.opencv_segmenter import OpenCVSegmenter

    from rcmcal.vision.evaluate import evaluate_folder

    return evaluate_folder(
        maneuver_folder, PIXEL_SIZE_MM, NEEDLE_LENGTH_MM, segmenter=OpenCVSegmenter()
    )


def _same(bag: dict, folder: dict) -> None:
    assert bag["frames"] == folder["frames"] and bag["frames_used"] == folder["frames_used"]
    assert abs(bag["rcm_to_tip_mm"] - folder["rcm_to_tip_mm"]) < 1e-6
    assert abs(bag["deviation_deg"] - folder["deviation_deg"]) < 1e-6


@pytest.mark.parametrize("kind", ["mcap", "mcap-compressed", "ros1", "sqlite3"])
def test_a_bag_evaluates_like_the_folder(cli, tmp_path, maneuver_folder, folder_result, kind):
    frames = _frames(maneuver_folder)
    topic = TOPIC
    if kind.startswith("mcap"):
        bag = tmp_path / "maneuver.mcap"
        write_mcap_ros2(bag, frames, compressed=kind == "mcap-compressed")
        topic = TOPIC + "/compressed" if kind == "mcap-compressed" else TOPIC
    elif kind == "ros1":
        bag = tmp_path / "maneuver.bag"
        write_rosbags(bag, frames, ros1=True)
    else:
        bag = tmp_path / "maneuver"
        write_rosbags(bag, frames, ros1=False)
    doc = _evaluate(cli, bag, "--image-topic", topic)
    _same(doc, folder_result)
    assert doc["bag"]["image_topic"] == topic
    stamps = doc["bag"]["stamps_s"]
    assert len(stamps) == len(frames) and stamps[1] - stamps[0] == pytest.approx(0.05)
    if kind.startswith("mcap"):  # the joint states beside the images reach the report
        states = doc["joint_states"]["/joint_states"]
        assert states["messages"] == len(frames) and states["names"] == ["j1", "j2"]
        assert states["range"]["j1"] == pytest.approx([0.0, 0.01 * (len(frames) - 1)])


def test_the_window_counts_from_the_first_message(cli, tmp_path, maneuver_folder):
    bag = tmp_path / "maneuver.mcap"
    write_mcap_ros2(bag, _frames(maneuver_folder))
    doc = _evaluate(cli, bag, "--image-topic", TOPIC, "--start-s", "0.5", "--end-s", "1.5")
    assert doc["frames"] == 20  # frames 10 ... 29 at 20 fps
    assert doc["bag"]["stamps_s"][0] == pytest.approx(START_NS / 1e9 + 0.5)


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--image-topic", "/nope"], "has no topic /nope (image topics: /cam_xz/image_raw)"),
        (["--image-topic", "/joint_states"], "holds sensor_msgs/msg/JointState, not images"),
        (["--image-topic", TOPIC, "--start-s", "100"], "holds no frame in the window"),
        (["--image-topic", TOPIC, "--start-s", "2", "--end-s", "1"], "must come after"),
        (["--camera-info-topic", "/joint_states"], "holds no CameraInfo"),
    ],
)
def test_bad_bag_requests_are_one_line(cli, tmp_path, maneuver_folder, argv, message):
    bag = tmp_path / "maneuver.mcap"
    write_mcap_ros2(bag, _frames(maneuver_folder)[:3])
    args = ["evaluate", bag, "--pixel-size-mm", PIXEL_SIZE_MM, "--needle-length-mm", "35"]
    result = cli(*args, *argv)
    assert result.code == 2 and len(result.err_lines) == 1, result.err
    assert message in result.err


def test_a_file_that_is_no_bag_is_one_line(cli, tmp_path):
    bag = tmp_path / "broken.mcap"
    bag.write_bytes(b"not an mcap file at all")
    result = cli("evaluate", bag, "--pixel-size-mm", "0.1", "--needle-length-mm", "35")
    assert result.code == 2 and len(result.err_lines) == 1 and "cannot be read" in result.err
