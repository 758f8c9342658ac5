"""The safety envelope: every software-parameter update passes :func:`check_update` before it
can be written to a URDF or sent to a driver, whatever the update method.

An update is ``{canonical parameter name: change}`` in user units (mm for translations, degrees
for rotations and joint offsets). It is accepted only when

- it touches instrument parameters only (the protocol's ``instrument: true``);
- every change is a real, finite number (a boolean is not a number);
- every change lies within the step bounds (:class:`StepBounds`, themselves finite and > 0);
- the updated model's values are finite and its forward kinematics at the zero pose is finite.

A model's URDF text is written only through :func:`verified_urdf`, which loads it again first
(a text that would not load, or that loads non-finite values, is refused).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Collection, Mapping
from dataclasses import dataclass

import numpy as np

from rcmcal.errors import RcmcalError
from rcmcal.robot.model import RobotModel
from rcmcal.units import user_scale

#: Largest change of one parameter in one update (a safety bound for a physical robot).
MAX_STEP_MM = 5.0
MAX_STEP_DEG = 5.0
#: Rounding slack of the bound check (user units).
BOUND_SLACK = 1e-9


class UnsafeUpdateError(RcmcalError):
    """An update that must not be written or sent to a robot."""


def _is_real(value: object) -> bool:
    return isinstance(value, int | float | np.floating | np.integer) and not isinstance(
        value, bool | np.bool_
    )


@dataclass(frozen=True)
class StepBounds:
    """Largest change of one parameter in one update: ``max_step_mm`` (translations, mm) and
    ``max_step_deg`` (rotations and joint offsets, degrees). Both finite and positive."""

    max_step_mm: float = MAX_STEP_MM
    max_step_deg: float = MAX_STEP_DEG

    def __post_init__(self) -> None:
        for name in ("max_step_mm", "max_step_deg"):
            value = getattr(self, name)
            if not _is_real(value) or not math.isfinite(value) or value <= 0:
                raise RcmcalError(f"{name} must be a finite positive number, got {value!r}")

    def limit(self, model: RobotModel, name: str) -> float:
        """The bound of parameter ``name`` in its user unit."""
        return self.max_step_deg if model.parameter(name).is_angular else self.max_step_mm

    def clip(self, model: RobotModel, changes: Mapping[str, float]) -> dict[str, float]:
        """``changes`` clipped to the bounds (non-finite values are left for
        :func:`check_update` to refuse)."""
        out = {}
        for name, value in changes.items():
            limit = self.limit(model, name)
            out[name] = float(np.clip(value, -limit, limit)) if math.isfinite(value) else value
        return out


def check_update(
    software: RobotModel,
    changes: Mapping[str, float],
    bounds: StepBounds,
    allowed: Collection[str],
    display: Callable[[str], str] = str,  # a parameter name -> the name shown to the user
) -> RobotModel:
    """The software model with ``changes`` (mm or deg) applied, once verified safe.

    Args:
        software: the model the update starts from.
        changes: ``{canonical parameter name: change (mm or deg)}``.
        bounds: the step bounds.
        allowed: canonical names of the parameters an update may move (the instrument's).
        display: the user's name of a parameter, for messages.
    Raises:
        UnsafeUpdateError: the update breaks one of the rules in the module docstring.
    """
    deltas = {}
    for name, value in changes.items():
        label = display(name)
        if name not in allowed:
            raise UnsafeUpdateError(
                f"refusing to update {label}: not an instrument parameter of the protocol"
            )
        if not _is_real(value) or not math.isfinite(value):
            raise UnsafeUpdateError(f"refusing the update of {label}: {value!r} is not finite")
        limit = bounds.limit(software, name)
        if abs(value) > limit + BOUND_SLACK:
            unit = "deg" if software.parameter(name).is_angular else "mm"
            raise UnsafeUpdateError(
                f"refusing the update of {label}: {float(value):+.6g} {unit} exceeds the step "
                f"bound of {limit:g} {unit}"
            )
        deltas[name] = float(value) * user_scale(software, name)
    updated = software.with_deltas(deltas)
    _check_model(updated)
    return updated


def _check_model(model: RobotModel) -> None:
    bad = [n for n, v in model.values.items() if not math.isfinite(v)]
    if bad:
        raise UnsafeUpdateError(f"refusing the update: {bad[0]} would not be finite")
    q = np.zeros(model.model.nq)
    for frame in range(model.model.nframes):
        pose = model.frame_pose(q, frame)
        if not (np.all(np.isfinite(pose.translation)) and np.all(np.isfinite(pose.rotation))):
            raise UnsafeUpdateError("refusing the update: its kinematics is not finite")


def verified_urdf(model: RobotModel) -> str:
    """The URDF text of ``model``, once it loads again with finite values (the one way an
    updated model is written). Raises :class:`UnsafeUpdateError`."""
    _check_model(model)
    text = model.to_xml()
    try:
        reloaded = RobotModel.from_xml(text, "<updated URDF>")
    except RcmcalError as exc:
        raise UnsafeUpdateError(f"refusing to write the URDF: it does not load ({exc})") from None
    if any(not math.isfinite(v) for v in reloaded.values.values()):
        raise UnsafeUpdateError("refusing to write the URDF: it holds a non-finite value")
    return text
