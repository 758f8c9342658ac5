"""Builtin robot driver ``ros``: a ros2_control robot through rosbridge (docs/ros.md).

Each maneuver is a ``FollowJointTrajectory`` goal (or a ``JointTrajectory`` on the controller's
topic); the actual joint states come back from ``/joint_states``. See :mod:`rcmcal.ros.robot`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from rcmcal.plugin import RobotDriver, RobotDriverSpec, hookimpl

if TYPE_CHECKING:
    from rcmcal.plugin import RobotSetup


def _ros_robot(setup: RobotSetup, **options: Any) -> RobotDriver:
    from rcmcal.ros.robot import RosRobot

    return RosRobot(setup, **options)


@hookimpl
def rcmcal_robot_drivers() -> list[RobotDriverSpec]:
    from rcmcal.ros import INSTALL_HINT
    from rcmcal.ros.robot import OPTIONS

    return [
        RobotDriverSpec(
            name="ros",
            description="ROS 2 robot through rosbridge: FollowJointTrajectory goals, /joint_states",
            factory=_ros_robot,
            options=OPTIONS,
            requires=("roslibpy",),
            install_hint=INSTALL_HINT,
            context=("joint_limits",),
        )
    ]
