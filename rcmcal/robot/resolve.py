"""The one robot resolver: ``ROBOT`` (or a protocol's robot) -> :class:`~rcmcal.robot.setup.RobotSetup`.

:func:`resolve_robot` turns a command line's ``ROBOT`` (a registered name, a URDF or xacro path,
a YAML robot spec) into a setup, with the user's overrides; :func:`resolve_declared` does the
same for a robot a document declares (a calibration protocol: its tip frame, needle, home pose,
aliases, planes and URDF checksum, as plain values). The registered robots come in as an
argument (``registered``: name -> :class:`~rcmcal.robot.spec.RobotSpec`, the plugin
registry's table at the command line's edge): this package knows no plugin manager. Each
resolves one URDF load: a model already loaded (a bare URDF's, a YAML spec's) is modelled on
its chain without reading the file again. Units: SI, except a document's home pose (mm, deg).
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from rcmcal.errors import RobotModelError, UnknownNameError
from rcmcal.geometry.plane import PlaneSpec
from rcmcal.robot.description import DESCRIPTION_SUFFIXES, DescriptionOptions
from rcmcal.robot.model import RobotModel, structure_mismatch
from rcmcal.robot.mount import no_needle_warning, tip_has_needle
from rcmcal.robot.setup import Overrides, RobotSetup, setup_robot
from rcmcal.robot.spec import RobotSpec, load_robot_spec_and_model
from rcmcal.robot.tip_choice import choose_tip, gripper_joints
from rcmcal.units import joint_scale, joint_unit

#: A ``ROBOT`` ending so is a YAML robot spec.
SPEC_SUFFIXES = (".yaml", ".yml")
#: Why the tip frame is the one it is, by where the spec comes from.
PLUGIN_TIP = "the robot's plugin declares it"
SPEC_TIP = "the robot spec declares it"


@dataclass(frozen=True)
class ResolvedRobot:
    """A robot argument resolved: its spec, whether it is declared (registered, or a YAML
    spec: its home pose and instrument parameters are used), why its tip frame is the one it
    is, and the URDF when it is already loaded (``None``: load ``spec.urdf``)."""

    spec: RobotSpec
    registered: bool
    tip_frame_reason: str
    model: RobotModel | None = None
    derive_home: bool = False  #: a YAML spec without ``home``: the bare URDF's derived home


def looks_like_path(robot: str) -> bool:
    """A description file's name (suffix or folder) or an existing file, not a robot name."""
    return robot.endswith(DESCRIPTION_SUFFIXES) or "/" in robot or Path(robot).is_file()


def registered_robot(name: str, registered: Mapping[str, RobotSpec]) -> RobotSpec:
    """The registered robot ``name``, else "unknown robot" with the registered names."""
    try:
        return registered[name]
    except KeyError:
        known = ", ".join(sorted(registered)) or "none"
        raise UnknownNameError(
            f"unknown robot {name!r} (registered: {known}; see `rcmcal robots`)"
        ) from None


def lookup_robot(
    robot: str,
    registered: Mapping[str, RobotSpec],
    tip_frame: str | None = None,
    description: DescriptionOptions | None = None,
    spec_file: str | None = None,
) -> ResolvedRobot:
    """A YAML robot spec (``spec_file``, or ``robot`` ending in .yaml/.yml), a description
    file, or a name looked up in ``registered``.

    An existing file is a file; when it also is a registered name, a warning says so.
    ``tip_frame`` (an override) skips the default tip choice of a bare URDF.
    """
    if spec_file or robot.endswith(SPEC_SUFFIXES):
        spec, whole = load_robot_spec_and_model(spec_file or robot)
        return ResolvedRobot(spec, True, SPEC_TIP, whole, derive_home=not spec.home)
    if looks_like_path(robot):
        bare_name = not robot.endswith(DESCRIPTION_SUFFIXES) and "/" not in robot
        if bare_name and robot in registered:
            warnings.warn(
                f"{robot!r} is both a file here and a registered robot; using the file "
                f"(to use the registered robot, run from another folder)",
                stacklevel=2,
            )
        return bare_description(robot, tip_frame, description)
    return ResolvedRobot(registered_robot(robot, registered), True, PLUGIN_TIP)


def bare_description(
    path: str, tip_frame: str | None = None, description: DescriptionOptions | None = None
) -> ResolvedRobot:
    """The derived spec of a bare URDF (or xacro) file: the default tip and its reason."""
    whole = RobotModel.load(path, description=description)
    if tip_frame:
        tip, reason = tip_frame, "given"
    else:
        tip, reason = choose_tip(whole.all_joints, whole.link_names()[0], path)
    model = whole.on_chain(tip)  # the same text, no second expansion
    grippers = gripper_joints(model.chain)
    if grippers:
        warnings.warn(
            f"the chain to the tip {tip!r} contains gripper-like joints "
            f"({', '.join(grippers)}); give the arm's tool frame as the tip frame",
            stacklevel=2,
        )
    if not tip_has_needle(model, tip):
        warnings.warn(no_needle_warning(path, tip), stacklevel=2)
    spec = RobotSpec(name=model.name, description=f"URDF {path}", urdf=path, tip_frame=tip)
    return ResolvedRobot(spec, False, reason, model)


def resolve_robot(
    robot: str,
    registered: Mapping[str, RobotSpec],
    tip_frame: str | None = None,
    needle_axis: str | None = None,
    home: str | None = None,
    needle_length_m: float | None = None,
    rcm_distance_m: float | None = None,
    instrument: Sequence[str] | None = None,
    description: DescriptionOptions | None = None,
    spec_file: str | None = None,
) -> RobotSetup:
    """Resolve ``robot`` (a registered name, a description path or a YAML robot spec),
    applying the overrides (SI; text as typed for ``needle_axis`` and ``home``).

    ``registered``: the registered robots by name. ``spec_file`` declares the robot with a
    YAML robot spec; ``robot`` is then only used in messages. ``description``: xacro
    arguments and package paths.
    """
    resolved = lookup_robot(robot, registered, tip_frame, description, spec_file)
    overrides = Overrides(
        tip_frame, needle_axis, home, needle_length_m, rcm_distance_m, instrument, description
    )
    setup = setup_robot(
        resolved.spec, overrides, resolved.registered, resolved.model, resolved.derive_home
    )
    setup.tip_frame_reason = "given" if tip_frame else resolved.tip_frame_reason
    return setup


# -- a robot a document declares -------------------------------------------------------------


@dataclass(frozen=True)
class DeclaredRobot:
    """A robot as a calibration protocol declares it, in plain values (SI, but the home pose).

    Attributes:
        name: the robot's name (looked up in the registered robots to find its URDF).
        urdf: the URDF path the document names ("" when none).
        checksum: the URDF structure it was made for (:attr:`RobotModel.checksum`).
        home: ``(joint, value, unit)`` of the home pose, ``unit`` ``mm`` for prismatic joints
            and ``deg`` for revolute ones.
        tip_frame, needle_axis, aliases, instrument_parameters, planes, needle_length_m,
            rcm_distance_m: as in :class:`~rcmcal.robot.spec.RobotSpec`.
    """

    name: str
    urdf: str
    checksum: str
    tip_frame: str
    needle_axis: tuple[float, float, float]
    home: tuple[tuple[str, float, str], ...]
    aliases: Mapping[str, str]
    instrument_parameters: tuple[str, ...]
    planes: tuple[PlaneSpec, ...]
    needle_length_m: float
    rcm_distance_m: float


def resolve_declared(
    declared: DeclaredRobot,
    robot: str | None,
    registered: Mapping[str, RobotSpec],
    loaded: RobotModel | None = None,
) -> RobotSetup:
    """The robot ``declared`` was made for, with its tip frame, needle, home pose, aliases,
    instrument parameters and planes.

    ``robot`` (a registered name, a URDF path or a YAML robot spec) overrides where the URDF
    is found; else the declared name is looked up in ``registered``, else the declared
    ``urdf`` path is used. ``loaded``: that URDF already loaded (nominal values, e.g. the
    model the protocol was just analysed from), not read again. Raises
    :class:`~rcmcal.errors.RobotModelError` when the URDF is missing or has another structure.
    """
    urdf, whole = (
        (str(loaded.source), loaded) if loaded else _declared_urdf(declared, robot, registered)
    )
    source = f"the protocol of {declared.name!r}"
    if whole.checksum != declared.checksum:
        raise RobotModelError(structure_mismatch(source, declared.checksum, whole.checksum))
    spec = RobotSpec(
        name=declared.name,
        description=f"from protocol of {declared.name}",
        urdf=urdf,
        tip_frame=declared.tip_frame,
        needle_axis=declared.needle_axis,
        home=_home_si(declared.home, whole),
        aliases=declared.aliases,
        instrument_parameters=declared.instrument_parameters,
        planes=declared.planes,
        needle_length_m=declared.needle_length_m,
        rcm_distance_m=declared.rcm_distance_m,
    )
    model = whole.on_chain(spec.tip_frame)
    if declared.name not in registered and not tip_has_needle(model, spec.tip_frame):
        warnings.warn(no_needle_warning(urdf, spec.tip_frame), stacklevel=2)
    setup = setup_robot(spec, Overrides(), True, model)
    setup.tip_frame_reason = SPEC_TIP
    return setup


def _declared_urdf(
    declared: DeclaredRobot, robot: str | None, registered: Mapping[str, RobotSpec]
) -> tuple[str, RobotModel]:
    """The URDF of a declared robot, ``robot``'s, the registered one's or its own: the path
    and the whole file loaded."""
    name = robot or declared.name
    if name in registered and not Path(name).is_file():
        urdf = registered[name].urdf
    elif robot and robot.endswith(SPEC_SUFFIXES):
        spec, whole = load_robot_spec_and_model(robot)
        return spec.urdf, whole
    else:
        urdf = robot or declared.urdf
    if not urdf or not Path(urdf).is_file():
        raise RobotModelError(
            f"cannot find the URDF of robot {name!r} ({urdf or 'no urdf in the protocol'}); "
            "give the robot name or URDF path"
        )
    return str(urdf), RobotModel.load(urdf)


def _home_si(home: Sequence[tuple[str, float, str]], model: RobotModel) -> dict[str, float]:
    """A declared home pose (mm, deg) in SI, each joint's unit checked against its type."""
    values = {}
    for i, (joint, value, unit) in enumerate(home):
        if joint not in model.joint_names:
            raise RobotModelError(
                f"protocol home[{i}].joint: {joint!r} is not a movable joint of the robot"
            )
        kind = model.movable_joint(joint).type
        if unit != joint_unit(kind):
            raise RobotModelError(
                f"protocol home[{i}].unit: joint {joint} is {kind}, its unit is "
                f"{joint_unit(kind)}, not {unit}"
            )
        values[joint] = value * joint_scale(kind)
    return values
