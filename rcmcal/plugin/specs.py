"""Typed, named descriptors that plugin hooks return (frozen dataclasses).

Units: lengths in metres, angles in radians, as in URDF and Pinocchio.
"""

from __future__ import annotations

import importlib.util
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any


@dataclass(frozen=True)
class PlaneSpec:
    """A working plane fixed by a robot plugin: its name and unit normal (world frame)."""

    name: str
    normal: tuple[float, float, float]


@dataclass(frozen=True)
class RobotSpec:
    """A robot as a plugin registers it.

    Attributes:
        name: registered name, used as ``ROBOT`` on the command line.
        description: one line shown by ``rcmcal robots``.
        urdf: path of the URDF file (use :func:`rcmcal.robot.model.shipped_urdf` for package data).
        tip_frame: name of the frame at the needle tip.
        needle_axis: needle direction hub -> tip, in the tip frame (unit vector).
        home: joint positions of the home pose, by joint name (m or rad); missing joints are 0.
        aliases: paper-style names for parameters, ``{"d5": "d5.x"}``.
        instrument_parameters: parameter names (aliases allowed) that change when an
            instrument is assembled: the ones a calibration adjusts.
        planes: optional fixed working planes (exactly two); derived when empty.
        needle_length_m: shoulder-to-tip needle length.
        rcm_distance_m: RCM distance from the tip.
    """

    name: str
    description: str
    urdf: str
    tip_frame: str
    needle_axis: tuple[float, float, float] = (0.0, 0.0, 1.0)
    home: Mapping[str, float] = field(default_factory=dict)
    aliases: Mapping[str, str] = field(default_factory=dict)
    instrument_parameters: tuple[str, ...] = ()
    planes: tuple[PlaneSpec, ...] = ()
    needle_length_m: float = 0.035
    rcm_distance_m: float = 0.020


def missing_modules(requires: tuple[str, ...]) -> list[str]:
    """The modules of ``requires`` that cannot be imported (checked without importing them)."""
    return [module for module in requires if importlib.util.find_spec(module) is None]


def check_requirements(kind: str, name: str, requires: tuple[str, ...], install_hint: str) -> None:
    """Raise one line naming what a plugin's ``kind`` ``name`` needs and how to install it."""
    from rcmcal.errors import RcmcalError

    missing = missing_modules(requires)
    if missing:
        hint = f"; {install_hint}" if install_hint else ""
        raise RcmcalError(
            f"{kind} {name!r} needs {', '.join(missing)}, which is not installed{hint}"
        )


@dataclass(frozen=True)
class SegmenterSpec:
    """A segmentation backend.

    Attributes:
        name: registered name (``--segmenter NAME``).
        description: one line shown by ``rcmcal segmenters``.
        factory: called with no arguments, returns a segmenter (see :mod:`rcmcal.vision`).
        requires: importable modules the backend needs (e.g. ``("torch",)``).
        install_hint: what to run when a required module is missing.
    """

    name: str
    description: str
    factory: Callable[[], Any]
    requires: tuple[str, ...] = ()
    install_hint: str = ""

    @property
    def available(self) -> bool:
        """True when every required module can be imported (checked without importing it)."""
        return not missing_modules(self.requires)

    def check_available(self) -> None:
        check_requirements("segmenter", self.name, self.requires, self.install_hint)


@dataclass(frozen=True)
class DriverSpec:
    """A robot driver: executes joint trajectories and hands back camera frames.

    Attributes:
        name: registered name (``--driver NAME``).
        description: one line.
        factory: called as ``factory(setup=RobotSetup, **options)``, returns a driver session
            (:class:`rcmcal.calibration.DriverSession`).
    """

    name: str
    description: str
    factory: Callable[..., Any]
