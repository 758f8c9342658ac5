"""``rcmcal trajectory``: the joint trajectory of one plane's pivot maneuver, as CSV."""

from __future__ import annotations

import argparse
import csv
import io
import math
import sys
import warnings
from typing import TYPE_CHECKING

from rcmcal.cli.commands.argtypes import count, positive
from rcmcal.cli.commands.robot_args import add_robot_arguments, robot_from_args
from rcmcal.files import atomic_write_text
from rcmcal.geometry.pivot import DEFAULT_AMPLITUDE_RAD, DEFAULT_REPETITIONS

if TYPE_CHECKING:
    from collections.abc import Sequence

    from rcmcal.robot.rcm import Maneuver


def register(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser(
        "trajectory",
        help="export the joint trajectory of a software-RCM pivot maneuver (CSV)",
        description="Joint trajectory of a symmetric pivot about the RCM point in one plane: "
        "one row per sample with the time, the commanded angle and every joint (rad or m).",
    )
    add_robot_arguments(parser)
    parser.add_argument(
        "--plane", required=True, help="working plane (e.g. xz; see `rcmcal protocol`)"
    )
    parser.add_argument(
        "--amplitude-deg",
        type=positive,
        default=math.degrees(DEFAULT_AMPLITUDE_RAD),
        help="pivot amplitude, degrees (at most 60)",
    )
    parser.add_argument(
        "--repetitions", type=count, default=DEFAULT_REPETITIONS, help="pivots (at most 20)"
    )
    parser.add_argument(
        "--samples-per-cycle", type=count, default=60, help="samples per pivot (8 to 2000)"
    )
    parser.add_argument(
        "--joint-limits",
        metavar="FILE",
        help="MoveIt-style joint_limits.yaml: the times are slowed to fit its acceleration "
        "(rad/s^2, m/s^2) and velocity limits too",
    )
    parser.add_argument("-o", "--output", help="CSV file (default: stdout), or the bag")
    parser.add_argument(
        "--format",
        choices=("csv", "mcap", "bag"),
        default="csv",
        help="csv; mcap: ROS 2, bag: ROS 1, one trajectory_msgs/JointTrajectory (the ros extra)",
    )
    parser.add_argument(
        "--topic",
        default="/joint_trajectory_controller/joint_trajectory",
        help="--format mcap|bag: the trajectory's topic",
    )
    parser.set_defaults(func=run)


def maneuver_csv(maneuver: Maneuver, joint_types: Sequence[str]) -> str:
    """The maneuver as CSV: ``time_s``, ``angle_deg`` (the pivot's), then one column per joint
    in SI units, the unit in its name (``<joint>_rad`` revolute, ``<joint>_m`` prismatic)."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    units = ["m" if kind == "prismatic" else "rad" for kind in joint_types]
    columns = [f"{name}_{unit}" for name, unit in zip(maneuver.joint_names, units)]
    writer.writerow(["time_s", "angle_deg", *columns])
    for t, angle, q in zip(maneuver.times_s, maneuver.angles_rad, maneuver.q):
        writer.writerow([f"{t:.6f}", f"{math.degrees(angle):.9f}", *(repr(float(v)) for v in q)])
    return buffer.getvalue()


def _check_bounds(args: argparse.Namespace) -> None:
    """The protocol file's bounds (imported here: ``--help`` stays free of Pinocchio)."""
    from rcmcal.analysis.protocol_fields import (
        MAX_AMPLITUDE_DEG,
        MAX_REPETITIONS,
        SAMPLES_PER_CYCLE,
    )
    from rcmcal.errors import ArgumentError

    low, high = SAMPLES_PER_CYCLE
    if not low <= args.samples_per_cycle <= high:
        raise ArgumentError(
            "--samples-per-cycle", f"{args.samples_per_cycle} must lie between {low} and {high}"
        )
    if args.repetitions > MAX_REPETITIONS:
        raise ArgumentError("--repetitions", f"{args.repetitions} is over {MAX_REPETITIONS}")
    if args.amplitude_deg > MAX_AMPLITUDE_DEG:
        raise ArgumentError(
            "--amplitude-deg", f"{args.amplitude_deg:g} deg is over {MAX_AMPLITUDE_DEG:g} deg"
        )


def run(args: argparse.Namespace) -> int:
    _check_bounds(args)
    setup = robot_from_args(args)
    spec = setup.plane_spec(args.plane)
    limits = None
    if args.joint_limits:
        from rcmcal.robot.limits import load_joint_limits

        limits = load_joint_limits(args.joint_limits).check(setup.model)
    controller = setup.controller()
    maneuver = controller.maneuver(
        spec.name,
        spec.normal,
        amplitude_rad=math.radians(args.amplitude_deg),
        repetitions=args.repetitions,
        samples_per_cycle=args.samples_per_cycle,
        joint_limits=limits,
    )
    if maneuver.velocity_stretch > 1.0:
        warnings.warn(
            f"the maneuver runs {maneuver.velocity_stretch:.2f} times slower than planned so that "
            f"joint {maneuver.limiting_joint!r} stays within its {maneuver.limited_by} limit",
            stacklevel=1,
        )
    if args.format != "csv":
        from rcmcal.errors import RcmcalError
        from rcmcal.ros.recording import write_trajectory

        if not args.output:
            raise RcmcalError(f"--format {args.format} writes a bag: give -o FILE")
        write_trajectory(
            args.output, args.format, maneuver.joint_names, maneuver.times_s, maneuver.q, args.topic
        )
        print(
            f"wrote {len(maneuver.q)} samples of plane {spec.name} to {args.output}",
            file=sys.stderr,
        )
        return 0
    types = [setup.model.movable_joint(name).type for name in maneuver.joint_names]
    text = maneuver_csv(maneuver, types)
    if args.output:
        atomic_write_text(args.output, text)
        print(
            f"wrote {len(maneuver.q)} samples of plane {spec.name} to {args.output}",
            file=sys.stderr,
        )
    else:
        sys.stdout.write(text)
    return 0
