"""Builtin robot driver ``pybullet``: a physics dry run before a real robot moves.

``pip install 'rcmcal[pybullet]'``. The physical robot (the nominal URDF with a random
instrument assembly drawn from ``seed``, or the URDF given as ``urdf``) is loaded into PyBullet
in headless ``DIRECT`` mode and executes each commanded trajectory under position control,
with the URDF's velocity and effort limits. The driver returns the joint states PyBullet
reached, and refuses (nothing further moves) when:

- the trajectory leaves the joint limits, jumps, or exceeds the velocity limits or the
  acceleration limits of the rig's ``joint_limits`` (the same check a real driver runs);
- two links that are not parent and child collide (their ``<collision>`` shapes);
- a joint trails its command by more than ``max_tracking_deg`` / ``max_tracking_mm``: the
  timing asks more than the motors give;
- PyBullet's own URDF parser places the tip differently from rcmcal's Pinocchio model (more
  than ``max_model_mismatch_mm``): a second, independent reading of the description.

Units: options in mm, degrees, s; SI inside.
"""

from __future__ import annotations

import math
import os
import tempfile
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from rcmcal.plugin import (
    DriverOption,
    ManeuverError,
    RcmcalError,
    RobotDriverSpec,
    check_trajectory,
    hookimpl,
)

if TYPE_CHECKING:
    from rcmcal.plugin import JointLimits, RobotSetup

#: PyBullet's default physics step, s.
TIME_STEP_S = 1.0 / 240.0

OPTIONS = (
    DriverOption(
        "seed", "int", None, help="random instrument assembly of the physical robot", minimum=0
    ),
    DriverOption("urdf", "str", None, help="URDF of the physical robot (default: nominal + seed)"),
    DriverOption(
        "max_tracking_deg", "float", 0.5, "deg", "largest lag of a revolute joint", minimum=0.0
    ),
    DriverOption(
        "max_tracking_mm", "float", 0.5, "mm", "largest lag of a prismatic joint", minimum=0.0
    ),
    DriverOption("gravity", "bool", False, help="apply gravity (only meaningful with inertias)"),
    DriverOption(
        "max_model_mismatch_mm",
        "float",
        0.01,
        "mm",
        "PyBullet vs Pinocchio tip position",
        minimum=0.0,
    ),
)


class PyBulletRobot:
    """The physical robot in PyBullet (see the module docstring)."""

    def __init__(
        self,
        setup: RobotSetup,
        seed: int | None = None,
        urdf: str | None = None,
        max_tracking_deg: float = 0.5,
        max_tracking_mm: float = 0.5,
        max_model_mismatch_mm: float = 0.01,
        gravity: bool = False,
        joint_limits: JointLimits | None = None,
    ) -> None:
        self.setup = setup
        self.limits = joint_limits  #: the rig's joint limits (accelerations), or None
        if urdf is not None:
            self._load_physical(urdf)
        elif seed is not None:
            from rcmcal.sim.world import random_assembly

            self.physical = setup.model.with_deltas(random_assembly(setup, seed))
        else:
            self.physical = setup.model
        self.tracking = {
            "revolute": math.radians(max_tracking_deg),
            "prismatic": max_tracking_mm * 1e-3,
        }
        self.tracking["continuous"] = self.tracking["revolute"]
        self.max_mismatch_m = max_model_mismatch_mm * 1e-3
        self.reached: np.ndarray | None = None  #: the states of the last execution (sim cameras)
        # a real controller compensates gravity; PyBullet gives links without <inertial> 1 kg
        self.gravity_m_s2 = 9.81 if gravity else 0.0
        self._client = None

    def _load_physical(self, urdf: str) -> None:
        """The robot of ``urdf`` as the physical one of the setup: the chain to the same tip
        with the same movable joints (names and types; the values may differ), else one line
        naming the file."""
        from rcmcal.robot.model import RobotModel

        setup = self.setup
        where = f"robot driver 'pybullet': urdf={urdf}"
        tip = setup.model.tip_frame or setup.model.longest_chain_end()
        try:
            physical = RobotModel.load(urdf).on_chain(tip)
        except RcmcalError as exc:
            raise RcmcalError(f"{where} is not a description of {setup.name}: {exc}") from None
        expected = {(j.name, j.type) for j in setup.model.chain if j.movable}
        found = {(j.name, j.type) for j in physical.chain if j.movable}
        if expected != found:
            missing = ", ".join(sorted(f"{n} ({t})" for n, t in expected - found)) or "none"
            extra = ", ".join(sorted(f"{n} ({t})" for n, t in found - expected)) or "none"
            raise RcmcalError(
                f"{where} is not a description of {setup.name}: its chain to {tip!r} lacks "
                f"the joints {missing} and has {extra} instead; give this robot's physical URDF"
            )
        self.physical = physical

    # -- the PyBullet world ---------------------------------------------------------------

    def _connect(self) -> None:
        from rcmcal.io import quiet_fd

        with quiet_fd(1):  # PyBullet prints to the C stdout: keep --json clean
            import pybullet

            self._pb = pybullet
            self._client = pybullet.connect(pybullet.DIRECT)
            with tempfile.NamedTemporaryFile("w", suffix=".urdf", delete=False) as handle:
                handle.write(self.physical.to_xml())
            try:
                self._body = pybullet.loadURDF(
                    handle.name,
                    useFixedBase=True,
                    flags=pybullet.URDF_USE_SELF_COLLISION
                    | pybullet.URDF_USE_SELF_COLLISION_EXCLUDE_PARENT,
                    physicsClientId=self._client,
                )
            except pybullet.error as exc:
                raise RcmcalError(f"PyBullet cannot load {self.physical.source}: {exc}") from None
            finally:
                os.unlink(handle.name)
        self._pb.setTimeStep(TIME_STEP_S, physicsClientId=self._client)
        self._pb.setGravity(0, 0, -self.gravity_m_s2, physicsClientId=self._client)
        self._joints, self._links = self._index_joints()

    def _index_joints(self) -> tuple[dict[str, int], dict[str, int]]:
        pb, joints, links = self._pb, {}, {}
        self._limits: dict[
            str, tuple[float, float]
        ] = {}  # name -> (effort, velocity) from the URDF
        for index in range(pb.getNumJoints(self._body, physicsClientId=self._client)):
            info = pb.getJointInfo(self._body, index, physicsClientId=self._client)
            joints[info[1].decode()] = index
            links[info[12].decode()] = index
            self._limits[info[1].decode()] = (float(info[10]), float(info[11]))
        missing = [n for n in self.physical.joint_names if n not in joints]
        if missing:
            raise RcmcalError(f"PyBullet did not load the joints {', '.join(missing)}")
        return joints, links

    def close(self) -> None:
        if self._client is not None:
            self._pb.disconnect(physicsClientId=self._client)
            self._client = None

    # -- execution --------------------------------------------------------------------------

    def execute(self, joint_names: Sequence[str], times_s: np.ndarray, q: np.ndarray) -> np.ndarray:
        """Run the trajectory (one row of joint values per sample, rad or m); the reached states."""
        q = np.asarray(q, dtype=float)
        check_trajectory(self.setup.model, joint_names, q, np.asarray(times_s), self.limits)
        if self._client is None:
            self._connect()
        self._check_model(joint_names, q[0])
        indices = [self._joints[name] for name in joint_names]
        for index, value in zip(indices, q[0]):
            self._pb.resetJointState(self._body, index, float(value), physicsClientId=self._client)
        self._pb.performCollisionDetection(physicsClientId=self._client)
        self._check_self_collision(0)  # the start pose itself
        reached = [q[0].copy()]
        for k in range(1, len(q)):
            steps = max(1, round(float(times_s[k] - times_s[k - 1]) / TIME_STEP_S))
            self._drive(indices, joint_names, q[k])
            for _ in range(steps):
                self._pb.stepSimulation(physicsClientId=self._client)
            reached.append(self._states(indices))
            self._check_self_collision(k)  # first: a collision also makes the joints lag
            self._check_tracking(joint_names, k, q[k], reached[-1])
        self.reached = np.array(reached)
        return self.reached

    def _drive(self, indices: list[int], names: Sequence[str], target: np.ndarray) -> None:
        for index, name, value in zip(indices, names, target):
            effort, velocity = self._limits[name]
            self._pb.setJointMotorControl2(
                self._body,
                index,
                self._pb.POSITION_CONTROL,
                targetPosition=float(value),
                maxVelocity=velocity,
                force=effort,
                physicsClientId=self._client,
            )

    def _states(self, indices: list[int]) -> np.ndarray:
        states = self._pb.getJointStates(self._body, indices, physicsClientId=self._client)
        return np.array([s[0] for s in states])

    def _check_tracking(
        self, names: Sequence[str], k: int, target: np.ndarray, reached: np.ndarray
    ) -> None:
        for name, want, got in zip(names, target, reached):
            kind = self.physical.movable_joint(name).type
            if abs(want - got) > self.tracking[kind]:
                unit, scale = ("mm", 1e3) if kind == "prismatic" else ("deg", math.degrees(1.0))
                raise ManeuverError(
                    f"dry run: joint {name!r} trails its command by {abs(want - got) * scale:.3g} "
                    f"{unit} at sample {k} (at most {self.tracking[kind] * scale:.3g} {unit}); "
                    "slow the maneuver down or check the velocity and effort limits"
                )

    def _check_self_collision(self, k: int) -> None:
        """Refuse when two links that are not parent and child touch (their URDF ``<collision>``
        shapes; a description without them cannot collide)."""
        contacts = self._pb.getContactPoints(
            bodyA=self._body, bodyB=self._body, physicsClientId=self._client
        )
        if contacts:
            names = {index: name for name, index in self._links.items()}
            a, b = names.get(contacts[0][3], "base"), names.get(contacts[0][4], "base")
            raise ManeuverError(
                f"dry run: links {a!r} and {b!r} collide at sample {k}; nothing further moves"
            )

    def _check_model(self, names: Sequence[str], q0: np.ndarray) -> None:
        """PyBullet's reading of the URDF places the tip where Pinocchio does."""
        for index, value in zip((self._joints[n] for n in names), q0):
            self._pb.resetJointState(self._body, index, float(value), physicsClientId=self._client)
        tip = self.setup.spec.tip_frame
        link = self._links.get(tip)
        if link is None:
            return  # the tip is a joint frame, not a link: nothing to compare directly
        state = self._pb.getLinkState(
            self._body, link, computeForwardKinematics=True, physicsClientId=self._client
        )
        # linkWorldPosition (index 4) is the URDF link frame; index 0 is its centre of mass
        bullet = np.array(state[4])
        pinocchio = self.physical.frame_pose(q0, self.physical.frame_id(tip)).translation
        gap = float(np.linalg.norm(bullet - pinocchio))
        if gap > self.max_mismatch_m:
            raise RcmcalError(
                f"dry run: PyBullet places {tip!r} {gap * 1e3:.3g} mm from rcmcal's model; "
                "the URDF reads differently in the two parsers"
            )


@hookimpl
def rcmcal_robot_drivers() -> list[RobotDriverSpec]:
    return [
        RobotDriverSpec(
            name="pybullet",
            description="physics dry run in PyBullet (headless): limits, tracking, a second model",
            factory=PyBulletRobot,
            options=OPTIONS,
            requires=("pybullet",),
            install_hint="pip install 'rcmcal[pybullet]'",
            context=("joint_limits",),
        )
    ]
