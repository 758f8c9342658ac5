"""Typed, named descriptors that plugin hooks return (frozen dataclasses).

Units: lengths in metres, angles in radians, as in URDF and Pinocchio.
"""

from __future__ import annotations

import importlib.util
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any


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
