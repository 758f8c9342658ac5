"""``rcmcal evaluate BAG``: one maneuver's frames read from a bag's image topic.

The frames of ``image_topic`` (``sensor_msgs/Image`` or ``CompressedImage``), in log-time
order within ``[start_s, end_s)`` s of the bag's first message, are measured one at a time
exactly as the same frames in a folder (:class:`~rcmcal.vision.evaluate.FrameEvaluator`): the
result is the folder's. ``camera_info_topic`` gives K and the distortion (the first
``CameraInfo``, REP 104); the scale is still ``pixel_size_mm`` or the camera file. The joint
states the bag holds in the same window (every ``sensor_msgs/JointState`` topic) are
summarised under ``joint_states`` (rad or m per joint), the frames' header stamps (s) under
``bag.stamps_s``.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Iterator, Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from rcmcal.ros.bags import Bag, BagError
from rcmcal.ros.images import decode_compressed, decode_raw_image, stamp_s

if TYPE_CHECKING:
    from rcmcal.vision.camera_model import CameraModel
    from rcmcal.vision.segment import Segmenter

IMAGE = "sensor_msgs/msg/Image"
COMPRESSED = "sensor_msgs/msg/CompressedImage"
CAMERA_INFO = "sensor_msgs/msg/CameraInfo"
JOINT_STATE = "sensor_msgs/msg/JointState"


def fields(msg: Any) -> Mapping[str, Any]:
    """A bag's message object as a mapping of its fields (one level)."""
    if isinstance(msg, Mapping):
        return msg
    return {f.name: getattr(msg, f.name) for f in dataclasses.fields(msg)}


def image_topic_of(bag: Bag, topic: str | None) -> str:
    """``topic``, checked to be an image topic of the bag; None: the bag's only one."""
    images = sorted(t for t, kind in bag.topics.items() if kind in (IMAGE, COMPRESSED))
    if topic is None:
        if len(images) != 1:
            found = ", ".join(images) or "none"
            raise BagError(f"bag {bag.path}: give --image-topic (image topics: {found})")
        return images[0]
    if topic not in bag.topics:
        raise BagError(
            f"bag {bag.path} has no topic {topic} (image topics: {', '.join(images) or 'none'})"
        )
    if topic not in images:
        raise BagError(f"bag {bag.path}: topic {topic} holds {bag.topics[topic]}, not images")
    return topic


def bag_frames(
    bag: Bag, topic: str, start_s: float | None = None, end_s: float | None = None
) -> Iterator[tuple[float | None, np.ndarray]]:
    """(header stamp in s, frame) of the image topic, in log-time order."""
    for message in bag.messages([topic], start_s, end_s):
        content = fields(message.msg)
        where = f"bag {bag.path.name} topic {topic}"
        if message.msgtype == COMPRESSED:
            image = decode_compressed(content, where)
        else:
            image = decode_raw_image(content, where)
        yield stamp_s(content.get("header")), image


def bag_camera_model(bag: Bag, topic: str, pixel_size_mm: float | None) -> CameraModel:
    """The first ``CameraInfo`` of ``topic`` as a camera (no plane pose; ``pixel_size_mm``)."""
    from rcmcal.ros.camera_info import camera_model_from_info

    if bag.topics.get(topic) != CAMERA_INFO:
        raise BagError(f"bag {bag.path}: --camera-info-topic {topic} holds no CameraInfo")
    for message in bag.messages([topic]):
        return camera_model_from_info(
            message.msg, f"bag {bag.path.name} topic {topic}", pixel_size_mm
        )
    raise BagError(f"bag {bag.path}: topic {topic} holds no message")


def joint_states(bag: Bag, start_s: float | None, end_s: float | None) -> dict[str, Any]:
    """Per ``JointState`` topic: messages, joint names, first and last stamp (s), each
    joint's smallest and largest position (rad or m) within the window."""
    summary: dict[str, Any] = {}
    topics = [t for t, kind in bag.topics.items() if kind == JOINT_STATE]
    for message in bag.messages(topics, start_s, end_s):
        content = fields(message.msg)
        names = [str(n) for n in content.get("name", [])]
        positions = np.asarray(content.get("position", []), float)
        entry = summary.setdefault(
            message.topic, {"messages": 0, "names": [], "first_stamp_s": None, "range": {}}
        )
        entry["messages"] += 1
        stamp = stamp_s(content.get("header"))
        entry["first_stamp_s"] = (
            entry["first_stamp_s"] if entry["first_stamp_s"] is not None else stamp
        )
        entry["last_stamp_s"] = stamp
        for name, value in zip(names, positions):
            if name not in entry["range"]:
                entry["names"].append(name)
                entry["range"][name] = [float(value), float(value)]
            low, high = entry["range"][name]
            entry["range"][name] = [min(low, float(value)), max(high, float(value))]
    return summary


def evaluate_bag(
    path: str | os.PathLike,
    image_topic: str | None = None,
    *,
    segmenter: Segmenter,
    needle_length_mm: float,
    pixel_size_mm: float | None = None,
    camera: CameraModel | None = None,
    camera_info_topic: str | None = None,
    start_s: float | None = None,
    end_s: float | None = None,
    **settings: Any,
) -> dict[str, Any]:
    """The ``rcmcal evaluate`` result of a bag's image topic (see the module docstring);
    ``settings``: :class:`~rcmcal.vision.evaluate.FrameEvaluator`'s other arguments
    (``needle_diameter_mm``, ``hub_diameter_mm``, ``follow``)."""
    from rcmcal.vision.evaluate import FrameEvaluator

    if start_s is not None and end_s is not None and end_s <= start_s:
        raise BagError(f"--end-s {end_s:g} must come after --start-s {start_s:g}")
    with Bag(path) as bag:
        topic = image_topic_of(bag, image_topic)
        if camera is None and camera_info_topic:
            camera = bag_camera_model(bag, camera_info_topic, pixel_size_mm)
        evaluator = FrameEvaluator(pixel_size_mm, needle_length_mm, segmenter, camera, **settings)
        stamps: list[float | None] = []
        try:
            for stamp, image in bag_frames(bag, topic, start_s, end_s):
                evaluator.add(image)
                stamps.append(stamp)
            if not stamps:
                raise BagError(f"bag {bag.path}: topic {topic} holds no frame in the window")
            result = evaluator.result()
        finally:
            evaluator.close()
        result["joint_states"] = joint_states(bag, start_s, end_s)
    result["bag"] = {
        "path": str(path),
        "image_topic": topic,
        "camera_info_topic": camera_info_topic,
        "start_s": start_s,
        "end_s": end_s,
        "stamps_s": stamps,
    }
    return result
