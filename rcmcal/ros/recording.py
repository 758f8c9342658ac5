"""Bags of what rcmcal grabs or commands: ``record --format mcap`` and ``trajectory --format
mcap|bag``.

:func:`record_bag` writes a camera's frames as lossless ``sensor_msgs/Image`` messages (mono8,
mono16 or bgr8) on ``topic``, header stamps the camera's clock (else the host's wall clock), and
what was recorded as one ``std_msgs/String`` (JSON) on ``/rcmcal/record``: all or nothing.
:func:`write_trajectory` writes a maneuver as one ``trajectory_msgs/JointTrajectory`` (rad or m,
``time_from_start`` from the first sample), ROS 2 MCAP or ROS 1 bag.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Sequence

import numpy as np

from rcmcal.drivers.frames import CameraDriver, Frame
from rcmcal.drivers.record import capture_frames
from rcmcal.ros import messages
from rcmcal.ros.bag_write import BagWriter

DEFAULT_IMAGE_TOPIC = "/rcmcal/image_raw"
DEFAULT_TRAJECTORY_TOPIC = "/joint_trajectory_controller/joint_trajectory"


def record_bag(
    camera: CameraDriver,
    frames: int,
    output: str | os.PathLike,
    progress: Callable[[int, int], None] | None = None,
    describe: dict | None = None,
    topic: str = DEFAULT_IMAGE_TOPIC,
) -> dict:
    """Record the first ``frames`` frames of ``camera`` (opened and closed here) into the MCAP
    file ``output``; the document of what was written (as ``frames.json``'s)."""
    writer = BagWriter(output, "mcap")

    def write(index: int, frame: Frame) -> dict:
        stamp = frame.camera_time_s if frame.camera_time_s is not None else time.time()
        writer.write(topic, *messages.image(writer.typestore, frame.image, stamp), time.time_ns())
        return {**frame.metadata(), "index": index, "stamp_s": stamp}

    try:
        camera.open()
        try:
            rows = capture_frames(camera, frames, write, progress)
        finally:
            camera.close()
        document = {**(describe or {}), "topic": topic, "frames": rows}
        writer.write("/rcmcal/record", *messages.text(writer.typestore, document), time.time_ns())
    except BaseException:
        writer.discard()
        raise
    writer.close()
    return document


def write_trajectory(
    output: str | os.PathLike,
    fmt: str,
    joint_names: Sequence[str],
    times_s: np.ndarray,
    q: np.ndarray,
    topic: str = DEFAULT_TRAJECTORY_TOPIC,
) -> None:
    """One maneuver as a ``JointTrajectory`` in a bag (``fmt``: ``mcap`` ROS 2, ``bag`` ROS 1)."""
    writer = BagWriter(output, fmt)
    try:
        now = time.time()
        built = messages.joint_trajectory(writer.typestore, joint_names, times_s, q, now)
        writer.write(topic, *built, round(now * 1e9))
    except BaseException:
        writer.discard()
        raise
    writer.close()
