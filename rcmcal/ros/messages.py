"""Standard ROS messages built from plain values, for a ``rosbags`` typestore (ROS 2 or ROS 1).

Each builder returns ``(msgtype, message)`` for :meth:`rcmcal.ros.bag_write.BagWriter.write`.
Units: SI (s, rad, m) as ROS; stamps in s of the log clock.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Sequence
from typing import Any

import numpy as np

IMAGE = "sensor_msgs/msg/Image"
COMPRESSED = "sensor_msgs/msg/CompressedImage"
JOINT_STATE = "sensor_msgs/msg/JointState"
TRAJECTORY = "trajectory_msgs/msg/JointTrajectory"
STRING = "std_msgs/msg/String"
POINT = "geometry_msgs/msg/PointStamped"
VECTOR = "geometry_msgs/msg/Vector3Stamped"


def _time(typestore: Any, name: str, seconds: float) -> Any:
    sec, nanosec = divmod(round(float(seconds) * 1e9), 10**9)
    return typestore.types[f"builtin_interfaces/msg/{name}"](sec=int(sec), nanosec=int(nanosec))


def header(typestore: Any, stamp_s: float, frame_id: str = "") -> Any:
    """A ``std_msgs/Header`` (ROS 1's ``seq`` 0)."""
    cls = typestore.types["std_msgs/msg/Header"]
    values: dict[str, Any] = {"stamp": _time(typestore, "Time", stamp_s), "frame_id": frame_id}
    if "seq" in {f.name for f in dataclasses.fields(cls)}:
        values["seq"] = 0
    return cls(**values)


def image(typestore: Any, frame: np.ndarray, stamp_s: float, frame_id: str = "") -> tuple[str, Any]:
    """A frame as a lossless ``sensor_msgs/Image`` (mono8, mono16 or bgr8)."""
    from rcmcal.ros.images import image_fields

    return IMAGE, typestore.types[IMAGE](
        header=header(typestore, stamp_s, frame_id), **image_fields(frame)
    )


def png_image(
    typestore: Any, data: np.ndarray, stamp_s: float, frame_id: str = ""
) -> tuple[str, Any]:
    """A ``sensor_msgs/CompressedImage`` of PNG bytes ``data`` (uint8;
    :func:`rcmcal.ros.images.png_bytes`)."""
    msg = typestore.types[COMPRESSED](
        header=header(typestore, stamp_s, frame_id), format="png", data=np.asarray(data, np.uint8)
    )
    return COMPRESSED, msg


def joint_state(
    typestore: Any, names: Sequence[str], positions: Sequence[float], stamp_s: float
) -> tuple[str, Any]:
    """A ``sensor_msgs/JointState`` of positions (rad or m)."""
    msg = typestore.types[JOINT_STATE](
        header=header(typestore, stamp_s),
        name=[str(n) for n in names],
        position=np.asarray(positions, float),
        velocity=np.zeros(0),
        effort=np.zeros(0),
    )
    return JOINT_STATE, msg


def joint_trajectory(
    typestore: Any, names: Sequence[str], times_s: np.ndarray, q: np.ndarray, stamp_s: float = 0.0
) -> tuple[str, Any]:
    """A ``trajectory_msgs/JointTrajectory``: ``q[k]`` (rad or m) at ``times_s[k]`` from the
    first sample."""
    point = typestore.types["trajectory_msgs/msg/JointTrajectoryPoint"]
    times = np.asarray(times_s, float)
    start = float(times[0]) if len(times) else 0.0
    empty = np.zeros(0)
    points = [
        point(
            positions=np.asarray(row, float),
            velocities=empty,
            accelerations=empty,
            effort=empty,
            time_from_start=_time(typestore, "Duration", t - start),
        )
        for t, row in zip(times, np.asarray(q, float))
    ]
    msg = typestore.types[TRAJECTORY](
        header=header(typestore, stamp_s), joint_names=[str(n) for n in names], points=points
    )
    return TRAJECTORY, msg


def text(typestore: Any, document: Any) -> tuple[str, Any]:
    """A ``std_msgs/String`` holding ``document`` as JSON (floats to the last bit)."""
    from rcmcal.documents import finite_or_none

    return STRING, typestore.types[STRING](data=json.dumps(finite_or_none(document)))


def point(typestore: Any, xyz: Sequence[float], stamp_s: float, frame_id: str) -> tuple[str, Any]:
    """A ``geometry_msgs/PointStamped`` (m)."""
    x, y, z = (float(v) for v in xyz)
    value = typestore.types["geometry_msgs/msg/Point"](x=x, y=y, z=z)
    return POINT, typestore.types[POINT](header=header(typestore, stamp_s, frame_id), point=value)


def vector(typestore: Any, xyz: Sequence[float], stamp_s: float, frame_id: str) -> tuple[str, Any]:
    """A ``geometry_msgs/Vector3Stamped``."""
    x, y, z = (float(v) for v in xyz)
    value = typestore.types["geometry_msgs/msg/Vector3"](x=x, y=y, z=z)
    return VECTOR, typestore.types[VECTOR](
        header=header(typestore, stamp_s, frame_id), vector=value
    )
