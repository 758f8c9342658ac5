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

import logging
import math
import os
import tempfile
from collections.abc import Sequence
from pathlib import Path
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
#: The instrument assembly a dry run rehearses unless told otherwise (``seed``, ``perfect``).
DEFAULT_ASSEMBLY_SEED = 0

OPTIONS = (
    DriverOption(
        "seed",
        "int",
        DEFAULT_ASSEMBLY_SEED,
        help="random instrument assembly of the physical robot (the rehearsed one)",
        minimum=0,
    ),
    DriverOption("perfect", "bool", False, help="rehearse the nominal robot, no assembly errors"),
    DriverOption("urdf", "str", None, help="URDF of the physical robot (default: nominal + seed)"),
    DriverOption(
        "package_path",
        "str",
        None,
        help=f"folders holding the meshes' ROS packages ({os.pathsep!r}-separated)",
    ),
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
        seed: int = DEFAULT_ASSEMBLY_SEED,
        urdf: str | None = None,
        perfect: bool = False,
        package_path: str | None = None,
        max_tracking_deg: float = 0.5,
        max_tracking_mm: float = 0.5,
        max_model_mismatch_mm: float = 0.01,
        gravity: bool = False,
        joint_limits: JointLimits | None = None,
    ) -> None:
        self.setup = setup
        self.limits = joint_limits  #: the rig's joint limits (accelerations), or None
        self.assembly_seed: int | None = None  #: the rehearsed assembly's seed (None: none)
        if urdf is not None:
            self._load_physical(urdf)
        elif perfect:
            self.physical = setup.model
        else:
            from rcmcal.sim.world import random_assembly

            self.physical = setup.model.with_deltas(random_assembly(setup, seed))
            self.assembly_seed = seed
        #: what is rehearsed, for the outputs' marks (``rcmcal calibrate --dry-run``)
        self.rehearsal = {
            "driver": "pybullet",
            "assembly_seed": self.assembly_seed,
            "perfect": urdf is None and perfect,
            "physical_urdf": urdf,
        }
        self.package_paths = [p for p in (package_path or "").split(os.pathsep) if p]
        self.package_paths += list(setup.model.description.package_paths)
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
        from rcmcal_plugins.pybullet_urdf import captured_output, prepare_urdf, pybullet_reason

        source = str(self.physical.source)
        prepared = prepare_urdf(self.physical.to_xml(), source, self.package_paths)
        for note in prepared.notes():
            logging.getLogger(__name__).warning(note)
        printed: list[str] = []  # PyBullet's banner and parser messages: kept off stderr
        with tempfile.TemporaryDirectory() as folder, captured_output(printed):
            import pybullet

            self._pb = pybullet
            self._client = pybullet.connect(pybullet.DIRECT)
            path = Path(folder, "physical.urdf")
            path.write_text(prepared.text, encoding="utf-8")
            try:
                self._body = pybullet.loadURDF(
                    str(path),
                    useFixedBase=True,
                    flags=pybullet.URDF_USE_SELF_COLLISION
                    | pybullet.URDF_USE_SELF_COLLISION_EXCLUDE_PARENT,
                    physicsClientId=self._client,
                )
            except pybullet.error as exc:
                load_error: str | None = str(exc).rstrip(".")
            else:
                load_error = None
        if load_error is not None:
            reason = pybullet_reason(printed)
            raise RcmcalError(
                f"PyBullet cannot load {source}: {load_error}" + (f" ({reason})" if reason else "")
            )
        self._pb.setTimeStep(TIME_STEP_S, physicsClientId=self._client)
        self._pb.setGravity(0, 0, -self.gravity_m_s2, physicsClientId=self._client)
        self._joints, self._links = self._index_joints()
        self.default_inertia = set(prepared.default_inertia)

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
            self._check_tracking(joint_names, k, q, np.asarray(times_s), reached[-1])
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
        self, names: Sequence[str], k: int, q: np.ndarray, times_s: np.ndarray, reached: np.ndarray
    ) -> None:
        for j, (name, want, got) in enumerate(zip(names, q[k], reached)):
            kind = self.physical.movable_joint(name).type
            if abs(want - got) > self.tracking[kind]:
                unit, scale = ("mm", 1e3) if kind == "prismatic" else ("deg", math.degrees(1.0))
                raise ManeuverError(
                    f"dry run: joint {name!r} trails its command by {abs(want - got) * scale:.3g} "
                    f"{unit} at sample {k} (at most {self.tracking[kind] * scale:.3g} {unit}): "
                    + self._lag_reason(
                        name, q[max(0, k - 2) : k + 1, j], times_s[max(0, k - 2) : k + 1]
                    )
                )

    def _lag_reason(self, name: str, q: np.ndarray, times_s: np.ndarray) -> str:
        """Why joint ``name`` lags (:mod:`rcmcal_plugins.pybullet_lag`), from its last commanded
        samples ``q`` at ``times_s``."""
        from rcmcal_plugins.pybullet_lag import joint_load, lag_reason

        steps = np.diff(times_s)
        velocity = float(np.diff(q)[-1] / steps[-1]) if len(q) > 1 else 0.0
        acceleration = 0.0
        if len(q) > 2:
            acceleration = float(
                (np.diff(q)[-1] / steps[-1] - np.diff(q)[-2] / steps[-2]) / steps[-1]
            )
        load = joint_load(
            self._pb, self._client, self._body, self._joints[name], (velocity, acceleration)
        )
        return lag_reason(load, self.default_inertia)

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
