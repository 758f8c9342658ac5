"""The robot-driver protocol: what a :class:`~rcmcal.plugin.specs.RobotDriverSpec` factory returns.

The factory is called as ``factory(setup=RobotSetup, **options)`` (plus what the spec's
``context`` asks for) and returns a robot that executes joint trajectories. Units: joint values
in rad (revolute) or m (prismatic), in the order of ``joint_names``; times in s from the start
of the motion; limits SI.

Methods are required. Annotated attributes are optional: rcmcal looks each one up and does
without it when it is absent or ``None``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any, Protocol

import numpy as np

from rcmcal.robot.limits import JointLimits
from rcmcal.robot.model import RobotModel


class RobotDriver(Protocol):
    """A robot that executes joint trajectories (see the module docstring)."""

    #: Optional. Called when Ctrl-C, SIGTERM or an error interrupts a maneuver: stop the robot
    #: now, whatever :meth:`execute` is doing (it may still be waiting for the motion). Errors it
    #: raises are ignored, so the interrupt is what is reported.
    stop: Callable[[], None] | None
    #: Optional. Release the robot (connection, controller) when the run ends, after an error
    #: too.
    close: Callable[[], None] | None
    #: Optional. Limits the robot itself declares (a controller that reports them): a
    #: :class:`~rcmcal.robot.limits.JointLimits`, or the inner mapping of a MoveIt
    #: ``joint_limits.yaml`` (``{NAME: {has_acceleration_limits: true, max_acceleration: X}}``),
    #: rad/s, m/s, rad/s^2, m/s^2. Every maneuver is kept within them (per joint, the smallest
    #: limit of all sources applies).
    joint_limits: JointLimits | Mapping[str, Mapping[str, Any]] | None
    #: Optional. Simulated robots only: the hidden physical robot the driver moves. rcmcal's
    #: simulated cameras render it at ``reached``, and reports compare the calibration with it.
    physical: RobotModel | None
    #: Optional. Simulated robots only: the joint states of the last motion, what
    #: :meth:`execute` returned (rad or m, one row per sample).
    reached: np.ndarray | None

    def execute(
        self, joint_names: Sequence[str], times_s: np.ndarray, q: np.ndarray
    ) -> np.ndarray | None:
        """Move along the trajectory and return once the motion is done.

        Args:
            joint_names: the joints of ``q``'s columns (the robot's movable joints).
            times_s: shape ``(N,)``, increasing, s from the start of the motion.
            q: shape ``(N, len(joint_names))``, rad or m: ``q[k]`` is the pose at ``times_s[k]``.
                rcmcal has checked it against the joint limits and for jumps; refuse anyway
                (raise :class:`~rcmcal.errors.ManeuverError`) what the robot cannot do safely.

        Returns:
            The joint states reached, shape and units of ``q`` (what the controller measured
            at each sample), or ``None`` when the robot reports none.
        """
        ...
