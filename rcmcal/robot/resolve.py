"""``ROBOT`` -> :class:`~rcmcal.robot.setup.RobotSetup`: the name lookup, with its registry.

:func:`lookup_robot` turns a registered name or a description path (URDF, xacro) into a
resolved :class:`~rcmcal.robot.spec.RobotSpec`, taking the registry explicitly;
:func:`rcmcal.robot.setup.setup_robot` builds the setup from it. :func:`resolve_robot` does
both (the default registry is used only when a name has to be looked up).
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from rcmcal.robot.description import (
    DESCRIPTION_SUFFIXES,
    DescriptionOptions,
    choose_tip,
    gripper_joints,
)
from rcmcal.robot.model import RobotModel
from rcmcal.robot.setup import Overrides, RobotSetup, setup_robot
from rcmcal.robot.spec import RobotSpec


@dataclass(frozen=True)
class ResolvedRobot:
    """A robot argument resolved: its spec, whether it is registered, and (bare URDFs) the
    model already loaded and why its tip frame was chosen."""

    spec: RobotSpec
    registered: bool
    tip_frame_reason: str
    model: RobotModel | None = None


def looks_like_path(robot: str) -> bool:
    """A description file's name (suffix or folder) or an existing file, not a robot name."""
    return robot.endswith(DESCRIPTION_SUFFIXES) or "/" in robot or Path(robot).is_file()


def lookup_robot(
    robot: str,
    registry,  # noqa: ANN001 - rcmcal.plugin.manager.PluginRegistry, or None: the installed one
    tip_frame: str | None = None,
    description: DescriptionOptions | None = None,
) -> ResolvedRobot:
    """A registered name (looked up in ``registry``) or a description file.

    An existing file is a file; when it also is a registered name, a warning says so.
    ``tip_frame`` (an override) skips the default tip choice of a bare URDF.
    """
    if looks_like_path(robot):
        bare_name = not robot.endswith(DESCRIPTION_SUFFIXES) and "/" not in robot
        if registry is None and bare_name:
            from rcmcal.plugin.manager import default_registry

            registry = default_registry()
        if bare_name and robot in registry.robots:
            warnings.warn(
                f"{robot!r} is both a file here and a registered robot; using the file "
                f"(to use the registered robot, run from another folder)",
                stacklevel=2,
            )
        return bare_description(robot, tip_frame, description)
    if registry is None:
        from rcmcal.plugin.manager import default_registry

        registry = default_registry()
    spec = registry.robot(robot)  # raises "unknown robot" with the registered names
    return ResolvedRobot(spec, True, "the robot's plugin declares it")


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
    spec = RobotSpec(name=model.name, description=f"URDF {path}", urdf=path, tip_frame=tip)
    return ResolvedRobot(spec, False, reason, model)


def resolve_robot(
    robot: str,
    tip_frame: str | None = None,
    needle_axis: str | None = None,
    home: str | None = None,
    needle_length_m: float | None = None,
    rcm_distance_m: float | None = None,
    instrument: Sequence[str] | None = None,
    registry=None,  # noqa: ANN001 - rcmcal.plugin.manager.PluginRegistry; default: the installed one
    spec: RobotSpec | None = None,
    description: DescriptionOptions | None = None,
) -> RobotSetup:
    """Resolve a registered robot name or a description path, applying the overrides.

    ``spec`` declares the robot directly (e.g. from a YAML robot spec); ``robot`` is then only
    used in messages. ``description``: xacro arguments and package paths.
    """
    if spec is not None:
        resolved = ResolvedRobot(spec, True, "the robot spec declares it")
    else:
        resolved = lookup_robot(robot, registry, tip_frame, description)
    overrides = Overrides(
        tip_frame, needle_axis, home, needle_length_m, rcm_distance_m, instrument, description
    )
    setup = setup_robot(resolved.spec, overrides, resolved.registered, resolved.model)
    reason = "given" if tip_frame else resolved.tip_frame_reason
    setup.tip_frame_reason = reason
    return setup
