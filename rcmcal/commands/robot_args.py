"""Arguments shared by commands that take ``ROBOT``: tip frame, needle, home, RCM distance."""

from __future__ import annotations

import argparse

from rcmcal.setup import RobotSetup, resolve_robot


def add_robot_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("robot", metavar="ROBOT", help="registered robot name or URDF path")
    parser.add_argument(
        "--tip-frame",
        help="frame at the needle tip (default: the robot's, or the end of the longest chain)",
    )
    parser.add_argument(
        "--needle-axis",
        help="needle direction hub->tip in the tip frame: x, -z, "
        "or 'ax,ay,az' (default: the robot's, or +z)",
    )
    parser.add_argument(
        "--home",
        help="home pose: joint values in deg (revolute) / mm "
        "(prismatic), comma list in joint order or name=value pairs",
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


def robot_from_args(args: argparse.Namespace) -> RobotSetup:
    mm = lambda v: None if v is None else v * 1e-3  # noqa: E731
    spec = None
    spec_file = getattr(args, "spec", None)
    if not spec_file and args.robot.endswith((".yaml", ".yml")):
        spec_file = args.robot  # ROBOT may itself be a YAML robot spec
    if spec_file:
        from rcmcal.robotspec import load_robot_spec

        spec = load_robot_spec(spec_file)
    return resolve_robot(
        args.robot,
        tip_frame=args.tip_frame,
        needle_axis=args.needle_axis,
        home=args.home,
        needle_length_m=mm(args.needle_length_mm),
        rcm_distance_m=mm(args.rcm_distance_mm),
        spec=spec,
        instrument=[n.strip() for n in args.instrument.split(",") if n.strip()]
        if args.instrument
        else None,
    )
