"""Descriptors of the two driver plugin kinds: robot drivers and camera drivers.

Units: as each option declares (:class:`~rcmcal.drivers.options.DriverOption`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from rcmcal.drivers.options import DriverOption
from rcmcal.plugin.specs import check_requirements, missing_modules


@dataclass(frozen=True)
class _DriverSpecBase:
    name: str
    description: str
    factory: Callable[..., Any]
    options: tuple[DriverOption, ...] = ()
    requires: tuple[str, ...] = ()
    install_hint: str = ""

    @property
    def available(self) -> bool:
        """True when every required module can be imported (checked without importing it)."""
        return not missing_modules(self.requires)

    def check_available(self) -> None:
        check_requirements("driver", self.name, self.requires, self.install_hint)


#: What a camera factory may ask for besides its options (``CameraDriverSpec.context``).
CAMERA_CONTEXT = ("setup", "plane", "robot")


@dataclass(frozen=True)
class CameraDriverSpec(_DriverSpecBase):
    """A camera driver: ``factory(**options)`` returns a
    :class:`~rcmcal.drivers.frames.CameraDriver` (not yet opened).

    ``context`` names what else the factory receives as keyword arguments: ``setup`` (the
    :class:`~rcmcal.robot.setup.RobotSetup`), ``plane`` (the plane's name), ``robot`` (the robot
    driver, for simulated cameras that render it).
    """

    context: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        unknown = [c for c in self.context if c not in CAMERA_CONTEXT]
        if unknown:
            raise ValueError(f"camera driver {self.name!r}: unknown context {unknown}")


#: What a robot factory may ask for besides ``setup`` and its options (``RobotDriverSpec.context``).
ROBOT_CONTEXT = ("joint_limits",)


@dataclass(frozen=True)
class RobotDriverSpec(_DriverSpecBase):
    """A robot driver: ``factory(setup=RobotSetup, **options)`` returns an object with
    ``execute(joint_names, times_s, q) -> q_actual`` (rad or m per joint), and optionally
    ``stop()`` (called on Ctrl-C, SIGTERM or an error mid-maneuver) and ``close()``.

    ``context`` names what else the factory receives as keyword arguments: ``joint_limits``
    (the :class:`~rcmcal.robot.limits.JointLimits` of ``--joint-limits`` or the rig file, or
    None), for a driver that checks each trajectory again before it moves.

    A driver that knows its robot's acceleration limits (a controller that reports them, say)
    declares them as a ``joint_limits`` attribute of the object the factory returns: a
    :class:`~rcmcal.robot.limits.JointLimits`, or the mapping of a MoveIt ``joint_limits.yaml``
    (``{NAME: {has_acceleration_limits: true, max_acceleration: X}}``, SI). The loop then keeps
    every maneuver within them too (per joint, the smallest limit of all sources applies).
    """

    context: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        unknown = [c for c in self.context if c not in ROBOT_CONTEXT]
        if unknown:
            raise ValueError(f"robot driver {self.name!r}: unknown context {unknown}")
