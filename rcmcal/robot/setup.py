"""Build a :class:`RobotSetup`, everything the commands need, from a resolved :class:`RobotSpec`.

No registry here: :mod:`rcmcal.robot.resolve` turns ``ROBOT`` (a registered name, a URDF or xacro
path, a YAML robot spec) into a spec and calls :func:`setup_robot`. A registered robot brings its tip frame,
needle axis, home pose, aliases, instrument parameters and planes. A bare URDF gets defaults,
each overridable: the tip frame of :func:`rcmcal.robot.tip_choice.choose_tip`, the needle along
the tip frame's +z, a well-conditioned home pose (:func:`well_conditioned_home`) and derived
planes. Units: SI.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from rcmcal.errors import ArgumentError, RcmcalError, RobotModelError
from rcmcal.geometry.plane import (
    Plane,
    PlaneSpec,
    derive_plane_specs,
    parse_axis,
    plane_name,
)
from rcmcal.robot.description import DescriptionOptions
from rcmcal.robot.home import well_conditioned_home
from rcmcal.robot.home_report import HomeReport
from rcmcal.robot.model import RobotModel
from rcmcal.robot.rcm import Needle, RcmController
from rcmcal.robot.spec import MIN_MOVABLE_JOINTS, RobotSpec
from rcmcal.units import joint_scale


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

    def home_report(self) -> HomeReport:
        """The home pose's figures: needle tip and RCM in the base frame, clearance,
        singularity measure, each plane's joint travel (:mod:`rcmcal.robot.home_report`)."""
        from rcmcal.robot.home_report import home_report

        normals = {s.name: np.array(s.normal, dtype=float) for s in self.plane_specs}
        return home_report(
            self.model,
            self.needle,
            self.home,
            self.rcm_distance_m,
            self.needle_length_m,
            normals,
        )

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
        q_home = well_conditioned_home(
            model, needle, rcm_distance_m=spec.rcm_distance_m, needle_length_m=spec.needle_length_m
        )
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
