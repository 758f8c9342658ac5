"""Joint acceleration limits (and tighter velocity limits) beyond the URDF's, and the
accelerations of a sampled trajectory.

A URDF declares each joint's velocity limit but no acceleration limit. Those come from a
MoveIt-style ``joint_limits.yaml`` (``rcmcal calibrate --joint-limits FILE``, or the rig file's
``robot: joint_limits: FILE``)::

    joint_limits:
      shoulder:                      # a joint of the robot's URDF
        has_velocity_limits: true
        max_velocity: 1.0            # rad/s (m/s for a prismatic joint)
        has_acceleration_limits: true
        max_acceleration: 2.0        # rad/s^2 (m/s^2 for a prismatic joint)

or from a robot driver that declares them (its ``joint_limits`` attribute: the same mapping, or
a :class:`JointLimits`). Where several sources limit a joint, the smallest limit applies; a
file's velocity limit only ever tightens the URDF's. A joint no source names has no
acceleration limit. The other MoveIt keys (position, jerk and effort limits, the default
scaling factors) are accepted and not used. A joint of the URDF off the modelled chain (a
gripper, say) is ignored; a name the URDF does not have is an error. A mimic joint's limit
bounds its leader by ``limit / |multiplier|``.

Accelerations (:func:`joint_accelerations`) are second differences of the sampled trajectory
at its own time stamps (which need not be evenly spaced)::

    v_k = (q_{k+1} - q_k) / (t_{k+1} - t_k)
    a_k = 2 (v_k - v_{k-1}) / (t_{k+1} - t_{k-1})

The robot is at rest before the first sample and after the last (it waits at the start pose,
and stops at the end): the first and last samples' accelerations are the step from rest to
the first velocity and from the last velocity to rest, ``v_0 / dt_0`` and ``v_last / dt_last``.
Running a trajectory ``s`` times slower divides its velocities by ``s`` and its accelerations
by ``s**2`` (:func:`acceleration_stretch`).

Units: SI (rad, m, s); accelerations in rad/s^2 or m/s^2 per joint type.
"""

from __future__ import annotations

import difflib
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from rcmcal.documents import At, Field, Schema, kind_of, quote, read_yaml_file
from rcmcal.errors import RcmcalError

if TYPE_CHECKING:  # the model imports Pinocchio; limits files are read without it
    from rcmcal.robot.model import RobotModel

#: Largest joint limits file read, bytes (a robot's limits fit in a few kB).
LIMITS_FILE_BYTES = 1 << 20
#: Plausible joint positions (``min_position``, ``max_position``): rad or m, within this of 0.
POSITION_RANGE = 100.0
#: Margin kept below a joint's acceleration limit when a maneuver's timing is stretched.
ACCELERATION_MARGIN = 1.05
#: The limits rcmcal uses, checked when their ``has_*_limits`` flag is true (or absent and the
#: value given): plausible in SI (rad or m per s, s^2), beyond them a typo or a hostile file (a
#: 5e-324 acceleration limit makes a trajectory of infinite duration). MoveIt writes
#: ``max_acceleration: 0`` beside ``has_acceleration_limits: false``: then it is not read.
LIMITS = {
    "velocity": Field("max_velocity", "number", "rad/s or m/s", low=1e-5, high=1e3),
    "acceleration": Field("max_acceleration", "number", "rad/s^2 or m/s^2", low=1e-5, high=1e5),
}
LIMIT_RANGES = {kind: (f.low, f.high, f.unit) for kind, f in LIMITS.items()}
_POSITION = {"kind": "number", "unit": "rad or m", "low": -POSITION_RANGE, "high": POSITION_RANGE}
#: One joint's entry in a joint_limits.yaml (MoveIt's keys; the unused ones are accepted).
JOINT = Schema(
    (
        Field("has_velocity_limits", "boolean", default=None),
        Field("max_velocity", default=None),
        Field("has_acceleration_limits", "boolean", default=None),
        Field("max_acceleration", default=None),
        Field("has_deceleration_limits", default=None),
        Field("max_deceleration", default=None),
        Field("has_jerk_limits", default=None),
        Field("max_jerk", default=None),
        Field("has_effort_limits", default=None),
        Field("max_effort", default=None),
        Field("has_position_limits", "boolean", default=None),
        Field("min_position", default=None, **_POSITION),
        Field("max_position", default=None, **_POSITION),
        Field("angle_wraparound", default=None),
    )
)
TOP = Schema(
    (
        Field("joint_limits", "mapping", means="of joint names"),
        Field("default_velocity_scaling_factor", default=None),
        Field("default_acceleration_scaling_factor", default=None),
    )
)
JOINT_KEYS, TOP_KEYS = JOINT.keys, TOP.keys


class JointLimitsError(RcmcalError):
    """A joint limits file or declaration that cannot be used."""


@dataclass(frozen=True)
class JointLimits:
    """Limits by joint name, SI.

    Attributes:
        max_velocity: rad/s or m/s; tightens the URDF's velocity limit where smaller.
        max_acceleration: rad/s^2 or m/s^2.
        source: where they come from (a file name, a driver), for messages.
    """

    max_velocity: Mapping[str, float] = field(default_factory=dict)
    max_acceleration: Mapping[str, float] = field(default_factory=dict)
    source: str = "joint limits"

    def __bool__(self) -> bool:
        return bool(self.max_velocity or self.max_acceleration)

    def tightest(self, other: JointLimits | None) -> JointLimits:
        """Both sets of limits at once: per joint the smaller of the two."""
        if not other:
            return self
        if not self:
            return other

        def merge(a: Mapping[str, float], b: Mapping[str, float]) -> dict[str, float]:
            merged = dict(a)
            for name, value in b.items():
                merged[name] = min(value, merged.get(name, math.inf))
            return merged

        return JointLimits(
            merge(self.max_velocity, other.max_velocity),
            merge(self.max_acceleration, other.max_acceleration),
            f"{self.source} and {other.source}",
        )

    def velocities(self, model: RobotModel) -> np.ndarray:
        """Velocity limit per joint of ``model.joint_names``: the URDF's or these, the smaller."""
        return np.minimum(model.velocity_limits, self._on_model(model, self.max_velocity))

    def accelerations(self, model: RobotModel) -> np.ndarray:
        """Acceleration limit per joint of ``model.joint_names`` (infinite where none)."""
        return self._on_model(model, self.max_acceleration)

    def check(self, model: RobotModel) -> JointLimits:
        """Raise :class:`JointLimitsError` for a joint name the robot's URDF does not have."""
        self._on_model(model, self.max_velocity)
        self._on_model(model, self.max_acceleration)
        return self

    def _on_model(self, model: RobotModel, limits: Mapping[str, float]) -> np.ndarray:
        by_name = {j.name: j for j in model.all_joints}
        values = np.full(len(model.joint_names), math.inf)
        for name, value in limits.items():
            joint = by_name.get(name)
            if joint is None:
                close = difflib.get_close_matches(name, list(by_name), n=1)
                hint = f"; did you mean {close[0]}?" if close else ""
                raise JointLimitsError(
                    f"{self.source}: joint_limits.{name}: the robot has no joint {quote(name)} "
                    f"(its joints: {', '.join(model.joint_names)}){hint}"
                )
            if joint.mimic is not None:  # |a_follower| = |multiplier| |a_leader|
                name = joint.mimic.joint
                if joint.mimic.multiplier == 0:
                    continue
                value = value / abs(joint.mimic.multiplier)
            if name in model.joint_names:  # joints off the modelled chain never move
                i = model.joint_names.index(name)
                values[i] = min(values[i], value)
        return values


def load_joint_limits(path: str | os.PathLike) -> JointLimits:
    """Read a MoveIt-style ``joint_limits.yaml`` (see the module docstring)."""
    source = str(path)
    document = read_yaml_file(path, "joint limits file", JointLimitsError, limit=LIMITS_FILE_BYTES)
    return parse_joint_limits(document, source)


def parse_joint_limits(document: Any, source: str = "joint limits") -> JointLimits:
    """:class:`JointLimits` from a parsed ``joint_limits.yaml`` document (``{joint_limits:
    {NAME: {...}}}``), or from its inner ``{NAME: {...}}`` mapping (a driver's declaration)."""
    if isinstance(document, JointLimits):
        return document
    at = At(source, JointLimitsError)
    if not isinstance(document, Mapping):
        at.fail(f"expected a mapping with joint_limits, got {kind_of(document)}")
    joints = TOP.read(document, at)["joint_limits"] if "joint_limits" in document else document
    velocity: dict[str, float] = {}
    acceleration: dict[str, float] = {}
    for name, entry in joints.items():
        if not isinstance(name, str) or not name:
            at.fail(f"joint_limits: joint names must be text, got {quote(name)}")
        joint = at.child(f"joint_limits.{name}")
        values = JOINT.read(entry, joint)
        low, high = values["min_position"], values["max_position"]
        if low is not None and high is not None and low > high:
            at.fail(f"{joint.name('min_position')} is above {joint.name('max_position')}")
        for kind, target in (("velocity", velocity), ("acceleration", acceleration)):
            value = _limit(values, kind, joint)
            if value is not None:
                target[name] = value
    return JointLimits(velocity, acceleration, source)


def _limit(values: Mapping[str, Any], kind: str, at: At) -> float | None:
    """The joint's ``max_KIND`` when its ``has_KIND_limits`` flag says it has one."""
    flag, limit = f"has_{kind}_limits", LIMITS[kind]
    has = values[flag] if values[flag] is not None else values[limit.key] is not None
    if not has:
        return None
    if values[limit.key] is None:
        at.fail(f"{at.name(flag)} is true but {at.name(limit.key)} is missing")
    return limit.check(values[limit.key], at)


# -- accelerations of a sampled trajectory ------------------------------------------------------


def joint_accelerations(q: np.ndarray, times_s: np.ndarray) -> np.ndarray:
    """(N, nq) accelerations at each sample (rad/s^2 or m/s^2), at rest before the first and
    after the last sample (see the module docstring); zeros for fewer than two samples."""
    q = np.asarray(q, dtype=float)
    t = np.asarray(times_s, dtype=float)
    if len(q) < 2:
        return np.zeros_like(q)
    dt = np.diff(t)
    velocity = np.diff(q, axis=0) / dt[:, None]
    rest = np.zeros((1, q.shape[1]))
    padded = np.vstack([rest, velocity, rest])  # rest before sample 0 and after sample N-1
    spans = np.concatenate([[dt[0]], dt, [dt[-1]]])  # the rest lasts one step on either side
    return 2.0 * np.diff(padded, axis=0) / (spans[:-1] + spans[1:])[:, None]


def acceleration_stretch(
    q: np.ndarray, times_s: np.ndarray, limits: np.ndarray
) -> tuple[float, int | None]:
    """How much slower a trajectory must run for every joint's acceleration to stay within
    ``limits`` (per joint; with :data:`ACCELERATION_MARGIN`), and the index of the joint that
    decides (1.0 and None: fast enough as planned)."""
    limits = np.asarray(limits, dtype=float)
    if len(q) < 2 or not np.isfinite(limits).any():
        return 1.0, None
    ratio = np.abs(joint_accelerations(q, times_s)).max(axis=0) / limits
    worst = int(np.argmax(ratio))
    if ratio[worst] * ACCELERATION_MARGIN <= 1.0:
        return 1.0, None
    return float(math.sqrt(ratio[worst] * ACCELERATION_MARGIN)), worst


def acceleration_problem(
    joint_names: Sequence[str],
    joint_types: Sequence[str],
    q: np.ndarray,
    times_s: np.ndarray,
    limits: np.ndarray,
    source: str = "",
) -> str | None:
    """One line naming the joint, sample, acceleration and limit of the worst excess over
    ``limits`` (per joint), or None when every sample keeps within them."""
    limits = np.asarray(limits, dtype=float)
    if len(q) < 2 or not np.isfinite(limits).any():
        return None
    accelerations = np.abs(joint_accelerations(q, times_s))
    over = accelerations / limits
    k, i = np.unravel_index(int(np.argmax(over)), over.shape)
    if over[k, i] <= 1 + 1e-9:
        return None
    unit = "m/s^2" if joint_types[i] == "prismatic" else "rad/s^2"
    where = f"sample {k}"
    if k == 0:
        where += " (starting from rest)"
    elif k == len(q) - 1:
        where += " (stopping at the end)"
    origin = f" ({source})" if source else ""
    return (
        f"joint {quote(joint_names[i])} accelerates at {accelerations[k, i]:.4g} {unit} at {where}, "
        f"above its acceleration limit {limits[i]:.4g} {unit}{origin}"
    )
