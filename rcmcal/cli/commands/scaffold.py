"""``rcmcal new-plugin``: scaffold a pip-installable plugin package of any kind (a robot from a
URDF by default)."""

from __future__ import annotations

import argparse
import sys
import tempfile
import warnings
from pathlib import Path

from rcmcal.cli.commands.mount import add_mount_arguments, mount_from_args, mounted_text
from rcmcal.cli.commands.robot_args import add_package_path_argument

#: Every --kind (kept here so that the parser imports nothing heavy).
KINDS = ("robot", "robot-driver", "camera-driver", "tracker-driver", "segmenter")


def register(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser(
        "new-plugin",
        help="scaffold a pip-installable plugin package (a robot from a URDF, or a driver)",
        description="Write a plugin package: a pyproject with the rcmcal entry point, the "
        "module with TODO(author) marks, a test using rcmcal.testing, a README. --kind robot "
        "(the default) derives the robot from --urdf and packages the URDF; the other kinds "
        "write a stand-in that meets its contract. `pip install` it and it appears in "
        "`rcmcal plugins`.",
    )
    parser.add_argument("name", metavar="NAME", help="the plugin's name, e.g. ur5-needle")
    parser.add_argument(
        "--kind",
        choices=KINDS,
        default="robot",
        help="what the plugin registers (default: robot)",
    )
    parser.add_argument(
        "--urdf", metavar="PATH", help="--kind robot only (required): the URDF or xacro"
    )
    parser.add_argument(
        "-o",
        "--output",
        metavar="DIR",
        help="package folder (default: ./rcmcal-NAME); must not exist or be empty",
    )
    parser.add_argument(
        "--tip-frame", help="frame at the needle tip (default: the end of the longest chain)"
    )
    parser.add_argument(
        "--needle-axis", help="needle direction hub->tip in the tip frame (default: z)"
    )
    parser.add_argument(
        "--mount",
        metavar="LINK",
        help="first mount a needle holder and needle on LINK, as `rcmcal mount` does (its "
        "options below; the tip frame is --tip-frame, default needle_tip)",
    )
    parser.add_argument(
        "--xacro-arg", action="append", metavar="NAME:=VALUE", help="argument of a xacro file"
    )
    add_package_path_argument(parser)
    add_mount_arguments(parser)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from rcmcal.cli.scaffold import ScaffoldError, scaffold_plugin

    if args.kind != "robot":
        robot_only = [flag for flag, value in _robot_flags(args) if value]
        if robot_only:
            raise ScaffoldError(
                f"{robot_only[0]} is for --kind robot only (a {args.kind} needs no URDF)"
            )
        return _run_driver(args)
    if not args.urdf:
        raise ScaffoldError("--kind robot needs --urdf PATH (the robot's URDF or xacro)")

    with tempfile.TemporaryDirectory() as folder, warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        urdf, tip_frame = _description(args, Path(folder))
        result = scaffold_plugin(
            args.name,
            urdf,
            args.output,
            tip_frame=tip_frame,
            needle_axis=args.needle_axis,
            needle_length_m=args.needle_length_mm * 1e-3,
        )
    for warning in dict.fromkeys(str(w.message).replace(urdf, args.urdf) for w in seen):
        print(f"rcmcal: warning: {warning}", file=sys.stderr)  # the user's file, not the copy
    print(f"wrote {result.distribution} (robot {result.robot}) in {result.directory}:")
    for path in result.files:
        print(f"  {path}")
    print(f"{len(result.todos)} TODO(author) marks in src/{result.module}/__init__.py. Next:")
    print(f"  cd {result.directory} && pip install -e '.[test]' && python -m pytest")
    print(f"  rcmcal robots && rcmcal protocol {result.robot}")
    for warning in result.warnings:
        print(f"rcmcal: warning: contract check of the derived robot: {warning}", file=sys.stderr)
    return 0


def _robot_flags(args: argparse.Namespace) -> list[tuple[str, object]]:
    """The flags that only a robot's scaffold reads, with their values."""
    return [
        ("--urdf", args.urdf),
        ("--mount", args.mount),
        ("--tip-frame", args.tip_frame),
        ("--needle-axis", args.needle_axis),
        ("--xacro-arg", args.xacro_arg),
        ("--package-path", args.package_path),
    ]


def _run_driver(args: argparse.Namespace) -> int:
    from rcmcal.cli.scaffold import scaffold_driver

    result = scaffold_driver(args.name, args.kind, args.output)
    kind = args.kind.replace("-", " ")
    print(f"wrote {result.distribution} ({kind} {result.name}) in {result.directory}:")
    for path in result.files:
        print(f"  {path}")
    print(f"{len(result.todos)} TODO(author) marks in src/{result.module}/__init__.py. Next:")
    print(f"  cd {result.directory} && pip install -e '.[test]' && python -m pytest")
    print("  rcmcal plugins")
    return 0


def _description(args: argparse.Namespace, folder: Path) -> tuple[str, str | None]:
    """The URDF to package and its tip frame: ``--urdf`` as given, or expanded (xacro) and
    with the instrument of ``--mount`` added, written into ``folder``."""
    urdf = args.urdf
    if not args.mount and not urdf.endswith(".xacro"):
        return urdf, args.tip_frame
    stem = Path(urdf).name.removesuffix(".xacro").removesuffix(".urdf")
    if args.mount:
        mount = mount_from_args(args, args.mount)
        path = folder / f"{stem}_mounted.urdf"
        path.write_text(mounted_text(urdf, args, mount), encoding="utf-8")
        return str(path), mount.tip_frame
    from rcmcal.cli.commands.robot_args import description_from_args
    from rcmcal.robot.description import read_description

    path = folder / f"{stem}.urdf"
    path.write_bytes(read_description(urdf, description_from_args(args)))
    return str(path), args.tip_frame
