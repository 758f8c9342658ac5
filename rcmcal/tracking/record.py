"""Recording a maneuver's tracker poses into a pose file that ``rcmcal evaluate --poses`` reads.

Two ways to move the robot while the tracker tracks (``rcmcal record --tracker-driver``):

- :func:`record_maneuver`: rcmcal drives it: the tracker starts, the robot driver executes one
  plane's pivot maneuver (the protocol's), the tracker stops;
- :func:`record_for`: the lab drives it (its own controller plays ``rcmcal trajectory``'s
  file): the tracker tracks for a given duration (seconds).

The poses are written by :func:`write_pose_csv` as NDI Track's CSV export (the layout
:mod:`rcmcal.tracking.pose_csv` reads): a header row ``Tool, Frame, Time_s, State, Tx, Ty,
Tz, Q0, Qx, Qy, Qz``, then one row per tracked pose: the tool's name, the pose's index, its
time (seconds), ``OK``, the marker's translation in the tracker frame (mm) and its rotation as
a unit quaternion (w first). A tracker that keeps no clock (the simulated one) gets the
maneuver's duration spread evenly over its poses. The file is written atomically.
"""

from __future__ import annotations

import io
import math
import os
import re
import time
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from rcmcal.contracts import PoseSeries, TrackingError
from rcmcal.files import atomic_write_text

if TYPE_CHECKING:
    from rcmcal.contracts import RobotDriver, TrackerDriver
    from rcmcal.robot.rcm import Maneuver

#: The CSV's columns (NDI Track's names; translation in mm, time in seconds).
COLUMNS = ("Tool", "Frame", "Time_s", "State", "Tx", "Ty", "Tz", "Q0", "Qx", "Qy", "Qz")
#: Longest recording by duration (seconds): an hour, far beyond any maneuver (a typo otherwise).
MAX_DURATION_S = 3600.0
#: How often :func:`record_for` wakes while it waits (seconds): Ctrl-C is answered this fast.
POLL_S = 0.05


def record_maneuver(tracker: TrackerDriver, robot: RobotDriver, maneuver: Maneuver) -> PoseSeries:
    """The poses ``tracker`` tracked while ``robot`` executed ``maneuver`` (times in seconds
    from the maneuver's start; spread evenly over its duration where the tracker gives none).

    Raises:
        TrackingError: the tracker saw no pose.
    """
    tracker.start()
    try:
        robot.execute(maneuver.joint_names, maneuver.times_s, maneuver.q)
    except BaseException:
        stop = getattr(robot, "stop", None)
        if stop is not None:
            stop()
        raise
    finally:
        tracker.stop()
    return _checked(tracker.poses(), float(maneuver.times_s[-1]))


def record_for(
    tracker: TrackerDriver,
    seconds: float,
    sleep: Callable[[float], None] = time.sleep,
    clock: Callable[[], float] = time.monotonic,
) -> PoseSeries:
    """The poses ``tracker`` tracked during ``seconds`` (the lab moves the robot meanwhile).

    Raises:
        TrackingError: a duration that is not positive and finite, or no pose tracked.
    """
    if not (math.isfinite(seconds) and 0 < seconds <= MAX_DURATION_S):
        raise TrackingError(f"duration {seconds:g} s: give 0 < seconds <= {MAX_DURATION_S:g}")
    tracker.start()
    started = clock()
    try:
        while (left := seconds - (clock() - started)) > 0:
            sleep(min(POLL_S, left))
    finally:
        tracker.stop()
    return _checked(tracker.poses(), clock() - started)


def _checked(poses: PoseSeries, duration_s: float) -> PoseSeries:
    """``poses`` with a time for each (NaN times: ``duration_s`` spread evenly); refuses none."""
    if len(poses) == 0:
        raise TrackingError(
            f"the tracker tracked no pose ({poses.skipped} frames not seen): is the marker "
            "in view, and the tool's marker the one tracked?"
        )
    times = np.asarray(poses.times_s, float)
    if not np.isfinite(times).all():
        times = np.linspace(0.0, duration_s, len(poses))
    return PoseSeries(np.asarray(poses.matrices, float), times, poses.labels, poses.skipped)


def quaternions(rotations: np.ndarray) -> np.ndarray:
    """(N, 4) unit quaternions ``(w, x, y, z)``, ``w >= 0``, of (N, 3, 3) rotation matrices."""
    from scipy.spatial.transform import Rotation

    xyzw = Rotation.from_matrix(np.asarray(rotations, float)).as_quat()
    wxyz = np.column_stack([xyzw[:, 3], xyzw[:, :3]])
    return wxyz * np.where(wxyz[:, :1] < 0, -1.0, 1.0)


def pose_csv(poses: PoseSeries, tool_name: str) -> str:
    """The CSV text of ``poses`` (see the module docstring); ``tool_name`` fills its column
    (commas, quotes and line breaks in it become ``_``)."""
    tool_name = re.sub(r'[,"\r\n]', "_", tool_name)  # one CSV field, unquoted
    q = quaternions(poses.rotations)
    t = poses.translations
    buffer = io.StringIO()
    buffer.write(",".join(COLUMNS) + "\n")
    for k in range(len(poses)):
        buffer.write(
            f"{tool_name},{k},{poses.times_s[k]:.6f},OK,"
            f"{t[k, 0]:.6f},{t[k, 1]:.6f},{t[k, 2]:.6f},"
            f"{q[k, 0]:.12f},{q[k, 1]:.12f},{q[k, 2]:.12f},{q[k, 3]:.12f}\n"
        )
    return buffer.getvalue()


def write_pose_csv(path: str | os.PathLike, poses: PoseSeries, tool_name: str) -> None:
    """Write ``poses`` as the CSV :func:`pose_csv` makes, atomically (never half a file)."""
    atomic_write_text(path, pose_csv(poses, tool_name))
