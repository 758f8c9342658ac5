"""Software RCM: joint configurations that pivot the needle about the remote center of motion.

The task of a 5-joint robot is 5-D: the tip position (3) and the needle direction (2; the roll
about the needle is free, it cannot be controlled). A robot with six or more joints also holds
the roll: the tool turns rigidly by the pivot rotation, as an SRCM controller of an arm does,
so an error in the tool keeps its direction relative to the plane (docs/analysis.md,
Method step 3; the paper's Table 2 relies on it). Any further redundancy (seven or more joints)
is resolved by the smallest joint motion: damped least squares on Pinocchio frame Jacobians, each sample
starting from the previous one.

Units: metres and radians.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from rcmcal.errors import ManeuverError
from rcmcal.geometry.pivot import (  # noqa: F401 - the maneuver defaults, also importable from here
    DEFAULT_AMPLITUDE_RAD,
    DEFAULT_FRAME_RATE_HZ,
    DEFAULT_PERIOD_S,
    DEFAULT_REPETITIONS,
    pivot_angles,
)
from rcmcal.robot.limits import JointLimits, acceleration_problem, acceleration_stretch
from rcmcal.robot.model import RobotModel

#: Tip position residual (m) and direction residual (rad) an IK solution must reach.
IK_TOLERANCE = 1e-12
IK_MAX_ITERATIONS = 60
#: Damping of the least-squares step (dimensionless, relative to the task scale).
IK_DAMPING = 1e-9
#: Length (m) that weighs direction errors against position errors in the IK.
DIRECTION_WEIGHT_M = 0.05
#: Largest joint step of one IK iteration (m or rad); larger steps are scaled down.
IK_MAX_STEP = 0.2

#: Largest joint change between consecutive samples a driver accepts (rad or m): a trajectory
#: that jumps more is refused before anything moves.
MAX_JOINT_STEP_RAD = math.radians(3.0)
MAX_JOINT_STEP_M = 0.005


def rotation_about(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation matrix about a unit ``axis`` by ``angle`` (rad)."""
    return pin.exp3(np.asarray(axis, dtype=float) * angle)


def perpendicular_basis(direction: np.ndarray) -> np.ndarray:
    """(2, 3) orthonormal rows perpendicular to a unit ``direction``."""
    d = np.asarray(direction, dtype=float)
    helper = np.zeros(3)
    helper[int(abs(d).argmin())] = 1.0
    b1 = cross3(d, helper)
    b1 /= math.sqrt(b1 @ b1)
    return np.array([b1, cross3(d, b1)])


def cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a x b`` of two 3-vectors (``np.cross`` costs ~40 us a call; this ~2 us: the IK's
    inner loop calls it once per iteration)."""
    a0, a1, a2 = a
    b0, b1, b2 = b
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


@dataclass(frozen=True)
class NeedleState:
    """Needle tip position (m) and unit direction hub -> tip, world frame."""

    tip: np.ndarray
    direction: np.ndarray

    def point_at(self, distance_from_tip: float) -> np.ndarray:
        """The point on the needle line ``distance_from_tip`` (m) back from the tip."""
        return self.tip - distance_from_tip * self.direction


@dataclass
class Needle:
    """The needle of a robot: its tip frame and its axis in that frame."""

    robot: RobotModel
    tip_frame: str
    axis: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))

    def __post_init__(self) -> None:
        self.frame_id = self.robot.frame_id(self.tip_frame)
        axis = np.asarray(self.axis, dtype=float)
        norm = np.linalg.norm(axis)
        if axis.shape != (3,) or norm < 1e-12:
            raise ManeuverError(f"needle axis must be a non-zero 3-vector, got {self.axis!r}")
        self.axis = axis / norm

    def on(self, robot: RobotModel) -> Needle:
        """The same needle on another (e.g. perturbed) copy of the robot."""
        return Needle(robot, self.tip_frame, self.axis)

    def state(self, q: np.ndarray) -> NeedleState:
        pose = self.robot.frame_pose(q, self.frame_id)
        return NeedleState(pose.translation.copy(), pose.rotation @ self.axis)

    def states(self, trajectory: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Tips (N, 3) and directions (N, 3) along a joint trajectory (N, nq)."""
        tips = np.empty((len(trajectory), 3))
        directions = np.empty((len(trajectory), 3))
        model, data, fid = self.robot.model, self.robot.data, self.frame_id
        for k, q in enumerate(trajectory):
            pin.forwardKinematics(model, data, self.robot.pinocchio_q(q))
            pose = pin.updateFramePlacement(model, data, fid)
            tips[k] = pose.translation
            directions[k] = pose.rotation @ self.axis
        return tips, directions

    def maneuver_states(self, maneuver: Maneuver) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`states` along a maneuver, each distinct configuration computed once."""
        tips, directions = self.states(maneuver.distinct_q)
        return tips[maneuver.sample_index], directions[maneuver.sample_index]

    def task_jacobian(self, q: np.ndarray, basis: np.ndarray) -> np.ndarray:
        """(3 + len(basis), nv) Jacobian of the tip velocity and of the angular velocity's
        components along ``basis`` (two unit vectors perpendicular to the needle when the roll
        is free, the identity when it is held)."""
        jac = self.robot.frame_jacobian(q, self.frame_id)
        return np.vstack([jac[:3], DIRECTION_WEIGHT_M * (basis @ jac[3:])])


def solve_needle_pose(
    needle: Needle,
    target_tip: np.ndarray,
    target_direction: np.ndarray,
    q_start: np.ndarray,
    what: str = "the target pose",
    target_rotation: np.ndarray | None = None,
) -> np.ndarray:
    """Joint configuration putting the tip at ``target_tip`` with the needle along
    ``target_direction``, starting from ``q_start``. With ``target_rotation`` (the tip frame's
    world orientation) the roll is held too; otherwise it is free. Raises ManeuverError.

    Damped Newton steps on the task Jacobian; one Pinocchio call per iteration (the frame
    Jacobian, which also places the frame)."""
    robot, frame_id, axis = needle.robot, needle.frame_id, needle.axis
    q = np.array(q_start, dtype=float)
    target_direction = target_direction / math.sqrt(target_direction @ target_direction)
    basis = np.eye(3) if target_rotation is not None else perpendicular_basis(target_direction)
    damping = (IK_DAMPING**2) * np.eye(3 + len(basis))
    error_norm = math.inf
    for _ in range(IK_MAX_ITERATIONS):
        full = robot.frame_jacobian(q, frame_id)
        pose = robot.data.oMf[frame_id]
        position_error = target_tip - pose.translation
        rotation = pose.rotation
        if target_rotation is not None:
            direction_error = pin.log3(target_rotation @ rotation.T)
        else:
            # the rotation vector turning the needle onto the target, less its roll component
            direction_error = basis @ cross3(rotation @ axis, target_direction)
        position_sq = float(position_error @ position_error)
        direction_sq = float(direction_error @ direction_error)
        error_norm = math.sqrt(position_sq + DIRECTION_WEIGHT_M**2 * direction_sq)
        if position_sq < IK_TOLERANCE**2 and direction_sq < IK_TOLERANCE**2:
            return q
        jac = np.concatenate((full[:3], DIRECTION_WEIGHT_M * (basis @ full[3:])))
        error = np.concatenate((position_error, DIRECTION_WEIGHT_M * direction_error))
        step = jac.T @ np.linalg.solve(jac @ jac.T + damping, error)
        largest = float(abs(step).max())
        if largest > IK_MAX_STEP:
            step *= IK_MAX_STEP / largest
        q = q + step  # every coordinate is a revolute or prismatic joint: integration is a sum
    if error_norm < 1e-9:  # converged to numerical precision, just short of the strict bound
        return q
    raise ManeuverError(
        f"inverse kinematics did not converge for {what}: residual {error_norm * 1e3:.3g} mm "
        f"after {IK_MAX_ITERATIONS} iterations (pose unreachable or singular)"
    )


@dataclass(frozen=True)
class Maneuver:
    """The joint trajectory of a symmetric pivot about the RCM point in one plane.

    Attributes:
        plane_name: name of the working plane.
        normal: unit pivot axis = plane normal (world).
        angles_rad: commanded pivot angle per sample.
        times_s: sample times.
        q: (N, nq) joint configurations of the software model.
        joint_names: names of the columns of ``q``.
        rcm_point: the software RCM point (world, m).
        rcm_distance_m: RCM distance from the tip.
        distinct_q: the distinct configurations of ``q`` (a repeated pivot revisits them).
        sample_index: ``q == distinct_q[sample_index]``.
        velocity_stretch: how much slower than planned the maneuver runs so that every joint
            stays within its velocity limit (the URDF's, or a tighter one of the joint limits)
            and its acceleration limit (of the joint limits) (1.0: as planned).
        limiting_joint: the joint that decided the stretch (None when not stretched).
        limited_by: ``"velocity"`` or ``"acceleration"``: which of its limits decided.
    """

    plane_name: str
    normal: np.ndarray
    angles_rad: np.ndarray
    times_s: np.ndarray
    q: np.ndarray
    joint_names: tuple[str, ...]
    rcm_point: np.ndarray
    rcm_distance_m: float
    distinct_q: np.ndarray
    sample_index: np.ndarray
    velocity_stretch: float = 1.0
    limiting_joint: str | None = None
    limited_by: str | None = None


class RcmController:
    """Software RCM for one robot: the needle and the RCM point defined at a home pose."""

    def __init__(
        self,
        needle: Needle,
        home: np.ndarray,
        rcm_distance_m: float,
        hold_roll: bool | None = None,
    ) -> None:
        """``hold_roll``: keep the tool's roll about the needle (default: when the robot has
        six or more joints)."""
        self.needle = needle
        self.robot = needle.robot
        self.home = np.asarray(home, dtype=float)
        self.rcm_distance_m = float(rcm_distance_m)
        problems = self.robot.limit_violations(self.home)
        if problems:
            raise ManeuverError(f"the home pose is outside the joint limits: {problems[0]}")
        self.hold_roll = self.robot.dof >= 6 if hold_roll is None else hold_roll
        if self.hold_roll and self.robot.dof < 6:
            raise ManeuverError("holding the needle's roll needs at least six joints")
        self.home_state = needle.state(self.home)
        self.home_rotation = self.robot.frame_pose(self.home, needle.frame_id).rotation.copy()
        self.rcm_point = self.home_state.point_at(self.rcm_distance_m)

    def pose_at(self, normal: np.ndarray, angle_rad: float, q_start: np.ndarray) -> np.ndarray:
        """Configuration with the needle pivoted by ``angle_rad`` about ``normal`` through the RCM."""
        pivot = rotation_about(normal, angle_rad)
        direction = pivot @ self.home_state.direction
        tip = self.rcm_point + self.rcm_distance_m * direction
        what = f"pivot angle {math.degrees(angle_rad):+.2f} deg"
        rotation = pivot @ self.home_rotation if self.hold_roll else None
        return solve_needle_pose(self.needle, tip, direction, q_start, what, rotation)

    def maneuver(
        self,
        plane_name: str,
        normal: np.ndarray,
        amplitude_rad: float = DEFAULT_AMPLITUDE_RAD,
        repetitions: int = DEFAULT_REPETITIONS,
        samples_per_cycle: int = int(DEFAULT_PERIOD_S * DEFAULT_FRAME_RATE_HZ),
        period_s: float = DEFAULT_PERIOD_S,
        joint_limits: JointLimits | None = None,
    ) -> Maneuver:
        """The symmetric pivot about ``normal`` (a unit vector perpendicular to the needle),
        slowed down where needed to keep the velocity limits and ``joint_limits``'
        acceleration limits (:func:`velocity_stretch`).

        Raises ManeuverError naming the angle and the joint when a sample leaves the joint
        limits, or the residual when the IK fails.
        """
        normal = np.asarray(normal, dtype=float)
        normal = normal / np.linalg.norm(normal)
        if abs(normal @ self.home_state.direction) > 1e-6:
            raise ManeuverError("the pivot axis must be perpendicular to the needle")
        times, angles = pivot_angles(amplitude_rad, repetitions, samples_per_cycle, period_s)
        distinct, sample_index = self._solve_sweep(plane_name, normal, angles)
        trajectory = distinct[sample_index]
        stretch, joint, limit = velocity_stretch(self.robot, trajectory, times, joint_limits)
        with np.errstate(all="ignore"):  # an infinite stretch: 0 * inf, refused just below
            stretched = times * stretch
        _check_times(stretched, plane_name, joint, limit)
        return Maneuver(
            plane_name=plane_name,
            normal=normal,
            angles_rad=angles,
            times_s=stretched,
            q=trajectory,
            joint_names=self.robot.joint_names,
            rcm_point=self.rcm_point.copy(),
            rcm_distance_m=self.rcm_distance_m,
            distinct_q=distinct,
            sample_index=sample_index,
            velocity_stretch=stretch,
            limiting_joint=joint,
            limited_by=limit,
        )

    def _solve_sweep(
        self, plane_name: str, normal: np.ndarray, angles: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """The distinct configurations of the pivot angles (one sweep's angles are solved once;
        the repetitions reuse them) and each sample's index into them."""
        solved: dict[float, np.ndarray] = {}
        index: dict[float, int] = {}
        sample_index = np.empty(len(angles), dtype=int)
        q_prev, previous = self.home, None  # previous: the (angle, q) visited before q_prev
        angle_prev = 0.0
        for k, angle in enumerate(angles):
            key = round(float(angle), 15)
            if key not in solved:
                start = q_prev
                if previous is not None and previous[0] != angle_prev:
                    # continue the sweep's path linearly in the angle: the inverse kinematics
                    # then starts within a second-order error of the solution
                    slope = (q_prev - previous[1]) / (angle_prev - previous[0])
                    start = q_prev + slope * (float(angle) - angle_prev)
                q = self.pose_at(normal, float(angle), start)
                problems = self.robot.limit_violations(q)
                if problems:
                    raise ManeuverError(
                        f"the maneuver in plane {plane_name} leaves the joint limits at pivot "
                        f"angle {math.degrees(angle):+.2f} deg: {problems[0]}"
                    )
                solved[key] = q
                index[key] = len(index)
            sample_index[k] = index[key]
            if float(angle) != angle_prev:
                previous = (angle_prev, q_prev)
            q_prev, angle_prev = solved[key], float(angle)
        return np.array(list(solved.values())), sample_index


#: Margin kept below a joint's velocity limit when a maneuver's timing is stretched.
VELOCITY_MARGIN = 1.05
#: Longest plausible maneuver, s: a slower one comes from an implausible limit (a velocity of
#: 1e-300 rad/s in a URDF), and its times are never written.
MAX_MANEUVER_S = 3600.0


def _check_times(times_s: np.ndarray, plane: str, joint: str | None, limit: str | None) -> None:
    """Refuse a maneuver whose times are not finite and increasing, or that lasts longer than
    :data:`MAX_MANEUVER_S`."""
    span = float(times_s[-1] - times_s[0]) if len(times_s) else 0.0
    cause = f" (the {limit} limit of joint {joint} slows it)" if joint else ""
    if not np.isfinite(times_s).all() or not math.isfinite(span):
        raise ManeuverError(f"plane {plane}: the maneuver's times are not finite{cause}")
    if span > MAX_MANEUVER_S:
        raise ManeuverError(
            f"plane {plane}: the maneuver would last {span:.3g} s, over {MAX_MANEUVER_S:g} s"
            f"{cause}; check the joint limits"
        )
    if len(times_s) > 1 and not (np.diff(times_s) > 0).all():
        raise ManeuverError(f"plane {plane}: the maneuver's times do not increase{cause}")


def joint_speeds(q: np.ndarray, times_s: np.ndarray) -> np.ndarray:
    """(N - 1, nq) joint speeds between consecutive samples (m/s or rad/s)."""
    dt = np.diff(np.asarray(times_s, dtype=float))
    return np.abs(np.diff(np.asarray(q, dtype=float), axis=0)) / dt[:, None]


def velocity_stretch(
    robot: RobotModel,
    q: np.ndarray,
    times_s: np.ndarray,
    joint_limits: JointLimits | None = None,
) -> tuple[float, str | None, str | None]:
    """How much slower a trajectory must run for every joint to stay within its velocity limit
    (the URDF's, or the tighter one of ``joint_limits``; with :data:`VELOCITY_MARGIN`) and within
    its acceleration limit of ``joint_limits``, the joint that decides and which of its limits
    (``"velocity"`` or ``"acceleration"``); 1.0, None, None: as fast as planned.

    Running ``s`` times slower divides velocities by ``s`` and accelerations by ``s**2``: the
    stretch is the larger of the two that are needed (:mod:`rcmcal.robot.limits`)."""
    if len(q) < 2:
        return 1.0, None, None
    limits = robot.velocity_limits if joint_limits is None else joint_limits.velocities(robot)
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):  # tiny limits: inf,
        ratio = joint_speeds(q, times_s).max(axis=0) / limits  # refused by _check_times
    worst = int(np.argmax(ratio))
    stretch, joint, kind = 1.0, None, None
    if ratio[worst] * VELOCITY_MARGIN > 1.0:
        stretch, joint, kind = (
            float(ratio[worst] * VELOCITY_MARGIN),
            robot.joint_names[worst],
            "velocity",
        )
    if joint_limits is not None:
        with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
            needed, index = acceleration_stretch(q, times_s, joint_limits.accelerations(robot))
        if index is not None and needed > stretch:
            stretch, joint, kind = needed, robot.joint_names[index], "acceleration"
    return stretch, joint, kind


def check_trajectory(
    model: RobotModel,
    joint_names: Sequence[str],
    q: np.ndarray,
    times_s: np.ndarray | None = None,
    joint_limits: JointLimits | None = None,
) -> None:
    """Refuse, before anything moves, a trajectory outside the joint limits, with jumps, or
    (given its ``times_s``) faster than a joint's velocity limit (the URDF's, or the tighter one
    of ``joint_limits``) or accelerating more than ``joint_limits`` allow (second differences
    at the time stamps, from rest and back: :func:`rcmcal.robot.limits.joint_accelerations`)."""
    if tuple(joint_names) != model.joint_names:
        raise ManeuverError(
            f"trajectory joints {list(joint_names)} do not match the robot's {list(model.joint_names)}"
        )
    if not model.within_limits(q):
        for k, sample in enumerate(q):
            problems = model.limit_violations(sample)
            if problems:
                raise ManeuverError(f"refusing to move: sample {k}: {problems[0]}")
    steps = np.abs(np.diff(q, axis=0))
    for i, name in enumerate(joint_names):
        prismatic = model.movable_joint(name).type == "prismatic"
        limit = MAX_JOINT_STEP_M if prismatic else MAX_JOINT_STEP_RAD
        if len(steps) and steps[:, i].max() > limit * (1 + 1e-9):
            k = int(steps[:, i].argmax())
            scale, unit = (1e3, "mm") if prismatic else (math.degrees(1.0), "deg")
            raise ManeuverError(
                f"refusing to move: joint {name!r} jumps by {steps[k, i] * scale:.3g} {unit} "
                f"between samples {k} and {k + 1} (at most {limit * scale:.3g} {unit}); sample "
                "the maneuver more finely (more frames or samples) or pivot less (a smaller "
                "amplitude)"
            )
    if times_s is not None and len(q) >= 2:
        _check_timing(model, joint_names, q, np.asarray(times_s, dtype=float), joint_limits)


def _check_timing(
    model: RobotModel,
    joint_names: Sequence[str],
    q: np.ndarray,
    times_s: np.ndarray,
    joint_limits: JointLimits | None,
) -> None:
    """:func:`check_trajectory`'s time stamps, velocity and acceleration limits."""
    if (
        times_s.shape != (len(q),)
        or not np.isfinite(times_s).all()
        or (np.diff(times_s) <= 0).any()
    ):
        raise ManeuverError(
            f"refusing to move: the trajectory needs {len(q)} finite, increasing time stamps"
        )
    velocity_limits = (
        model.velocity_limits if joint_limits is None else joint_limits.velocities(model)
    )
    speeds = joint_speeds(q, times_s)
    over = speeds / velocity_limits
    k, i = np.unravel_index(int(np.argmax(over)), over.shape)
    if over[k, i] > 1 + 1e-9:
        prismatic = model.movable_joint(joint_names[i]).type == "prismatic"
        scale, unit = (1e3, "mm/s") if prismatic else (math.degrees(1.0), "deg/s")
        raise ManeuverError(
            f"refusing to move: joint {joint_names[i]!r} moves at {speeds[k, i] * scale:.4g} "
            f"{unit} between samples {k} and {k + 1}, above its velocity limit "
            f"{velocity_limits[i] * scale:.4g} {unit}; slow the maneuver down"
        )
    if joint_limits is not None:
        types = [model.movable_joint(name).type for name in joint_names]
        problem = acceleration_problem(
            joint_names, types, q, times_s, joint_limits.accelerations(model), joint_limits.source
        )
        if problem:
            raise ManeuverError(f"refusing to move: {problem}")
