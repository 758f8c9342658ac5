"""Resolve ``ROBOT`` (a registered name or a URDF path) into everything the commands need.

A registered robot brings its tip frame, needle axis, home pose, aliases, instrument
parameters and planes. A bare URDF gets defaults, each overridable: the tip frame at the end of
the longest chain, the needle along the tip frame's +z, a well-conditioned home pose
(:func:`well_conditioned_home`) and derived planes. Units: SI.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from rcmcal.descriptors import PlaneSpec, RobotSpec
from rcmcal.errors import RcmcalError, RobotModelError
from rcmcal.planes import WorkingPlane, derive_plane_specs, plane_name
from rcmcal.rcm import DIRECTION_WEIGHT_M, Needle, RcmController, perpendicular_basis
from rcmcal.robot import RobotModel

#: A task needs at least this many movable joints (tip position 3 + needle direction 2).
MIN_MOVABLE_JOINTS = 5
#: Random candidates tried by :func:`well_conditioned_home`, and the fraction of each joint
#: range (about its middle) they are drawn from, so the maneuver keeps room to move.
HOME_CANDIDATES = 400
HOME_RANGE_FRACTION = 0.6
HOME_SEED = 0


@dataclass
class RobotSetup:
    """A robot ready for maneuvers and analysis."""

    name: str
    spec: RobotSpec
    model: RobotModel
    needle: Needle
    home: np.ndarray
    plane_specs: tuple[PlaneSpec, PlaneSpec]
    aliases: dict[str, str] = field(default_factory=dict)
    registered: bool = False

    @property
    def needle_length_m(self) -> float:
        return self.spec.needle_length_m

    @property
    def rcm_distance_m(self) -> float:
        return self.spec.rcm_distance_m

    def controller(
        self, rcm_distance_m: float | None = None, model: RobotModel | None = None
    ) -> RcmController:
        """The software RCM of this robot (optionally on another copy of its model)."""
        needle = self.needle if model is None else self.needle.on(model)
        distance = self.rcm_distance_m if rcm_distance_m is None else rcm_distance_m
        return RcmController(needle, self.home, distance)

    def planes(self, controller: RcmController) -> tuple[WorkingPlane, WorkingPlane]:
        direction = controller.home_state.direction
        return tuple(
            WorkingPlane.from_spec(s, controller.rcm_point, direction) for s in self.plane_specs
        )

    def plane_spec(self, name: str) -> PlaneSpec:
        for spec in self.plane_specs:
            if spec.name == name:
                return spec
        names = ", ".join(s.name for s in self.plane_specs)
        raise RcmcalError(f"robot {self.name} has no plane {name!r} (its planes: {names})")

    # -- parameter names -----------------------------------------------------------------

    def canonical(self, name: str) -> str:
        """URDF parameter name for an alias or a parameter name."""
        resolved = self.aliases.get(name, name)
        self.model.parameter(resolved)
        return resolved

    def display(self, parameter_name: str) -> str:
        """The alias of a parameter when it has one, else its own name."""
        for alias, target in self.aliases.items():
            if target == parameter_name:
                return alias
        return parameter_name

    @property
    def instrument_parameters(self) -> tuple[str, ...]:
        """Canonical names of the instrument parameters."""
        return tuple(self.canonical(n) for n in self.spec.instrument_parameters)


def _parse_axis(text: str) -> tuple[float, float, float]:
    named = {"x": (1, 0, 0), "y": (0, 1, 0), "z": (0, 0, 1)}
    t = text.strip().lower()
    sign = -1.0 if t.startswith("-") else 1.0
    key = t.lstrip("+-")
    if key in named:
        return tuple(sign * v for v in named[key])
    try:
        values = tuple(float(v) for v in re.split(r"[,\s]+", t) if v)
    except ValueError:
        values = ()
    if len(values) != 3 or not any(values):
        raise RcmcalError(
            f"needle axis {text!r}: give x, y, z, -x, ... or three numbers 'ax,ay,az'"
        )
    return values


def parse_home(text: str, model: RobotModel) -> dict[str, float]:
    """``--home``: joint values in degrees (revolute) or mm (prismatic), as a comma list in
    joint order or ``name=value`` pairs."""
    items = [item.strip() for item in text.split(",") if item.strip()]
    pairs: list[tuple[str, str]] = []
    if all("=" in item for item in items):
        pairs = [tuple(item.split("=", 1)) for item in items]
    elif any("=" in item for item in items):
        raise RcmcalError("--home: use either a plain comma list or name=value pairs, not both")
    else:
        if len(items) != model.dof:
            raise RcmcalError(
                f"--home: expected {model.dof} values ({', '.join(model.joint_names)}), got {len(items)}"
            )
        pairs = list(zip(model.joint_names, items))
    home = {}
    for name, value in pairs:
        name = name.strip()
        joint = model.movable_joint(name) if name in model.joint_names else None
        if joint is None:
            raise RcmcalError(
                f"--home: unknown joint {name!r} (joints: {', '.join(model.joint_names)})"
            )
        try:
            number = float(value)
        except ValueError:
            raise RcmcalError(f"--home: {value!r} is not a number") from None
        home[name] = number * 1e-3 if joint.type == "prismatic" else math.radians(number)
    return home


def task_conditioning(needle: Needle, q: np.ndarray) -> float:
    """Smallest singular value of the needle task Jacobian at ``q`` (m per unit joint): the
    5-D task (tip, needle direction), or the 6-D one (roll held) for six or more joints."""
    state = needle.state(q)
    basis = np.eye(3) if needle.robot.dof >= 6 else perpendicular_basis(state.direction)
    jac = needle.task_jacobian(q, basis)
    return float(np.linalg.svd(jac, compute_uv=False)[-1])


def well_conditioned_home(model: RobotModel, needle: Needle, seed: int = HOME_SEED) -> np.ndarray:
    """A home pose within the joint limits, away from singularities of the 5-D needle task.

    Candidates are the zero pose and the middle of the joint ranges (when within limits) and
    :data:`HOME_CANDIDATES` seeded random poses drawn from the middle :data:`HOME_RANGE_FRACTION`
    of every range (continuous joints: +-pi). The winner maximises the smallest singular value
    of the task Jacobian (:func:`task_conditioning`; angular rows weighted by
    :data:`~rcmcal.rcm.DIRECTION_WEIGHT_M`): the direction the needle task is weakest in.
    """
    lower = np.maximum(model.lower, -math.pi)
    upper = np.minimum(model.upper, math.pi)
    middle, half = 0.5 * (lower + upper), 0.5 * (upper - lower) * HOME_RANGE_FRACTION
    rng = np.random.default_rng(seed)
    candidates = [np.zeros(model.dof), middle]
    candidates += list(middle + half * rng.uniform(-1.0, 1.0, (HOME_CANDIDATES, model.dof)))
    best, best_score = None, -1.0
    for q in candidates:
        if model.limit_violations(q):
            continue
        score = task_conditioning(needle, q)
        if score > best_score:
            best, best_score = q, score
    if best is None or best_score < 1e-6 * DIRECTION_WEIGHT_M:
        raise RcmcalError(
            f"{model.source}: found no pose where the needle can be moved in all 5 task "
            "directions (tip position and needle direction); give one with --home"
        )
    aligned = _axis_aligned(model, needle, best)
    if aligned is not None and task_conditioning(needle, aligned) >= HOME_ALIGNED_KEEP * best_score:
        return aligned
    return best


#: An axis-aligned home is preferred when it keeps this fraction of the best conditioning.
HOME_ALIGNED_KEEP = 0.5


def _snap_rotation(rotation: np.ndarray) -> np.ndarray | None:
    """The signed permutation matrix nearest to ``rotation`` (None when ambiguous)."""
    snapped = np.zeros((3, 3))
    used = set()
    for col in range(3):
        row = int(np.argmax(np.abs(rotation[:, col])))
        if row in used:
            return None
        used.add(row)
        snapped[row, col] = np.sign(rotation[row, col])
    return snapped if np.linalg.det(snapped) > 0 else None


def _axis_aligned(model: RobotModel, needle: Needle, q: np.ndarray) -> np.ndarray | None:
    """``q`` turned, tip in place, so the tip frame's axes lie along world axes: the working
    planes then get names (xz, yz, ...) and the tool's own axes lie in them."""
    from rcmcal.errors import ManeuverError
    from rcmcal.rcm import solve_needle_pose

    pose = model.frame_pose(q, needle.frame_id)
    target = _snap_rotation(pose.rotation)
    if target is None:
        return None
    direction = target @ needle.axis
    try:
        aligned = solve_needle_pose(
            needle,
            pose.translation.copy(),
            direction,
            q,
            "the axis-aligned home",
            target if model.dof >= 6 else None,
        )
    except ManeuverError:
        return None
    return None if model.limit_violations(aligned) else aligned


def resolve_robot(
    robot: str,
    tip_frame: str | None = None,
    needle_axis: str | None = None,
    home: str | None = None,
    needle_length_m: float | None = None,
    rcm_distance_m: float | None = None,
    instrument: Sequence[str] | None = None,
    registry=None,  # noqa: ANN001 - rcmcal.plugins.PluginRegistry
    spec: RobotSpec | None = None,
) -> RobotSetup:
    """Resolve a registered robot name or a URDF path, applying the overrides.

    ``spec`` declares the robot directly (e.g. from a YAML robot spec); ``robot`` is then only
    used in messages.
    """
    from rcmcal.plugins import default_registry

    registry = registry or default_registry()
    looks_like_path = robot.endswith(".urdf") or "/" in robot or Path(robot).exists()
    if spec is not None:
        registered = True
    elif robot in registry.robots and not Path(robot).is_file():
        spec, registered = registry.robot(robot), True
    elif looks_like_path:
        model = RobotModel.load(robot)
        spec, registered = (
            RobotSpec(
                name=model.name,
                description=f"URDF {robot}",
                urdf=robot,
                tip_frame=model.longest_chain_end(),
            ),
            False,
        )
    else:
        registry.robot(robot)  # raises "unknown robot" with the registered names
        raise AssertionError
    model = RobotModel.load(spec.urdf)
    if model.dof < MIN_MOVABLE_JOINTS:
        raise RobotModelError(
            f"{robot} has {model.dof} movable joint(s); a software RCM needs at least "
            f"{MIN_MOVABLE_JOINTS} (tip position and needle direction)"
        )
    changes = {}
    if tip_frame:
        changes["tip_frame"] = tip_frame
    if needle_axis:
        changes["needle_axis"] = _parse_axis(needle_axis)
    if needle_length_m is not None:
        changes["needle_length_m"] = needle_length_m
    if rcm_distance_m is not None:
        changes["rcm_distance_m"] = rcm_distance_m
    if instrument:
        changes["instrument_parameters"] = tuple(instrument)
    elif not registered:
        tip = changes.get("tip_frame", spec.tip_frame)
        changes["instrument_parameters"] = default_instrument_parameters(model, tip)
    if changes:
        spec = _replace(spec, **changes)
    from rcmcal.robotspec import check_spec

    check_spec(spec, model, f"robot {robot}", check_home=registered and not home)
    if not 0 < spec.rcm_distance_m < spec.needle_length_m:
        raise RcmcalError(
            f"the RCM distance from the tip ({spec.rcm_distance_m * 1e3:g} mm) must lie between 0 "
            f"and the needle length ({spec.needle_length_m * 1e3:g} mm)"
        )
    needle = Needle(model, spec.tip_frame, np.array(spec.needle_axis, dtype=float))
    if home:
        q_home = model.configuration(parse_home(home, model))
    elif registered:
        q_home = model.configuration(spec.home)
    else:
        q_home = well_conditioned_home(model, needle)
    problems = model.limit_violations(q_home)
    if problems:
        raise RcmcalError(f"the home pose is outside the joint limits: {problems[0]}")
    direction = needle.state(q_home).direction
    if spec.planes and not (tip_frame or needle_axis or home):
        if len(spec.planes) != 2:
            raise RcmcalError(
                f"robot {spec.name} must fix exactly two planes, not {len(spec.planes)}"
            )
        plane_specs = tuple(spec.planes)
    else:
        plane_specs = derive_plane_specs(direction)
    aliases = dict(spec.aliases)
    for target in aliases.values():
        model.parameter(target)
    for name in spec.instrument_parameters:
        model.parameter(aliases.get(name, name))
    for spec_plane in plane_specs:
        expected = plane_name(np.array(spec_plane.normal), spec_plane.name)
        if expected in ("xy", "xz", "yz") and expected != spec_plane.name:
            raise RcmcalError(f"plane {spec_plane.name!r} has a normal that names it {expected!r}")
    return RobotSetup(spec.name, spec, model, needle, q_home, plane_specs, aliases, registered)


def default_instrument_parameters(model: RobotModel, tip_frame: str) -> tuple[str, ...]:
    """What a new instrument (needle holder, cannula) changes, for a robot that does not say.

    The translations of the fixed joints between the last movable joint and the tip: all three
    of the one that places the tip, the non-zero ones of the others. When the tip sits on a
    moving link, the three translations of the last movable joint. The one rule of
    ``rcmcal protocol`` on a bare URDF and of ``rcmcal new-plugin``.
    """
    tool = model.tool_joints(tip_frame)
    if not tool:
        parent = model.parent_joint(tip_frame)
        return tuple(f"{parent}.{axis}" for axis in "xyz") if parent else ()
    names = [
        f"{joint}.{axis}"
        for joint in tool[:-1]
        for axis in "xyz"
        if abs(model.parameter(f"{joint}.{axis}").nominal) > 1e-12
    ]
    return tuple(names + [f"{tool[-1]}.{axis}" for axis in "xyz"])


def _replace(spec: RobotSpec, **changes) -> RobotSpec:  # noqa: ANN003
    from dataclasses import replace

    return replace(spec, **changes)
