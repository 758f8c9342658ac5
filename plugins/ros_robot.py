"""Builtin robot driver ``ros``: a ros2_control robot through rosbridge (docs/ros.md).

Each maneuver is a ``FollowJointTrajectory`` goal (or a ``JointTrajectory`` on the controller's
topic); the actual joint states come back from ``/joint_states``. See :mod:`rcmcal.ros.robot`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from rcmcal.plugin import DriverOption, RobotDriver, RobotDriverSpec, hookimpl

if TYPE_CHECKING:
    from rcmcal.plugin import RobotSetup


DEFAULT_ACTION = "/joint_trajectory_controller/follow_joint_trajectory"
DEFAULT_URL = "ws://localhost:9090"

OPTIONS = (
    DriverOption("url", "str", DEFAULT_URL, help="rosbridge WebSocket, ws://HOST:PORT"),
    DriverOption("action", "str", DEFAULT_ACTION, help="FollowJointTrajectory action"),
    DriverOption(
        "topic", "str", None, help="JointTrajectory topic instead of the action (no actions)"
    ),
    DriverOption("joint_map", "str", None, help="URDF=CONTROLLER joint names, comma-separated"),
    DriverOption("joint_states", "str", "/joint_states", help="sensor_msgs/JointState topic"),
    DriverOption(
        "timeout_s",
        "float",
        10.0,
        "s",
        "longest wait to connect, for joint states, and for a result after the motion",
        minimum=0.1,
        maximum=600.0,
    ),
)


def _ros_robot(setup: RobotSetup, **options: Any) -> RobotDriver:
    from rcmcal.ros.robot import RosRobot

    return RosRobot(setup, **options)


@hookimpl
def rcmcal_robot_drivers() -> list[RobotDriverSpec]:
    return [
        RobotDriverSpec(
            name="ros",
            description="ROS 2 robot through rosbridge: FollowJointTrajectory goals, /joint_states",
            factory=_ros_robot,
            options=OPTIONS,
            requires=("roslibpy",),
            install_hint="pip install 'rcmcal[ros]'",
            context=("joint_limits",),
        )
    ]
