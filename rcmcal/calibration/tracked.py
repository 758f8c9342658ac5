"""The loop's measurement by an optical tracker instead of cameras: :class:`TrackerMeasurement`.

Per maneuver the tracker starts, the robot driver executes the trajectory, the tracker stops;
the marker's poses and the tool definition give the needle lines, measured in the sweep plane
found from the tracked rotations by the same estimator the cameras use
(:func:`rcmcal.tracking.sweep.evaluate_poses`). The plane's name and the sign of its normal
come from the commanded maneuver (its angles, spread over the poses), so the deviation's sign
matches the cameras'. No tracker-to-robot registration is needed. Units: mm and degrees.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from rcmcal.calibration.measure import MeasurementSource, PlaneReading
from rcmcal.contracts import RobotDriver, ToolDefinition, TrackerDriver, complete
from rcmcal.errors import RcmcalError
from rcmcal.robot.limits import JointLimits
from rcmcal.robot.rcm import Maneuver
from rcmcal.tracking.sweep import evaluate_poses

if TYPE_CHECKING:
    from collections.abc import Mapping

    from rcmcal.robot.model import RobotModel


def commanded_at_poses(maneuver: Maneuver, count: int) -> np.ndarray:
    """The commanded pivot angle (rad) at each of ``count`` poses spread evenly over the
    maneuver (a tracker samples at its own rate, from start to stop)."""
    angles = np.asarray(maneuver.angles_rad, float)
    return np.interp(np.linspace(0.0, 1.0, count), np.linspace(0.0, 1.0, len(angles)), angles)


class TrackerMeasurement(MeasurementSource):
    """The loop's source on a tracker rig (see the module docstring).

    Args:
        robot: the robot driver (``execute(joint_names, times_s, q)``, optionally ``stop()``,
            ``close()``, ``physical`` for a simulation).
        tracker: the tracker driver (:class:`~rcmcal.tracking.driver.TrackerDriver`).
        tool: the needle in the marker frame; None: the tracker's own ``tool`` (a simulation).
        joint_limits: the rig's limits (None: the URDF's).
    """

    interrupted = None  #: a tracker keeps no frames for an interrupt to save

    def __init__(
        self,
        robot: RobotDriver,
        tracker: TrackerDriver,
        tool: ToolDefinition | None = None,
        joint_limits: JointLimits | None = None,
        robot_label: str = "",
        tracker_label: str = "",
    ) -> None:
        robot = complete(robot, "robot driver")  # optional members present, with defaults
        tracker = complete(tracker, "tracker driver")
        tool = tool if tool is not None else tracker.tool
        if tool is None:
            raise RcmcalError("the tracker needs a tool definition: give --tool tool.yaml")
        self.robot_driver, self.tracker, self.tool = robot, tracker, tool
        self.joint_limits = joint_limits
        self.robot_label, self.tracker_label = robot_label, tracker_label
        self.needle_length_mm = tool.needle_length_mm
        self.plane_cameras: dict[str, Any] = {}  #: none: the tracker measures every plane
        self._opened = False

    def open(self) -> None:
        self.tracker.open()
        self._opened = True

    def close(self) -> None:
        if self._opened:
            self._opened = False
            self.tracker.close()
        if self.robot_driver.close is not None:
            self.robot_driver.close()

    def __enter__(self) -> TrackerMeasurement:
        self.open()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def measure(self, plane: str, maneuver: Maneuver) -> PlaneReading:
        """Execute ``maneuver`` while the tracker tracks the marker; measure its sweep."""
        self.tracker.start()
        try:
            self.robot_driver.execute(maneuver.joint_names, maneuver.times_s, maneuver.q)
        except BaseException:
            if self.robot_driver.stop is not None:
                self.robot_driver.stop()
            raise
        finally:
            self.tracker.stop()
        poses = self.tracker.poses()
        result = evaluate_poses(
            poses,
            self.tool,
            plane,
            commanded_at_poses(maneuver, len(poses)),
            include_observations=True,
        )
        return PlaneReading(result["rcm_to_tip_mm"], result["deviation_deg"], result)

    def truth(self) -> RobotModel | None:
        """The hidden physical robot, when the robot driver is a simulation or a dry run."""
        return self.robot_driver.physical


#: What a tracker's measurement adds to a maneuver (:func:`rcmcal.tracking.sweep.evaluate_poses`;
#: mm and degrees, in the tracker's frame): the 3-D RCM, its scatter, the out-of-plane motion.
TRACKER_FIGURES = (
    "rcm_point_mm",
    "rcm_scatter_mm",
    "out_of_plane_deviation_deg",
    "out_of_plane_range_mm",
)


def tracker_figures(evaluation: Mapping[str, Any]) -> dict[str, Any] | None:
    """The tracker's figures of one maneuver's evaluation (None: not measured by a tracker)."""
    if evaluation.get("scale") != "tracker" or "rcm_point_mm" not in evaluation:
        return None
    return {key: evaluation[key] for key in TRACKER_FIGURES if key in evaluation}


def tracker_words(figures: Mapping[str, Any]) -> str:
    """``tracker RCM (x, y, z) mm, scatter s mm, out of plane d deg (r mm)``, for the console."""
    point = ", ".join(f"{v:.2f}" for v in figures["rcm_point_mm"])
    return (
        f"tracker RCM ({point}) mm, scatter {figures['rcm_scatter_mm']:.3f} mm, out of plane "
        f"{figures['out_of_plane_deviation_deg']:.3f} deg "
        f"({figures['out_of_plane_range_mm']:.3f} mm range)"
    )
