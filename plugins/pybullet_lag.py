"""Why a joint of the PyBullet dry run cannot follow its command, in words.

When a joint trails its command, :func:`lag_reason` weighs what its motor has to overcome at
that sample against its URDF effort limit: the description's ``<dynamics damping>`` at the
commanded velocity, its ``friction``, the inertia of the links it moves (PyBullet's mass
matrix) at the commanded acceleration, and gravity (when the dry run applies it). The largest names the cause and what to change.
Units: SI inside (N m, rad/s, kg m^2); the message in N m, deg/s and deg/s^2.
"""

from __future__ import annotations

import math
from collections.abc import Collection
from dataclasses import dataclass
from typing import Any

#: A load above this share of the effort limit is the cause (below: the timing is too tight).
CAUSE_SHARE = 0.5


@dataclass(frozen=True)
class JointLoad:
    """What one joint's motor has to give at a sample (N m; the commanded motion in rad/s,
    rad/s^2)."""

    name: str
    effort_nm: float
    damping_nm: float
    friction_nm: float
    inertia_nm: float
    gravity_nm: float
    velocity: float
    acceleration: float
    damping: float
    inertia_kg_m2: float


def joint_load(
    pb: Any, client: int, body: int, index: int, motion: tuple[float, float]
) -> JointLoad:
    """The load of joint ``index`` of ``body`` at its current state, moving at ``motion``
    (commanded velocity, acceleration)."""
    info = pb.getJointInfo(body, index, physicsClientId=client)
    movable = [
        i
        for i in range(pb.getNumJoints(body, physicsClientId=client))
        if pb.getJointInfo(body, i, physicsClientId=client)[2] != pb.JOINT_FIXED
    ]
    positions = [float(s[0]) for s in pb.getJointStates(body, movable, physicsClientId=client)]
    at = movable.index(index)
    inertia = float(pb.calculateMassMatrix(body, positions, physicsClientId=client)[at][at])
    zeros = [0.0] * len(positions)
    held = pb.calculateInverseDynamics(body, positions, zeros, zeros, physicsClientId=client)
    velocity, acceleration = (abs(v) for v in motion)
    damping, friction, effort = float(info[6]), float(info[7]), float(info[10])
    return JointLoad(
        info[1].decode(),
        effort,
        damping * velocity,
        friction,
        inertia * acceleration,
        abs(float(held[at])),  # what holding the pose against gravity takes (0 without)
        velocity,
        acceleration,
        damping,
        inertia,
    )


def lag_reason(load: JointLoad, default_inertia: Collection[str]) -> str:
    """Why ``load``'s joint lags and what to change (``default_inertia``: the links that had
    no ``<inertial>`` and got the dry run's default)."""
    deg = math.degrees(1.0)
    effort = load.effort_nm
    parts = {
        "damping": load.damping_nm,
        "friction": load.friction_nm,
        "inertia": load.inertia_nm,
        "gravity": load.gravity_nm,
    }
    cause = max(parts, key=lambda k: parts[k])
    if effort > 0 and parts[cause] < CAUSE_SHARE * effort:
        return (
            f"it needs about {sum(parts.values()):.3g} N m of its {effort:.3g} N m effort limit "
            f"(damping {load.damping_nm:.3g}, friction {load.friction_nm:.3g}, inertia "
            f"{load.inertia_nm:.3g}, gravity {load.gravity_nm:.3g}): the timing asks more than position control gives; slow "
            "the maneuver down (--joint-limits with lower velocity or acceleration limits)"
        )
    if cause == "damping":
        return (
            f'its <dynamics damping="{load.damping:g}"> takes {load.damping_nm:.3g} N m at the '
            f"commanded {load.velocity * deg:.3g} deg/s, against its effort limit "
            f"{effort:.3g} N m; lower the URDF's damping (a real controller compensates it), "
            "raise <limit effort>, or slow the maneuver down (--joint-limits)"
        )
    if cause == "friction":
        return (
            f'its <dynamics friction="{load.friction_nm:g}"> exceeds what its effort limit '
            f"{effort:.3g} N m leaves; lower the URDF's friction or raise <limit effort>"
        )
    if cause == "gravity":
        return (
            f"holding it against gravity takes {load.gravity_nm:.3g} N m of its effort limit "
            f"{effort:.3g} N m; raise <limit effort>, check the links' <inertial> masses, or "
            "run the dry run without gravity (a real controller compensates it)"
        )
    defaults = f" ({', '.join(sorted(default_inertia))} had none)" if default_inertia else ""
    return (
        f"the links it moves weigh {load.inertia_kg_m2:.3g} kg m^2 about it: at the commanded "
        f"{load.acceleration * deg:.3g} deg/s^2 that takes {load.inertia_nm:.3g} N m of its "
        f"{effort:.3g} N m effort limit; check the links' <inertial> masses{defaults}, raise "
        "<limit effort>, or slow the maneuver down (--joint-limits with acceleration limits)"
    )
