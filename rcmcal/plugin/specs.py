"""Typed, named descriptors that plugin hooks return (frozen dataclasses): segmenters, robot
drivers, camera drivers and tracker drivers. Robots are :class:`~rcmcal.robot.spec.RobotSpec`.

Each factory is typed against the protocol of what it must return:
:class:`~rcmcal.contracts.Segmenter`, :class:`~rcmcal.contracts.RobotDriver`,
:class:`~rcmcal.contracts.CameraDriver`, :class:`~rcmcal.contracts.TrackerDriver` (their
optional members: :data:`rcmcal.contracts.OPTIONAL`). A spec's ``requires`` lists the modules
it needs:
``available`` checks them without importing them, ``check_available`` raises one line naming
what is missing and ``install_hint``.

Units: lengths in metres, angles in radians, as in URDF and Pinocchio; a driver option's as it
declares (:class:`~rcmcal.drivers.options.DriverOption`).
"""

from __future__ import annotations

import importlib.util
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

from rcmcal.drivers.options import DriverOption
from rcmcal.errors import RcmcalError

if TYPE_CHECKING:  # the protocols type the factories only
    from rcmcal.contracts import CameraDriver, RobotDriver, Segmenter, TrackerDriver


class _Requirements:
    """``available`` and ``check_available`` of a spec with ``name``, ``requires`` (importable
    modules) and ``install_hint``; ``kind`` names the spec in messages."""

    kind: ClassVar[str] = "plugin"
    name: str  # these three: fields of the dataclasses below
    requires: tuple[str, ...]
    install_hint: str

    @property
    def available(self) -> bool:
        """True when every required module can be imported (checked without importing it)."""
        return not self._missing()

    def check_available(self) -> None:
        """Raise one line naming the modules that are missing and how to install them."""
        missing = self._missing()
        if missing:
            hint = f"; {self.install_hint}" if self.install_hint else ""
            raise RcmcalError(
                f"{self.kind} {self.name!r} needs {', '.join(missing)}, which is not "
                f"installed{hint}"
            )

    def _missing(self) -> list[str]:
        return [module for module in self.requires if importlib.util.find_spec(module) is None]


@dataclass(frozen=True)
class SegmenterSpec(_Requirements):
    """A segmentation backend.

    Attributes:
        name: registered name (``--segmenter NAME``).
        description: one line shown by ``rcmcal segmenters``.
        factory: called with no arguments, returns a :class:`~rcmcal.vision.segment.Segmenter`.
        requires: importable modules the backend needs (e.g. ``("torch",)``).
        install_hint: what to run when a required module is missing.
    """

    kind: ClassVar[str] = "segmenter"

    name: str
    description: str
    factory: Callable[[], Segmenter]
    requires: tuple[str, ...] = ()
    install_hint: str = ""


@dataclass(frozen=True)
class _DriverSpec(_Requirements):
    """The fields of both driver kinds; ``known_context`` is what ``context`` may name."""

    kind: ClassVar[str] = "driver"
    role: ClassVar[str] = "driver"
    known_context: ClassVar[tuple[str, ...]] = ()

    name: str
    description: str
    factory: Callable[..., Any]
    options: tuple[DriverOption, ...] = ()
    requires: tuple[str, ...] = ()
    install_hint: str = ""
    context: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        unknown = [c for c in self.context if c not in self.known_context]
        if unknown:
            raise ValueError(f"{self.role} {self.name!r}: unknown context {unknown}")


#: What a camera factory may ask for besides its options (``CameraDriverSpec.context``).
CAMERA_CONTEXT = ("setup", "plane", "robot")


@dataclass(frozen=True)
class CameraDriverSpec(_DriverSpec):
    """A camera driver, one camera per working plane.

    Attributes:
        name: registered name (``--camera-driver NAME``).
        description: one line shown by ``rcmcal plugins``.
        factory: ``factory(**options)`` returns a :class:`~rcmcal.drivers.frames.CameraDriver`,
            not yet opened.
        options: every option the factory takes (:class:`~rcmcal.drivers.options.DriverOption`);
            values arrive typed and checked.
        requires: importable modules the driver needs (e.g. ``("pypylon",)``).
        install_hint: what to run when a required module is missing.
        context: what else the factory receives as keyword arguments: ``setup`` (the
            :class:`~rcmcal.robot.setup.RobotSetup`), ``plane`` (the plane's name), ``robot``
            (the robot driver, for simulated cameras that render it).
    """

    role: ClassVar[str] = "camera driver"
    known_context: ClassVar[tuple[str, ...]] = CAMERA_CONTEXT

    factory: Callable[..., CameraDriver]


#: What a robot factory may ask for besides ``setup`` and its options (``RobotDriverSpec.context``).
ROBOT_CONTEXT = ("joint_limits",)


@dataclass(frozen=True)
class RobotDriverSpec(_DriverSpec):
    """A robot driver.

    Attributes:
        name: registered name (``--robot-driver NAME``).
        description: one line shown by ``rcmcal plugins``.
        factory: ``factory(setup=RobotSetup, **options)`` returns a
            :class:`~rcmcal.plugin.robot_driver.RobotDriver`.
        options: every option the factory takes (:class:`~rcmcal.drivers.options.DriverOption`);
            values arrive typed and checked.
        requires: importable modules the driver needs (e.g. ``("pybullet",)``).
        install_hint: what to run when a required module is missing.
        context: what else the factory receives as keyword arguments: ``joint_limits`` (the
            :class:`~rcmcal.robot.limits.JointLimits` of ``--joint-limits`` or the rig file, or
            None), for a driver that checks each trajectory again before it moves.
    """

    role: ClassVar[str] = "robot driver"
    known_context: ClassVar[tuple[str, ...]] = ROBOT_CONTEXT

    factory: Callable[..., RobotDriver]


#: What a tracker factory may ask for besides its options (``TrackerDriverSpec.context``).
TRACKER_CONTEXT = ("setup", "robot")


@dataclass(frozen=True)
class TrackerDriverSpec(_DriverSpec):
    """An optical tracker driver: the marker's poses during each maneuver, instead of cameras.

    Attributes:
        name: registered name (``--tracker-driver NAME``).
        description: one line shown by ``rcmcal plugins``.
        factory: ``factory(**options)`` returns a
            :class:`~rcmcal.tracking.driver.TrackerDriver`, not yet opened.
        options: every option the factory takes (:class:`~rcmcal.drivers.options.DriverOption`);
            values arrive typed and checked.
        requires: importable modules the driver needs (e.g. ``("sksurgerynditracker",)``).
        install_hint: what to run when a required module is missing.
        context: what else the factory receives as keyword arguments: ``setup`` (the
            :class:`~rcmcal.robot.setup.RobotSetup`), ``robot`` (the robot driver, for a
            simulated tracker that tracks it).
    """

    role: ClassVar[str] = "tracker driver"
    known_context: ClassVar[tuple[str, ...]] = TRACKER_CONTEXT

    factory: Callable[..., TrackerDriver]
