"""``rcmcal evaluate BAG --camera A --side-topic TOPIC --side-camera B``: the plane camera's
image topic measured on the plane at the needle's depth that the side camera's topic (in the
same bag, or in the bag ``--side`` names) sees, as the calibration loop measures it
(:mod:`rcmcal.vision.side_camera`). Frames pair by their header stamps when every frame of both
topics carries one, otherwise by order."""

from __future__ import annotations

import contextlib
import os
from typing import Any

from rcmcal.ros.bag_evaluate import bag_frames, image_topic_of
from rcmcal.ros.bags import Bag, BagError
from rcmcal.vision.camera_model import CameraModel


def _read(bag: Bag, topic: str | None, evaluator: Any, start_s: Any, end_s: Any):
    """(the topic, its header stamps) with every frame added to ``evaluator``."""
    name = image_topic_of(bag, topic)
    stamps = []
    for stamp, image in bag_frames(bag, name, start_s, end_s):
        evaluator.add(image)
        stamps.append(stamp)
    if not stamps:
        raise BagError(f"bag {bag.path}: topic {name} holds no frame in the window")
    return name, stamps


def evaluate_bag_side(
    path: str | os.PathLike,
    image_topic: str | None,
    side_topic: str,
    *,
    segmenter: Any,
    camera: CameraModel,
    side_camera: CameraModel,
    needle_length_mm: float,
    side_path: str | os.PathLike | None = None,
    start_s: float | None = None,
    end_s: float | None = None,
    **settings: Any,
) -> dict[str, Any]:
    """The result with ``depth_correction`` and ``side`` (see the module docstring);
    ``settings``: :class:`~rcmcal.vision.evaluate.FrameEvaluator`'s (``needle_diameter_mm``,
    ``hub_diameter_mm``, ``follow``)."""
    from rcmcal.vision.evaluate import FrameEvaluator
    from rcmcal.vision.side_camera import (
        check_side_models,
        match_frames,
        side_entry,
        side_offset,
    )

    check_side_models(camera, side_camera, "--camera", "--side-camera")
    side_settings = {"follow": settings.get("follow", True)}
    plane = FrameEvaluator(None, needle_length_mm, segmenter, camera, **settings)
    side = FrameEvaluator(None, needle_length_mm, segmenter, side_camera, **side_settings)
    try:
        with contextlib.ExitStack() as stack:
            bag = stack.enter_context(Bag(path))
            other = bag if side_path is None else stack.enter_context(Bag(side_path))
            topic, stamps = _read(bag, image_topic, plane, start_s, end_s)
            s_topic, s_stamps = _read(other, side_topic, side, start_s, end_s)
        plane_obs, side_obs = plane.observations(), side.observations()
        both = all(s is not None for s in stamps + s_stamps)
        pairs, pairing, unmatched = match_frames(
            stamps if both else None, s_stamps if both else None, len(plane_obs), len(side_obs)
        )
        offset = side_offset(plane_obs, camera, side_obs, side_camera, pairs, s_topic, pairing)
        result = plane.result(offset)
    finally:
        plane.close()
        side.close()
    if unmatched:
        result["warnings"].append(
            f"{unmatched} of {len(plane_obs)} frames have no side frame within half a frame "
            "interval; the depth is measured on the other pairs"
        )
    source = f"{side_path or path}:{s_topic}"
    result["side"] = side_entry(source, pairing, len(pairs), unmatched, len(side_obs))
    result["bag"] = {
        "path": str(path),
        "image_topic": topic,
        "side_topic": s_topic,
        "stamps_s": stamps,
        "side_stamps_s": s_stamps,
    }
    return result
