"""``rcmcal new-plugin``: scaffold a pip-installable robot plugin package from a URDF."""

from __future__ import annotations

import argparse
import sys


def register(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser(
        "new-plugin",
        help="scaffold a pip-installable robot plugin package from a URDF",
        description="Write a robot plugin package (pyproject with the rcmcal entry point, the "
        "robot module with values derived from the URDF and TODO(author) marks, the URDF as "
        "package data, a test using rcmcal.testing, a README). `pip install` it and the robot "
        "appears in `rcmcal robots`.",
    )
    parser.add_argument("name", metavar="NAME", help="robot name, e.g. ur5-needle")
    parser.add_argument("--urdf", required=True, metavar="PATH", help="the robot's URDF")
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
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from rcmcal.cli.scaffold import scaffold_plugin

    result = scaffold_plugin(
        args.name,
        args.urdf,
        args.output,
        tip_frame=args.tip_frame,
        needle_axis=args.needle_axis,
    )
    print(f"wrote {result.distribution} (robot {result.robot}) in {result.directory}:")
    for path in result.files:
        print(f"  {path}")
    print(f"{len(result.todos)} TODO(author) marks in src/{result.module}/__init__.py. Next:")
    print(f"  cd {result.directory} && pip install -e '.[test]' && python -m pytest")
    print(f"  rcmcal robots && rcmcal protocol {result.robot}")
    for warning in result.warnings:
        print(f"rcmcal: warning: contract check of the derived robot: {warning}", file=sys.stderr)
    return 0
