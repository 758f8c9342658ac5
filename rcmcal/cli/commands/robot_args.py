"""Arguments shared by commands that take ``ROBOT``: xacro arguments and package paths, tip
frame, needle, home, RCM distance."""

from __future__ import annotations

import argparse
from collections.abc import Iterator, Mapping
from typing import TYPE_CHECKING, Any

from rcmcal.errors import ArgumentError, RcmcalError

if TYPE_CHECKING:  # the kinematics (Pinocchio) are imported when a command runs, not at start-up
    from rcmcal.robot.description import DescriptionOptions
    from rcmcal.robot.setup import RobotSetup
    from rcmcal.robot.spec import RobotSpec


class RegisteredRobots(Mapping[str, "RobotSpec"]):
    """The installed plugins' robots by name (``default_registry().robots``), the plugins
    discovered on first use: a URDF path or a YAML spec needs none of them."""

    def _table(self) -> Mapping[str, RobotSpec]:
        from rcmcal.plugin.manager import default_registry

        return default_registry().robots

    def __getitem__(self, name: str) -> RobotSpec:
        from rcmcal.plugin.manager import default_registry

        return default_registry().robot(name)  # unknown: one line naming the failed plugins

    def __contains__(self, name: object) -> bool:
        return name in self._table()

    def __iter__(self) -> Iterator[str]:
        return iter(self._table())

    def __len__(self) -> int:
        return len(self._table())


#: What ``--package-path`` is for, unless a command says more.
PACKAGE_PATH_HELP = (
    "folder holding ROS packages for $(find PKG) of a xacro file (repeatable; "
    "ROS_PACKAGE_PATH and AMENT_PREFIX_PATH are searched too)"
)


def add_package_path_argument(
    parser: argparse.ArgumentParser | argparse._ArgumentGroup, help: str = PACKAGE_PATH_HELP
) -> None:
    """``--package-path DIR`` (repeatable; ``args.package_path``: the list, empty when not
    given), the one declaration every command that reads a xacro or a mesh shares; ``help``
    says what the packages serve in that command."""
    parser.add_argument("--package-path", action="append", default=[], metavar="DIR", help=help)


def add_robot_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "robot",
        metavar="ROBOT",
        help="registered robot name, URDF or xacro path, or YAML robot spec",
    )
    parser.add_argument(
        "--xacro-arg",
        action="append",
        metavar="NAME:=VALUE",
        help="argument of a xacro ROBOT (repeatable)",
    )
    add_package_path_argument(parser)
    parser.add_argument(
        "--spec",
        metavar="FILE.yaml",
        help="declare the robot with a YAML robot spec (docs/plugins.md); a ROBOT ending in "
        ".yaml or .yml is one too",
    )
    parser.add_argument(
        "--urdf",
        metavar="CURRENT.urdf",
        help="take the software's parameter values from this URDF of the same robot "
        "(e.g. the last calibration's output)",
    )
    parser.add_argument(
        "--tip-frame",
        help="frame at the needle tip (default: the robot's, or a link named like a tool frame, "
        "else the end of the longest chain without gripper joints)",
    )
    parser.add_argument(
        "--needle-axis",
        help="needle direction hub->tip in the tip frame: x, -z, "
        "or 'ax,ay,az' (default: the robot's, or +z)",
    )
    parser.add_argument(
        "--home",
        help="home pose: joint values in deg (revolute) / mm (prismatic) of the chain to the "
        "tip, comma list in joint order or name=value pairs",
    )
    parser.add_argument(
        "--instrument",
        help="instrument parameters, comma separated (default: the robot's, or the x y z of the "
        "fixed joints between the last movable joint and the tip frame)",
    )
    parser.add_argument(
        "--needle-length-mm", type=float, help="shoulder-to-tip length (default 35)"
    )
    parser.add_argument(
        "--rcm-distance-mm", type=float, help="RCM distance from the tip (default 20)"
    )


def robot_setup(robot: str, spec_file: str | None = None, **overrides: Any) -> RobotSetup:
    """:func:`~rcmcal.robot.resolve.resolve_robot` among the installed robots (a YAML robot
    spec when ``spec_file`` is given or ROBOT is one); ``overrides`` are its keywords."""
    from rcmcal.robot.resolve import resolve_robot

    return resolve_robot(robot, RegisteredRobots(), spec_file=spec_file, **overrides)


def description_from_args(args: argparse.Namespace) -> DescriptionOptions:
    """The xacro arguments and package paths of the command line."""
    from rcmcal.robot.description import DescriptionOptions, parse_xacro_arg

    return DescriptionOptions(
        tuple(parse_xacro_arg(a) for a in getattr(args, "xacro_arg", None) or ()),
        tuple(getattr(args, "package_path", None) or ()),
    )


def robot_from_args(args: argparse.Namespace) -> RobotSetup:
    """The robot of a command line; library argument errors are shown with their flags."""
    try:
        setup = _robot_setup_from_args(args)
    except ArgumentError as exc:
        raise RcmcalError(f"--{exc.argument.replace('_', '-')}: {exc.message}") from None
    if getattr(args, "urdf", None):
        from rcmcal.analysis.protocol import with_software_urdf

        setup = with_software_urdf(setup, args.urdf)
    return setup


def _robot_setup_from_args(args: argparse.Namespace) -> RobotSetup:
    mm = lambda v: None if v is None else v * 1e-3  # noqa: E731
    instrument = (
        [n.strip() for n in args.instrument.split(",") if n.strip()] if args.instrument else None
    )
    return robot_setup(
        args.robot,
        getattr(args, "spec", None),
        tip_frame=args.tip_frame,
        needle_axis=args.needle_axis,
        home=args.home,
        needle_length_m=mm(args.needle_length_mm),
        rcm_distance_m=mm(args.rcm_distance_mm),
        instrument=instrument,
        description=description_from_args(args),
    )
