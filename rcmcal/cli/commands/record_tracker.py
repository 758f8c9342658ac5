"""``rcmcal record --tracker-driver NAME -o POSES.csv``: one maneuver's tracker poses, for
``rcmcal evaluate --poses POSES.csv --tool tool.yaml``.

Who moves the robot while the tracker tracks:

- ``--robot ROBOT --plane P``: rcmcal does. The robot driver (``--robot-driver``, default
  ``sim``; ``--robot-option K=V``) executes the plane's pivot maneuver (the ``--protocol``
  file's settings, else the defaults: +-6 deg, 2 pivots, 60 samples each), commanded from
  ROBOT's software model. The ``sim`` robot takes ``--perturb`` and ``--assembly-seed``; the
  ``sim`` tracker needs this mode (it tracks the simulated robot).
- ``--duration S``: the lab does (its controller plays ``rcmcal trajectory``'s file); the
  tracker tracks for S seconds.

The tool: ``--tool tool.yaml`` (``rcmcal pivot -o``), else the tracker's own true tool (a
simulation's); ``--save-tool FILE`` writes the one used, for ``evaluate --tool``. Everything
is checked before the tracker opens or anything moves; the outputs are written all or none
(:mod:`rcmcal.tracking.record` writes the CSV: mm, seconds).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING, Any

from rcmcal.cli.commands import argtypes
from rcmcal.errors import RcmcalError

if TYPE_CHECKING:
    from rcmcal.robot.rcm import Maneuver
    from rcmcal.robot.setup import RobotSetup


#: The robot driver that executes the maneuver unless --robot-driver names one.
SIM = "sim"
#: The tracker mode's flags that a camera recording refuses (given, they would be ignored).
TRACKER_ONLY = (
    "--tracker-option",
    "--tool",
    "--save-tool",
    "--robot",
    "--robot-driver",
    "--plane",
    "--protocol",
    "--robot-option",
    "--perturb",
    "--assembly-seed",
    "--duration",
)


def add_tracker_arguments(parser: argparse.ArgumentParser) -> None:
    """The flags of ``record``'s tracker mode (see the module docstring)."""
    group = parser.add_argument_group(
        "a tracker instead of a camera (-o POSES.csv, which evaluate --poses reads)"
    )
    group.add_argument(
        "--tracker-driver", metavar="NAME", type=argtypes.plugin_name, help="sim, ndi, recorded"
    )
    group.add_argument(
        "--tracker-option", action="append", default=[], metavar="K=V", help="tracker option"
    )
    group.add_argument(
        "--tool",
        metavar="TOOL.yaml",
        help="the needle in the marker frame (`rcmcal pivot -o`; default: the tracker's own, "
        "a simulation's)",
    )
    group.add_argument(
        "--save-tool", metavar="TOOL.yaml", help="also write the tool used (for evaluate --tool)"
    )
    group.add_argument(
        "--robot", metavar="ROBOT", help="rcmcal moves ROBOT through --plane's maneuver"
    )
    group.add_argument("--plane", help="the maneuver's working plane (with --robot)")
    group.add_argument("--protocol", metavar="FILE", help="the maneuver's settings (with --robot)")
    group.add_argument(
        "--robot-driver",
        metavar="NAME",
        type=argtypes.plugin_name,
        help="who executes it (with --robot; default sim for the sim tracker, required otherwise)",
    )
    group.add_argument(
        "--robot-option", action="append", default=[], metavar="K=V", help="robot driver option"
    )
    group.add_argument("--perturb", help="sim robot: physical errors NAME=VALUE,... (mm or deg)")
    group.add_argument(
        "--assembly-seed", type=argtypes.integer(0, 2**32 - 1), help="sim robot: random assembly"
    )
    group.add_argument(
        "--duration",
        metavar="S",
        type=argtypes.positive,
        help="instead of --robot: track for S seconds while the lab moves the robot",
    )


def check_tracker_flags(args: argparse.Namespace) -> None:
    """Refuse flag combinations that mean nothing (one line, before any work)."""
    if args.camera_driver or args.camera_option or args.frames is not None:
        raise RcmcalError(
            "record: --camera-driver, --camera-option and --frames grab a camera's frames; "
            "--tracker-driver records poses: give one or the other"
        )
    if (args.robot is None) == (args.duration is None):
        raise RcmcalError(
            "record --tracker-driver: give --robot ROBOT --plane P (rcmcal moves the robot) "
            "or --duration S (the lab moves it)"
        )
    robot_only = (
        "--plane",
        "--protocol",
        "--robot-driver",
        "--robot-option",
        "--perturb",
        "--assembly-seed",
    )
    given = [flag for flag in robot_only if given_flag(args, flag)]
    if args.robot is None and given:
        raise RcmcalError(f"record: {given[0]} moves a robot: give --robot ROBOT (no --duration)")
    if args.robot is not None and not args.plane:
        raise RcmcalError("record --robot: give the maneuver's --plane (see `rcmcal protocol`)")
    sim_only = [f for f in ("--perturb", "--assembly-seed") if given_flag(args, f)]
    if sim_only and (args.robot_driver or SIM) != SIM:
        raise RcmcalError(f"record: {sim_only[0]} is an option of the sim robot driver")
    if args.robot is not None and not args.robot_driver and args.tracker_driver != SIM:
        # a lab's tracker beside a simulated robot would record a needle that never moved
        raise RcmcalError(
            f"record --tracker-driver {args.tracker_driver} --robot: name the driver that moves "
            "the robot (--robot-driver NAME, see `rcmcal plugins`; the simulated robot moves "
            "by itself only for the sim tracker: --robot-driver sim to ask for it)"
        )
    if args.format != "folder" or args.topic != "/rcmcal/image_raw":
        raise RcmcalError("record --tracker-driver writes a CSV pose file: no --format/--topic")
    if not _is_stream(args.output) and not args.output.lower().endswith(".csv"):
        raise RcmcalError(f"-o {args.output}: a tracker's pose file is CSV; name it .csv")


def given_flag(args: argparse.Namespace, flag: str) -> bool:
    """Whether ``flag`` (``--robot-option``) was given on the command line."""
    return getattr(args, flag[2:].replace("-", "_")) not in (None, [], False)


def _is_stream(path: str) -> bool:
    from rcmcal.files import output_target

    return output_target(path).in_place


def run_tracker_record(args: argparse.Namespace) -> int:
    from rcmcal.cli.output import print_json
    from rcmcal.cli.preflight import check_writable
    from rcmcal.files import check_outputs

    check_tracker_flags(args)
    inputs = [p for p in (args.tool, args.protocol, args.robot) if p and Path(p).is_file()]
    check_outputs([args.output, args.save_tool], inputs)
    check_writable([("-o", args.output), ("--save-tool", args.save_tool)])
    tool = _load_tool(args.tool) if args.tool else None
    if args.robot is not None:
        document, poses, tool = _record_robot(args, tool)
    else:
        document, poses, tool = _record_duration(args, tool)
    _write(args, poses, tool)
    document.update(
        output=args.output,
        poses=len(poses),
        frames_skipped=poses.skipped,
        duration_s=float(poses.times_s[-1] - poses.times_s[0]),
        tool=tool.to_dict(),
        tool_file=args.tool or args.save_tool,
    )
    if args.json:
        from rcmcal.cli.commands.history_args import offline_provenance
        from rcmcal.history.provenance import device

        mode = "simulation" if args.tracker_driver == "sim" else "hardware"
        tracker = [device("tracker", args.tracker_driver, args.tracker_driver)]
        document["provenance"] = offline_provenance(
            args, inputs, tracker, mode=mode, tool=args.tool
        )
        print_json(document)
    else:
        plane = f" of plane {args.plane}" if args.plane else ""
        tool_file = args.tool or args.save_tool or "TOOL.yaml (keep this one with --save-tool)"
        print(
            f"wrote {len(poses)} poses{plane} to {args.output} ({poses.skipped} frames not "
            f"seen; tool {tool.name}); measure them with: rcmcal evaluate --poses "
            f"{args.output}"
            + (f" --plane {args.plane}" if args.plane else "")
            + f" --tool {tool_file}"
        )
    return 0


def _load_tool(path: str) -> Any:
    from rcmcal.files import check_regular_file
    from rcmcal.tracking.poses import TrackingError
    from rcmcal.tracking.tool import load_tool

    check_regular_file(path, "tool file", TrackingError)
    return load_tool(path)


def _tracker_options(args: argparse.Namespace) -> dict[str, str]:
    from rcmcal.drivers.options import split_option

    return dict(split_option(text, "--tracker-option") for text in args.tracker_option)


def _record_robot(args: argparse.Namespace, tool: Any) -> tuple[dict, Any, Any]:
    """Execute the plane's maneuver on the robot driver while the tracker tracks."""
    from rcmcal.drivers.options import split_option
    from rcmcal.drivers.rig import RobotChoice, TrackerChoice
    from rcmcal.plugin.manager import default_registry
    from rcmcal.plugin.resolve import build_tracker_measurement
    from rcmcal.tracking.record import record_maneuver

    setup, settings = _setup_and_settings(args)
    options: dict[str, Any] = dict(split_option(t, "--robot-option") for t in args.robot_option)
    if args.perturb:
        options["perturb"] = args.perturb
    if args.assembly_seed is not None:
        options["seed"] = args.assembly_seed
    registry = default_registry()
    robot = RobotChoice(args.robot_driver or SIM, options)
    tracker = TrackerChoice(args.tracker_driver, _tracker_options(args), args.tool)
    source = build_tracker_measurement(setup, registry, robot, tracker)
    tool = source.tool  # --tool's, else the tracker's own; neither: refused when built
    maneuver = _maneuver(setup, args.plane, settings, source.joint_limits)
    from rcmcal.cli.preflight import connect_robot

    with source:  # the tracker opens before anything moves; both are released after
        connect_robot(source)  # a robot that is not there: one line, before any move
        poses = record_maneuver(source.tracker, source.robot_driver, maneuver)
    document: dict[str, Any] = {
        "tracker_driver": args.tracker_driver,
        "robot": setup.name,
        "robot_driver": args.robot_driver or SIM,
        "plane": args.plane,
        "samples": len(maneuver.q),
        "amplitude_deg": round(settings.amplitude_deg, 9),
    }
    physical = source.truth()
    if physical is not None:  # a simulation: what the poses should measure
        from rcmcal.calibration.measure import GeometricMeasurement

        truth = GeometricMeasurement(setup, physical).measure(args.plane, maneuver)
        document["simulation"] = {
            "rcm_to_tip_mm": truth.rcm_to_tip_mm,
            "deviation_deg": truth.deviation_deg,
        }
    return document, poses, tool


def _setup_and_settings(args: argparse.Namespace) -> tuple[RobotSetup, Any]:
    """ROBOT and the maneuver's settings: the protocol file's, else the defaults."""
    from rcmcal.analysis.analyzer import AnalysisSettings
    from rcmcal.cli.commands.robot_args import RegisteredRobots, robot_setup

    if not args.protocol:
        return robot_setup(args.robot), AnalysisSettings()
    from rcmcal.analysis.protocol import check_robot, declared_robot
    from rcmcal.analysis.protocol_io import load_protocol
    from rcmcal.robot.resolve import resolve_declared

    protocol = load_protocol(args.protocol)
    setup = resolve_declared(declared_robot(protocol), args.robot, RegisteredRobots())
    check_robot(protocol, setup.model.checksum, f"protocol {args.protocol}")
    return setup, protocol.maneuver


def _maneuver(setup: RobotSetup, plane: str, settings: Any, limits: Any) -> Maneuver:
    import math

    from rcmcal.robot.rcm import ManeuverError, check_trajectory

    spec = setup.plane_spec(plane)
    try:
        maneuver = setup.controller().maneuver(
            spec.name,
            spec.normal,
            amplitude_rad=math.radians(settings.amplitude_deg),
            repetitions=settings.repetitions,
            samples_per_cycle=settings.samples_per_cycle,
            joint_limits=limits,
        )
        # the loop's own check before any move: joint, velocity and acceleration limits
        check_trajectory(setup.model, maneuver.joint_names, maneuver.q, maneuver.times_s, limits)
        return maneuver
    except ManeuverError as exc:
        raise RcmcalError(f"record: plane {plane}: {exc}") from None


def _record_duration(args: argparse.Namespace, tool: Any) -> tuple[dict, Any, Any]:
    """Track for ``--duration`` seconds while the lab moves the robot."""
    from rcmcal.drivers.options import parse_options
    from rcmcal.plugin.build import build
    from rcmcal.plugin.manager import default_registry
    from rcmcal.tracking.record import record_for

    registry = default_registry()
    spec = registry.tracker_driver(args.tracker_driver)
    if spec.context:
        raise RcmcalError(
            f"tracker driver {spec.name!r} tracks a simulated robot: give --robot ROBOT "
            "--plane P (rcmcal moves it) instead of --duration"
        )
    spec.check_available()
    options = parse_options(spec.options, _tracker_options(args), spec.name)
    device = build(spec, options, registry.plugin_of("tracker driver", spec.name))
    tool = tool if tool is not None else getattr(device, "tool", None)
    if tool is None:
        raise RcmcalError("record: the tracker needs a tool definition: give --tool tool.yaml")
    device.open()
    try:
        poses = record_for(device, args.duration)
    finally:
        device.close()
    return (
        {"tracker_driver": args.tracker_driver, "duration_requested_s": args.duration},
        poses,
        tool,
    )


def _write(args: argparse.Namespace, poses: Any, tool: Any) -> None:
    """The pose file and (``--save-tool``) the tool file, all or none."""
    import yaml

    from rcmcal.files import OutputTransaction
    from rcmcal.tracking.record import pose_csv

    with OutputTransaction() as out:
        out.write_text(args.output, pose_csv(poses, tool.name))
        if args.save_tool:
            out.write_text(args.save_tool, yaml.safe_dump(tool.to_dict(), sort_keys=False))
