"""``rcmcal evaluate BAG``: each maneuver's frames read from a bag's image topic.

The maneuvers of ``image_topic`` (``sensor_msgs/Image`` or ``CompressedImage``) are found
(:mod:`rcmcal.ros.bag_maneuvers`: rcmcal's log topics, else pauses in the images or the joint
states). Each maneuver's frames, in log-time order within its window (s from the bag's first
message), are measured one at a time exactly as the same frames in a folder
(:class:`~rcmcal.vision.evaluate.FrameEvaluator`): the result is the folder's. Several
maneuvers give ``{maneuvers: [...]}``; ``maneuver`` picks one; an explicit window
``[start_s, end_s)`` must lie within one. ``camera_info_topic`` gives K and the distortion (the
first ``CameraInfo``, REP 104); the scale is still ``pixel_size_mm`` or the camera file;
``camera`` in the result names what was used. The joint states the bag holds in the same window
(every ``sensor_msgs/JointState`` topic) are summarised under ``joint_states`` (rad or m per
joint), the frames' header stamps (s) under ``stamps_s``. The uncertainty budget is the
folder's (:mod:`rcmcal.vision.measurement_budget`), its ``pixel_size`` component included: a
hand-given ``pixel_size_mm`` counts its relative sigma ``pixel_size_rel_std`` (``evaluate``'s
``--pixel-size-std-pct``, 0.5 % unless stated), by the folder's rule.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Iterator, Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from rcmcal.errors import RcmcalError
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


def camera_summary(
    camera: CameraModel | None, source: str, where: str | None, pixel_size_mm: float | None
) -> dict[str, Any]:
    """What the frames were measured through: ``source`` (``file``, ``camera_info_topic`` or
    ``pixel_size``), where from, the lens model, K and the distortion (px), the pixel size (mm)."""
    doc: dict[str, Any] = {"source": source, "from": where, "pixel_size_mm": pixel_size_mm}
    if camera is not None:
        doc.update(
            K=camera.K.tolist(),
            dist_coeffs=camera.dist.tolist(),
            lens_model=camera.lens_model,
            quality=camera.quality,
            plane_pose=camera.has_plane,
        )
    return doc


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
    maneuver: int | None = None,
    pixel_size_rel_std: float | None = None,
    **settings: Any,
) -> dict[str, Any]:
    """The ``rcmcal evaluate`` result of a bag's image topic (see the module docstring);
    ``pixel_size_rel_std``: the relative sigma of ``pixel_size_mm`` when it is hand-given
    (None: exact; ignored without a pixel size, as a folder's); ``settings``:
    :class:`~rcmcal.vision.evaluate.FrameEvaluator`'s other arguments (``needle_diameter_mm``,
    ``hub_diameter_mm``, ``follow``).

    The maneuvers of the topic are found (:mod:`rcmcal.ros.bag_maneuvers`); one RCM is never
    fitted through two of them: ``maneuver`` (1-based) picks one, a window
    (``start_s``, ``end_s``) must lie in one, and otherwise each is measured:
    ``{maneuvers: [...]}`` when there are several."""
    from rcmcal.ros.bag_maneuvers import describe, find_maneuvers
    from rcmcal.ros.log_frames import note_frames, refuse_unlogged

    if start_s is not None and end_s is not None and end_s <= start_s:
        raise BagError(f"--end-s {end_s:g} must come after --start-s {start_s:g}")
    if maneuver is not None and (start_s is not None or end_s is not None):
        raise BagError("give --maneuver K or --start-s/--end-s, not both")
    with Bag(path) as bag:
        topic = image_topic_of(bag, image_topic)
        source = ("file", camera.source) if camera is not None else ("pixel_size", None)
        if camera is None and camera_info_topic:
            camera = bag_camera_model(bag, camera_info_topic, pixel_size_mm)
            source = ("camera_info_topic", camera_info_topic)
        windows = find_maneuvers(bag, topic)
        listed = describe(windows)
        spanned: list = []
        if maneuver is not None:
            if not 1 <= maneuver <= len(windows):
                raise BagError(
                    f"--maneuver {maneuver}: bag {bag.path} holds {len(windows)} maneuver(s) on "
                    f"{topic}" + (f": {listed}" if windows else "")
                )
            chosen = [windows[maneuver - 1]]
        elif start_s is not None or end_s is not None:
            spanned = [w for w in windows if w.overlaps(start_s, end_s)]
            if len(spanned) > 1:
                raise BagError(
                    f"the window spans {len(spanned)} maneuvers of {topic} "
                    f"({describe(spanned)}): give --maneuver K or a window inside one"
                )
            chosen = []
        else:
            chosen = windows
        if pixel_size_mm is not None and pixel_size_rel_std is not None:
            settings = {**settings, "pixel_size_rel_std": pixel_size_rel_std}
        context = (bag, topic, camera, segmenter, needle_length_mm, pixel_size_mm, settings)
        if not chosen:  # an explicit window (inside one maneuver at most)
            for window in spanned:  # a maneuver whose frames the log thinned: said so
                refuse_unlogged(window.number, topic, window.estimate)
            result = _measure(*context, start_s, end_s)
            for window in spanned:
                note_frames(result, window.number, window.estimate)
        else:
            results = []
            for window in chosen:
                refuse_unlogged(window.number, topic, window.estimate)
                try:
                    one = _measure(*context, window.start_s, window.end_s)
                except RcmcalError as exc:
                    raise BagError(
                        f"bag {bag.path} holds {len(windows)} maneuver(s) on {topic} ({listed}); "
                        f"maneuver {window.number} cannot be measured ({exc}): pick another "
                        "with --maneuver K"
                    ) from None
                one.update(window.to_json())
                note_frames(one, window.number, window.estimate)
                if window.estimate is not None:
                    one["log_estimate"] = window.estimate
                results.append(one)
            result = results[0] if len(results) == 1 else {"maneuvers": results}
        result["maneuvers_found"] = [w.to_json() for w in windows]
    result["camera"] = camera_summary(camera, source[0], source[1], pixel_size_mm)
    result["bag"] = {
        "path": str(path),
        "image_topic": topic,
        "camera_info_topic": camera_info_topic,
        "start_s": start_s,
        "end_s": end_s,
        "maneuver": maneuver,
        **({"stamps_s": result.pop("stamps_s")} if "stamps_s" in result else {}),
    }
    if "maneuvers" in result:
        result["warnings"] = sorted({w for m in result["maneuvers"] for w in m["warnings"]})
    return result


def _measure(
    bag: Bag,
    topic: str,
    camera: CameraModel | None,
    segmenter: Segmenter,
    needle_length_mm: float,
    pixel_size_mm: float | None,
    settings: dict[str, Any],
    start_s: float | None,
    end_s: float | None,
) -> dict[str, Any]:
    """One window's frames measured as a folder's; its joint states and frame stamps (s)."""
    from rcmcal.vision.evaluate import FrameEvaluator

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
    result["stamps_s"] = stamps
    return result
