"""User units (mm, degrees) and SI (m, rad): the one conversion, by joint type or parameter kind.

Shown to users: millimetres for translations and prismatic joints, degrees for rotations,
joint offsets of revolute joints and revolute joints. Inside: metres and radians.
"""

from __future__ import annotations

import math
from typing import Protocol

from rcmcal.errors import RcmcalError

MM = 1e-3  #: metres per millimetre
DEG = math.pi / 180.0  #: radians per degree
#: SI units per user unit.
SCALES = {"mm": MM, "deg": DEG}
PRISMATIC = "prismatic"
#: The one default needle's outer diameter, millimetres: the paper's 23G cannula (nominal 23G:
#: 0.642 mm), for ``mount``, ``simulate`` and ``evaluate``
#: (:data:`rcmcal.vision.needle_depth.NEEDLE_DIAMETER_MM` is this one).
NEEDLE_DIAMETER_MM = 0.642


class _Kind(Protocol):
    @property
    def is_angular(self) -> bool: ...


class HasParameters(Protocol):
    """What the parameter units need of a robot model
    (:class:`rcmcal.robot.model.RobotModel`): its parameters by name. Structural, so that this
    bottom floor names no robot type."""

    def parameter(self, name: str) -> _Kind: ...


def unit_scale(unit: str) -> float:
    """SI per user unit: ``mm`` -> 1e-3 (m per mm), ``deg`` -> pi/180 (rad per degree)."""
    try:
        return SCALES[unit]
    except KeyError:
        raise RcmcalError(f"unknown unit {unit!r} (mm or deg)") from None


def joint_unit(joint_type: str) -> str:
    """``mm`` for a prismatic joint, ``deg`` for a revolute or continuous one."""
    return "mm" if joint_type == PRISMATIC else "deg"


def joint_scale(joint_type: str) -> float:
    """SI per user unit of a joint's value (m per mm or rad per degree)."""
    return unit_scale(joint_unit(joint_type))


def user_unit(model: HasParameters, name: str) -> str:
    """``deg`` for an angular kinematic parameter, ``mm`` for a translation."""
    return "deg" if model.parameter(name).is_angular else "mm"


def user_scale(model: HasParameters, name: str) -> float:
    """SI per user unit of a kinematic parameter: 1e-3 (mm) or pi/180 (degree)."""
    return unit_scale(user_unit(model, name))
