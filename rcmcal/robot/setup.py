"""Build a :class:`RobotSetup`, everything the commands need, from a resolved :class:`RobotSpec`.

No registry here: :mod:`rcmcal.robot.resolve` turns ``ROBOT`` (a registered name, a URDF or xacro
path, a YAML robot spec) into a spec and calls :func:`setup_robot`. A registered robot brings its tip frame,
needle axis, home pose, aliases, instrument parameters and planes. A bare URDF gets defaults,
each overridable: the tip frame of :func:`rcmcal.robot.tip_choice.choose_tip`, the needle along
the tip frame's +z, a well-conditioned home pose (:func:`well_conditioned_home`) and derived
planes. Units: SI.
"""

from __future__ import annotations

import logging
import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np
import pinocchio as pin

from rcmcal.errors import ArgumentError, RcmcalError, RobotModelError
from rcmcal.geometry.plane import (
    Plane,
    PlaneSpec,
    derive_plane_specs,
    parse_axis,
    plane_name,
)
from rcmcal.robot.description import DescriptionOptions
from rcmcal.robot.model import RobotModel
from rcmcal.robot.rcm import DIRECTION_WEIGHT_M, Needle, RcmController, perpendicular_basis
from rcmcal.robot.spec import MIN_MOVABLE_JOINTS, RobotSpec
from rcmcal.units import joint_scale

logger = logging.getLogger(__name__)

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
    #: Why the tip frame is the one it is (``protocol --json`` gives it).
    tip_frame_reason: str = ""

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

    def planes(self, controller: RcmController) -> tuple[Plane, Plane]:
        direction = controller.home_state.direction
        return tuple(Plane.from_spec(s, controller.rcm_point, direction) for s in self.plane_specs)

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


def parse_home(text: str, model: RobotModel) -> dict[str, float]:
    """The ``home`` argument: joint values in degrees (revolute) or mm (prismatic), as a comma
    list in the chain's joint order or ``name=value`` pairs (joints not named stay at 0)."""
    items = [item.strip() for item in text.split(",") if item.strip()]
    named = [item for item in items if "=" in item]
    if named and len(named) != len(items):
        raise ArgumentError("home", "use either a plain comma list or name=value pairs, not both")
    if named:
        pairs = [tuple(part.strip() for part in item.split("=", 1)) for item in items]
    elif len(items) != model.dof:
        raise ArgumentError(
            "home",
            f"expected {model.dof} values ({', '.join(model.joint_names)}), got {len(items)}",
        )
    else:
        pairs = list(zip(model.joint_names, items))
    home = {}
    for name, value in pairs:
        if name not in model.joint_names:
            raise ArgumentError(
                "home",
                f"unknown joint {name!r} (the chain's joints: {', '.join(model.joint_names)})",
            )
        try:
            number = float(value)
        except ValueError:
            raise ArgumentError("home", f"{value!r} is not a number") from None
        if not math.isfinite(number):
            raise ArgumentError("home", f"{name} must be finite, got {value!r}")
        home[name] = number * joint_scale(model.movable_joint(name).type)
    return home


def task_conditioning(needle: Needle, q: np.ndarray) -> float:
    """Smallest singular value of the needle task Jacobian at ``q`` (m per unit joint): the
    5-D task (tip, needle direction), or the 6-D one (roll held) for six or more joints."""
    state = needle.state(q)
    basis = np.eye(3) if needle.robot.dof >= 6 else perpendicular_basis(state.direction)
    jac = needle.task_jacobian(q, basis)
    return float(np.linalg.svd(jac, compute_uv=False)[-1])


#: A home is rejected when its needle, mostly horizontal (direction's vertical part below
#: this), points toward the base's vertical axis within :data:`HOME_COLUMN_ANGLE_DEG`.
HOME_HORIZONTAL_NEEDLE = 0.7
HOME_COLUMN_ANGLE_DEG = 45.0


def home_rejection(model: RobotModel, needle: Needle, q: np.ndarray) -> str | None:
    """The rule a home candidate breaks, or None: ``"below the mounting plane"`` (a moving
    link or the tip on the other side of the base's xy plane than the robot stands on),
    ``"pointing into the robot's column"`` (the needle aims at the base's vertical axis)."""
    pin_model, data = model.model, model.data
    pin.forwardKinematics(pin_model, data, model.pinocchio_q(q))
    pin.updateFramePlacements(pin_model, data)
    side = 1.0 if pin_model.jointPlacements[1].translation[2] >= 0 else -1.0
    for fid, frame in enumerate(pin_model.frames):
        if frame.parentJoint > 0 and side * data.oMf[fid].translation[2] < -1e-9:
            return "below the mounting plane"
    state = needle.state(q)
    toward_axis = -state.tip[:2]
    horizontal = state.direction[:2]
    if (
        abs(state.direction[2]) < HOME_HORIZONTAL_NEEDLE
        and np.linalg.norm(toward_axis) > 1e-9
        and horizontal @ toward_axis
        > math.cos(math.radians(HOME_COLUMN_ANGLE_DEG))
        * np.linalg.norm(horizontal)
        * np.linalg.norm(toward_axis)
    ):
        return "pointing into the robot's column"
    return None


def well_conditioned_home(model: RobotModel, needle: Needle, seed: int = HOME_SEED) -> np.ndarray:
    """A sensible home pose within the joint limits, away from singularities of the needle task.

    Candidates are the zero pose and the middle of the joint ranges (when within limits) and
    :data:`HOME_CANDIDATES` seeded random poses drawn from the middle :data:`HOME_RANGE_FRACTION`
    of every range (continuous joints: +-pi), less those :func:`home_rejection` refuses (the
    rules and counts are logged; when every candidate breaks a rule, the rules are waived with
    a warning). The winner maximises the smallest singular value of the task Jacobian
    (:func:`task_conditioning`; angular rows weighted by :data:`~rcmcal.robot.rcm.DIRECTION_WEIGHT_M`):
    the direction the needle task is weakest in.
    """
    lower = np.maximum(model.lower, -math.pi)
    upper = np.minimum(model.upper, math.pi)
    middle, half = 0.5 * (lower + upper), 0.5 * (upper - lower) * HOME_RANGE_FRACTION
    rng = np.random.default_rng(seed)
    candidates = [np.zeros(model.dof), middle]
    candidates += list(middle + half * rng.uniform(-1.0, 1.0, (HOME_CANDIDATES, model.dof)))
    candidates = [q for q in candidates if not model.limit_violations(q)]
    rejected: dict[str, int] = {}
    sensible = []
    for q in candidates:
        rule = home_rejection(model, needle, q)
        if rule is None:
            sensible.append(q)
        else:
            rejected[rule] = rejected.get(rule, 0) + 1
    if rejected:
        counts = ", ".join(f"{n} {rule}" for rule, n in rejected.items())
        logger.info(
            "home: %d of %d candidates rejected (%s)",
            sum(rejected.values()),
            len(candidates),
            counts,
        )
    if not sensible and candidates:
        warnings.warn(
            f"{model.source}: every home candidate is {', or '.join(rejected)}; "
            "choosing among them anyway (give a home pose)",
            stacklevel=2,
        )
    ranked = _ranked(needle, sensible or candidates)
    if not ranked or ranked[0][0] < 1e-6 * DIRECTION_WEIGHT_M:
        raise RcmcalError(
            f"{model.source}: found no pose where the needle can be moved in all 5 task "
            "directions (tip position and needle direction); give a home pose"
        )
    best_score = ranked[0][0]
    for score, q in ranked[:HOME_ALIGNED_TRIES]:
        if score < HOME_ALIGNED_KEEP * best_score:
            break
        aligned = _axis_aligned(model, needle, q)
        if (
            aligned is not None
            and task_conditioning(needle, aligned) >= HOME_ALIGNED_KEEP * best_score
            and (not sensible or home_rejection(model, needle, aligned) is None)
        ):
            return aligned
    return ranked[0][1]


def _ranked(needle: Needle, candidates: list[np.ndarray]) -> list[tuple[float, np.ndarray]]:
    """The candidates with their task conditioning, best first."""
    scored = [(task_conditioning(needle, q), k) for k, q in enumerate(candidates)]
    return [(score, candidates[k]) for score, k in sorted(scored, key=lambda t: -t[0])]


#: An axis-aligned home is preferred when it keeps this fraction of the best conditioning; the
#: best :data:`HOME_ALIGNED_TRIES` candidates are tried in turn.
HOME_ALIGNED_KEEP = 0.5
HOME_ALIGNED_TRIES = 8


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
    from rcmcal.robot.rcm import solve_needle_pose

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


@dataclass(frozen=True)
class Overrides:
    """What the user may override on any robot (SI units; ``None``: the spec's or the default).

    ``needle_axis`` and ``home`` are text as typed (:func:`rcmcal.geometry.plane.parse_axis`,
    :func:`parse_home`); ``instrument`` lists parameter names or aliases; ``description``
    says how to read a xacro file (arguments, package paths).
    """

    tip_frame: str | None = None
    needle_axis: str | None = None
    home: str | None = None
    needle_length_m: float | None = None
    rcm_distance_m: float | None = None
    instrument: Sequence[str] | None = None
    description: DescriptionOptions | None = None


def setup_robot(
    spec: RobotSpec,
    overrides: Overrides = Overrides(),
    registered: bool = True,
    model: RobotModel | None = None,
    derive_home: bool = False,
) -> RobotSetup:
    """The :class:`RobotSetup` of a resolved robot ``spec`` with ``overrides`` applied.

    ``registered`` is False for a bare URDF (its spec is derived): its instrument parameters
    and home pose are then the defaults. ``model``: the spec's URDF already loaded (read with
    ``overrides.description``; any tip frame), modelled on the final chain without reading the
    file again. ``derive_home``: the spec gives no home pose (a YAML spec without ``home``),
    so it gets a bare URDF's derived one (:func:`well_conditioned_home`), not all zeros.
    """
    tip = overrides.tip_frame or spec.tip_frame
    description = overrides.description or DescriptionOptions()
    if model is None or model.description != description:
        model = RobotModel.load(spec.urdf, tip, description)
    elif model.tip_frame != tip:
        model = model.on_chain(tip)
    if model.dof < MIN_MOVABLE_JOINTS:
        raise RobotModelError(
            f"{spec.name}: the chain to {tip!r} has {model.dof} movable joint(s) "
            f"({', '.join(model.joint_names)}); a software RCM needs at least "
            f"{MIN_MOVABLE_JOINTS} (tip position and needle direction)"
        )
    spec = _with_overrides(spec, overrides, registered, model)
    needle = Needle(model, spec.tip_frame, np.array(spec.needle_axis, dtype=float))
    if overrides.home:
        q_home = model.configuration(parse_home(overrides.home, model))
    elif registered and not derive_home:
        q_home = model.configuration(spec.home)
    else:
        q_home = well_conditioned_home(model, needle)
    problems = model.limit_violations(q_home)
    if problems:
        raise RcmcalError(f"the home pose is outside the joint limits: {problems[0]}")
    keep_planes = not (overrides.tip_frame or overrides.needle_axis or overrides.home)
    plane_specs = _plane_specs(spec, needle.state(q_home).direction, keep_planes)
    aliases = dict(spec.aliases)
    for target in aliases.values():
        model.parameter(target)
    for name in spec.instrument_parameters:
        model.parameter(aliases.get(name, name))
    return RobotSetup(spec.name, spec, model, needle, q_home, plane_specs, aliases, registered)


def _with_overrides(
    spec: RobotSpec, overrides: Overrides, registered: bool, model: RobotModel
) -> RobotSpec:
    changes: dict[str, object] = {}
    if overrides.tip_frame:
        changes["tip_frame"] = overrides.tip_frame
    if overrides.needle_axis:
        changes["needle_axis"] = parse_axis(overrides.needle_axis, "needle_axis")
    if overrides.needle_length_m is not None:
        changes["needle_length_m"] = overrides.needle_length_m
    if overrides.rcm_distance_m is not None:
        changes["rcm_distance_m"] = overrides.rcm_distance_m
    if overrides.instrument:
        changes["instrument_parameters"] = tuple(overrides.instrument)
    elif not registered:
        tip = changes.get("tip_frame", spec.tip_frame)
        changes["instrument_parameters"] = default_instrument_parameters(model, tip)
    spec = replace(spec, **changes) if changes else spec
    from rcmcal.robot.spec import check_spec

    check_spec(spec, model, f"robot {spec.name}", check_home=registered and not overrides.home)
    if not 0 < spec.rcm_distance_m < spec.needle_length_m:
        raise RcmcalError(
            f"the RCM distance from the tip ({spec.rcm_distance_m * 1e3:g} mm) must lie between 0 "
            f"and the needle length ({spec.needle_length_m * 1e3:g} mm)"
        )
    return spec


def _plane_specs(spec: RobotSpec, direction: np.ndarray, keep: bool) -> tuple[PlaneSpec, PlaneSpec]:
    """The spec's planes (unless ``keep`` is False), else two derived from the needle."""
    if spec.planes and keep:
        if len(spec.planes) != 2:
            raise RcmcalError(
                f"robot {spec.name} must fix exactly two planes, not {len(spec.planes)}"
            )
        plane_specs = tuple(spec.planes)
    else:
        plane_specs = derive_plane_specs(direction)
    for spec_plane in plane_specs:
        expected = plane_name(np.array(spec_plane.normal), spec_plane.name)
        if expected in ("xy", "xz", "yz") and expected != spec_plane.name:
            raise RcmcalError(f"plane {spec_plane.name!r} has a normal that names it {expected!r}")
    return plane_specs


def default_instrument_parameters(model: RobotModel, tip_frame: str) -> tuple[str, ...]:
    """What a new instrument (needle holder, cannula) changes, for a robot that does not say.

    The fixed joints between the last movable joint and the tip form one rigid tool; its
    translation is what an instrument changes, and the three translations of the joint that
    places the tip span it (the translations of the tool's other joints act along the same
    directions: adding them would make the set unidentifiable). When the tip sits on a moving
    link, the three translations of the last movable joint. The one rule of
    ``rcmcal protocol`` on a bare URDF and of ``rcmcal new-plugin``.
    """
    tool = model.tool_joints(tip_frame)
    joint = tool[-1] if tool else model.parent_joint(tip_frame)
    return tuple(f"{joint}.{axis}" for axis in "xyz") if joint else ()
