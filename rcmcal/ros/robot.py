"""The ``ros`` robot driver: a ros2_control robot through rosbridge.

Each maneuver is one ``control_msgs/action/FollowJointTrajectory`` goal on ``action``
(default ``/joint_trajectory_controller/follow_joint_trajectory``), or, for a bridge without
actions, one ``trajectory_msgs/JointTrajectory`` published on the controller's ``topic``
(``/joint_trajectory_controller/joint_trajectory``). ``joint_map`` renames the URDF's joints to
the controller's (``x=joint_a1,y=joint_a2``); the robot's actual joint states are read from
``joint_states`` and returned, resampled on the maneuver's samples.

Before anything is sent the trajectory is checked as the loop checks it (joint, velocity and
the rig's acceleration limits) and ``/joint_states`` must report every joint. ``stop()`` cancels
the goal (topic mode: publishes an empty trajectory, which stops a joint trajectory
controller). A lost connection, a rejected or aborted goal, a goal without a result in time and
joints missing from ``/joint_states`` each end the maneuver with one line naming the action or
topic. Units: SI (rad, m, s); options in their declared units.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from rcmcal.errors import ManeuverError, RcmcalError
from rcmcal.robot.rcm import check_trajectory
from rcmcal.ros.bridge import Bridge, BridgeError
from rcmcal.ros.joint_states import JointStates, resample

if TYPE_CHECKING:
    from rcmcal.robot.limits import JointLimits
    from rcmcal.robot.setup import RobotSetup

DEFAULT_URL = "ws://localhost:9090"
DEFAULT_ACTION = "/joint_trajectory_controller/follow_joint_trajectory"
ACTION_TYPE = "control_msgs/action/FollowJointTrajectory"
TRAJECTORY_TYPE = "trajectory_msgs/msg/JointTrajectory"
#: GoalStatus of a succeeded goal, and the names of the others (action_msgs/GoalStatus).
SUCCEEDED = 4
STATUS = {0: "unknown", 1: "accepted", 2: "executing", 3: "canceling", 5: "canceled", 6: "aborted"}
#: FollowJointTrajectory result error codes.
ERROR_CODES = {
    -1: "INVALID_GOAL",
    -2: "INVALID_JOINTS",
    -3: "OLD_HEADER_TIMESTAMP",
    -4: "PATH_TOLERANCE_VIOLATED",
    -5: "GOAL_TOLERANCE_VIOLATED",
}
#: Topic mode: the motion is over once the joint states are this close to the last sample.
ARRIVED = 1e-4


def parse_joint_map(text: str | None, joints: Sequence[str]) -> dict[str, str]:
    """``URDF=CONTROLLER,...`` -> ``{URDF joint: controller joint}`` (unmapped: same name)."""
    mapping = {name: name for name in joints}
    for item in (text or "").split(","):
        if not item.strip():
            continue
        urdf, sep, controller = (part.strip() for part in item.partition("="))
        if not sep or not urdf or not controller:
            raise RcmcalError(
                f"robot driver 'ros' option joint_map: {item!r} is not URDF=CONTROLLER"
            )
        if urdf not in mapping:
            raise RcmcalError(
                f"robot driver 'ros' option joint_map: the robot has no movable joint {urdf!r} "
                f"(joints: {', '.join(joints)})"
            )
        mapping[urdf] = controller
    if len(set(mapping.values())) != len(mapping):
        raise RcmcalError("robot driver 'ros' option joint_map: two joints map to one name")
    return mapping


def trajectory_message(names: Sequence[str], times_s: np.ndarray, q: np.ndarray) -> dict:
    """A ``trajectory_msgs/JointTrajectory`` as rosbridge JSON (times from the first sample)."""
    times = np.asarray(times_s, float) - float(times_s[0])
    points = []
    for t, row in zip(times, np.asarray(q, float)):
        sec, nanosec = divmod(round(float(t) * 1e9), 10**9)
        points.append(
            {
                "positions": [float(v) for v in row],
                "velocities": [],
                "accelerations": [],
                "effort": [],
                "time_from_start": {"sec": int(sec), "nanosec": int(nanosec)},
            }
        )
    return {"joint_names": list(names), "points": points}


class RosRobot:
    """The ``ros`` robot driver (see the module docstring)."""

    def __init__(
        self,
        setup: RobotSetup,
        url: str = DEFAULT_URL,
        action: str = DEFAULT_ACTION,
        topic: str | None = None,
        joint_map: str | None = None,
        joint_states: str = "/joint_states",
        timeout_s: float = 10.0,
        joint_limits: JointLimits | None = None,
    ) -> None:
        self.setup, self.limits = setup, joint_limits
        self.action, self.topic, self.states_topic = action, topic, joint_states
        self.joint_map = parse_joint_map(joint_map, list(setup.model.joint_names))
        self.bridge = Bridge(url, "robot driver 'ros'", timeout_s)  # checks url and timeout_s
        self.timeout_s = self.bridge.timeout_s
        self.states = JointStates()
        self.reached: np.ndarray | None = None
        self._client: Any = None
        self._goal_id: str | None = None
        self._publisher: Any = None
        self._subscribed = False

    @property
    def target(self) -> str:
        """What the trajectories go to: the action, or ``topic``."""
        return f"topic {self.topic}" if self.topic else f"action {self.action}"

    def connect(self) -> None:
        """Connect to rosbridge and wait for the first joint state (``calibrate`` does so
        before its banner): a bridge that is not there, not a rosbridge, or without joint
        states is one line before anything is shown or moved."""
        self._connect()
        self._wait_for_joint_states()

    def _connect(self) -> Any:
        import roslibpy

        ros = self.bridge.connect()
        if not self._subscribed:
            listener = roslibpy.Topic(ros, self.states_topic, "sensor_msgs/msg/JointState")
            listener.subscribe(self.states.add)
            self._subscribed = True
        return ros

    # -- one maneuver -----------------------------------------------------------------------

    def execute(
        self, joint_names: Sequence[str], times_s: np.ndarray, q: np.ndarray
    ) -> np.ndarray | None:
        """Check, send and wait for one trajectory; the joint states reached (rad or m)."""
        times_s, q = np.asarray(times_s, float), np.asarray(q, float)
        check_trajectory(self.setup.model, joint_names, q, times_s, self.limits)
        names = [self.joint_map[name] for name in joint_names]
        self._connect()
        self._check_joint_states(names)
        mark = self.states.mark()
        message = trajectory_message(names, times_s, q)
        duration = float(times_s[-1] - times_s[0]) if len(times_s) else 0.0
        try:
            if self.topic:
                self._publish(message, names, q[-1], duration)
            else:
                self._follow(message, duration)
        except KeyboardInterrupt:
            self.stop()
            raise
        self.reached = resample(self.states.since(mark), names, times_s)
        return self.reached

    def _wait_for_joint_states(self) -> None:
        topic = self.states_topic
        if not self.bridge.wait(self.states.latest, self.timeout_s, f"the wait for {topic}"):
            raise BridgeError(
                f"robot driver 'ros': no {topic} within {self.timeout_s:g} s (is the "
                "joint_state_broadcaster running?); nothing sent"
            )

    def _check_joint_states(self, names: Sequence[str]) -> None:
        topic = self.states_topic
        self._wait_for_joint_states()
        last = self.states.last() or {}
        missing = [n for n in names if n not in last]
        if missing:
            raise ManeuverError(
                f"robot driver 'ros': {topic} lacks joint(s) {', '.join(missing)} (it reports "
                f"{', '.join(sorted(last)) or 'none'}); map them with joint_map=URDF=CONTROLLER"
            )

    def _follow(self, goal_trajectory: dict, duration: float) -> None:
        import roslibpy

        ros = self.bridge.connect()
        if self._client is None:
            self._client = roslibpy.ActionClient(ros, self.action, ACTION_TYPE)
        done = threading.Event()
        outcome: dict[str, Any] = {}

        def finished(result: Mapping[str, Any]) -> None:
            outcome.update(result)
            done.set()

        goal = roslibpy.Goal({"trajectory": goal_trajectory})
        self._goal_id = self._client.send_goal(goal, finished, lambda _feedback: None, finished)
        what = f"the goal on action {self.action}"
        if not self.bridge.wait(done, duration + self.timeout_s, what):  # the goal stays set:
            self.stop()  # an interrupt or a lost connection leaves it for stop() to cancel
            raise BridgeError(
                f"robot driver 'ros': no result from action {self.action} within "
                f"{duration + self.timeout_s:g} s (is the controller running?); goal canceled"
            )
        self._goal_id = None
        self._check_outcome(outcome)

    def _check_outcome(self, outcome: Mapping[str, Any]) -> None:
        status = outcome.get("status")
        code = int(getattr(status, "value", status) if status is not None else 0)
        values = outcome.get("values")
        error = values.get("error_code", 0) if isinstance(values, Mapping) else 0
        if code == SUCCEEDED and not error:
            return
        where = f"robot driver 'ros': action {self.action}"
        if code == 0 and not isinstance(values, Mapping):  # rosbridge's answer to a rejection
            raise ManeuverError(f"{where} rejected the goal ({values or 'no reason given'})")
        reason = values.get("error_string", "") if isinstance(values, Mapping) else str(values)
        named = ERROR_CODES.get(int(error), str(error)) if error else ""
        detail = ", ".join(x for x in (named, reason) if x) or "no reason given"
        raise ManeuverError(f"{where}: goal {STATUS.get(code, code)} ({detail})")

    def _publish(
        self, message: dict, names: Sequence[str], last: np.ndarray, duration: float
    ) -> None:
        import roslibpy

        ros = self.bridge.connect()
        if self._publisher is None:
            self._publisher = roslibpy.Topic(ros, self.topic, TRAJECTORY_TYPE)
            self._publisher.advertise()
        mark = self.states.mark()
        self._publisher.publish(roslibpy.Message(message))
        started = time.monotonic()
        deadline = started + duration + self.timeout_s
        while True:
            self.bridge.wait(threading.Event(), 0.02, f"the motion on topic {self.topic}")
            arrived = [m for _, m in self.states.since(mark)[-1:]]
            at_end = arrived and all(
                abs(arrived[0].get(n, np.inf) - v) < ARRIVED for n, v in zip(names, last)
            )
            if at_end and time.monotonic() - started >= duration:
                return
            if time.monotonic() >= deadline:
                self.stop()
                raise BridgeError(
                    f"robot driver 'ros': the robot did not reach the trajectory's end within "
                    f"{duration + self.timeout_s:g} s of publishing on topic {self.topic}"
                )

    def stop(self) -> None:
        """Cancel the goal under way (topic mode: an empty trajectory stops the controller)."""
        if self.bridge.ros is None or self.bridge.lost.is_set():
            return
        if self._client is not None and self._goal_id is not None:
            self._client.cancel_goal(self._goal_id)
        if self._publisher is not None:
            import roslibpy

            self._publisher.publish(roslibpy.Message({"joint_names": [], "points": []}))

    def close(self) -> None:
        self.bridge.close()
