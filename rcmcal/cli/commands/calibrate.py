"""``rcmcal calibrate`` (the adjust-test loop) and ``rcmcal update`` (its offline step).

``calibrate`` turns its arguments, once, into a
:class:`~rcmcal.calibration.plan.CalibrationPlan` (:func:`build_plan`): the robot, the protocol,
the loop settings and the rig (robot driver, a camera per plane, the segmenter, the joint
limits), every name resolved through the plugin registry here; the loop below never sees a
name or ``args``. The outputs (``-o``, ``--report``, ``--json``, ``--keep-frames``) stay here.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING, TypeVar

from rcmcal.cli.commands.argtypes import (
    integer,
    plugin_name,
    positive,
    tolerance_deg,
    tolerance_mm,
)
from rcmcal.cli.commands.calibrate_output import INTERRUPTED_SUFFIX
from rcmcal.cli.commands.history_args import add_history_arguments, history_location
from rcmcal.cli.commands.rehearsal import rehearsal_of
from rcmcal.cli.commands.rig_args import add_rig_arguments
from rcmcal.cli.output import print_json
from rcmcal.cli.progress import Progress
from rcmcal.files import atomic_write_text, check_outputs

if TYPE_CHECKING:  # the kinematics (Pinocchio) load when a command runs, not at start-up
    from rcmcal.analysis.analyzer import Tolerance
    from rcmcal.analysis.protocol import Protocol
    from rcmcal.calibration.loop import CalibrationResult, LoopSettings, ReportLine
    from rcmcal.calibration.plan import CalibrationPlan
    from rcmcal.calibration.tracked import TrackerMeasurement
    from rcmcal.drivers.rig import Rig
    from rcmcal.drivers.rig_session import RigMeasurement
    from rcmcal.robot.setup import RobotSetup
    from rcmcal.ros.log_frames import LogFrames

T = TypeVar("T")


def register(sub: argparse._SubParsersAction) -> None:
    sub.add_parser(
        "calibrate",
        help="run the adjust-test calibration loop (simulated robot by default)",
        description="Maneuver in each plane, measure the RCM from the camera frames, update the "
        "software's instrument parameters, repeat until within tolerance; writes the calibrated "
        "URDF (without converging: only with --keep-unconverged, the best verified parameters, "
        "marked). The verdict is guard-banded by the measurement's uncertainty (exit 3: "
        "undecided).",
        configure=_calibrate_arguments,
    )
    sub.add_parser(
        "update",
        help="compute the next software parameters from measurements (offline step)",
        description="From the `rcmcal evaluate` results of each plane, compute the next "
        "software parameters and write the URDF (for labs without a driver plugin).",
        configure=_update_arguments,
    )


def _step_arguments(parser: argparse.ArgumentParser) -> None:
    from rcmcal.calibration.safety import MAX_STEP_DEG, MAX_STEP_MM

    parser.add_argument(
        "--max-step-mm",
        type=positive,
        default=MAX_STEP_MM,
        help=f"bound of one update of a translation ({MAX_STEP_MM:g} mm)",
    )
    parser.add_argument(
        "--max-step-deg",
        type=positive,
        default=MAX_STEP_DEG,
        help=f"bound of one update of a rotation ({MAX_STEP_DEG:g} deg)",
    )


def _calibrate_arguments(cal: argparse.ArgumentParser) -> None:
    cal.add_argument(
        "robot",
        metavar="ROBOT",
        help="registered robot name, URDF or xacro path, or YAML robot spec (.yaml)",
    )
    cal.add_argument(
        "--protocol", metavar="FILE", help="protocol file (default: analyse the robot now)"
    )
    cal.add_argument("--urdf", metavar="CURRENT.urdf", help="start from these software values")
    _loop_arguments(cal)
    add_rig_arguments(cal)
    cal.add_argument("-o", "--output", metavar="CALIBRATED.urdf", help="write the calibrated URDF")
    cal.add_argument(
        "--keep-frames",
        metavar="DIR",
        help="where Ctrl-C or SIGTERM mid-maneuver keeps the frames grabbed so far (default: "
        f"CALIBRATED.urdf{INTERRUPTED_SUFFIX} beside -o; without either they are not kept)",
    )
    cal.add_argument("--report", metavar="REPORT.html", help="write a self-contained HTML report")
    cal.add_argument(
        "--log",
        metavar="SESSION.mcap",
        help="record the run as ROS 2 messages (frames, joint states, estimates, updates), "
        "written even when the run fails (docs/ros.md; the ros extra)",
    )
    cal.add_argument(
        "--log-frames",
        metavar="all|every:N|none",
        type=_log_frames,
        help="which frames --log keeps: all (default), every:N (each maneuver's frames 0, N, "
        "2N, ...) or none (the observations and estimates still logged)",
    )
    cal.add_argument("--json", action="store_true", help="print one JSON document")
    add_history_arguments(cal)
    cal.set_defaults(func=run_calibrate)


def _log_frames(text: str) -> LogFrames:
    from rcmcal.ros.log_frames import parse_log_frames

    try:
        return parse_log_frames(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _loop_arguments(cal: argparse.ArgumentParser) -> None:
    from rcmcal.calibration.update import METHODS

    cal.add_argument(
        "--segmenter", type=plugin_name, help="segmentation backend (default: the rig's, or opencv)"
    )
    cal.add_argument(
        "--no-follow",
        "--no-track",  # the older name, kept for the scripts that use it
        dest="follow",
        action="store_false",
        help="segment every full frame instead of following the needle's window (same result, "
        "about twice the time per frame)",
    )
    cal.add_argument("--method", choices=METHODS, help="update method (default: gauss-newton)")
    cal.add_argument(
        "--tolerance-mm",
        type=tolerance_mm,
        help="position tolerance (default: the protocol's; 0.5 for a new analysis)",
    )
    cal.add_argument(
        "--tolerance-deg",
        type=tolerance_deg,
        help="deviation tolerance (default: the protocol's; 1.0 for a new analysis)",
    )
    cal.add_argument(
        "--max-iterations", type=integer(1, 100), help="updates per plane at most (default 6)"
    )
    _step_arguments(cal)
    _verdict_arguments(cal)


def _verdict_arguments(cal: argparse.ArgumentParser) -> None:
    from rcmcal.calibration.loop import MAX_REPEATS
    from rcmcal.uncertainty.decision import DECISION_RULES

    cal.add_argument(
        "--decision",
        choices=DECISION_RULES,
        default="guarded",
        help="the verdict's rule: guarded (ISO 14253-1: within when |error| + U <= tolerance, "
        "out when |error| - U > tolerance, else undecided, exit 3) or simple (|error| < "
        "tolerance, the uncertainty ignored; default guarded)",
    )
    cal.add_argument(
        "--verify-repeats",
        type=integer(1, MAX_REPEATS),
        default=1,
        metavar="N",
        help="verifying maneuvers per plane of the converged model; their spread is the "
        "robot's repeatability in the budget (default 1)",
    )
    cal.add_argument(
        "--keep-unconverged",
        action="store_true",
        help="write -o even when the loop did not converge (marked so in its header)",
    )


def _update_arguments(up: argparse.ArgumentParser) -> None:
    from rcmcal.calibration.update import METHODS

    up.add_argument("--protocol", required=True, metavar="FILE", help="protocol file")
    up.add_argument(
        "--measured",
        required=True,
        action="append",
        metavar="M.json",
        help="evaluate results: PLANE=FILE (repeat per plane) or one JSON {PLANE: result}",
    )
    up.add_argument("--urdf", metavar="CURRENT.urdf", help="the software values the maneuvers used")
    up.add_argument("--method", choices=METHODS, default="gauss-newton", help="update method")
    _step_arguments(up)
    up.add_argument("-o", "--output", required=True, metavar="NEXT.urdf", help="the next URDF")
    up.add_argument("--json", action="store_true", help="print one JSON document")
    up.set_defaults(func=run_update)


# -- shared ---------------------------------------------------------------------------------


def _load_protocol_and_setup(
    robot: str | None,
    protocol_file: str | None,
    urdf: str | None,
    tolerance: Tolerance | None = None,
    package_paths: tuple[str, ...] = (),
) -> tuple[Protocol, RobotSetup]:
    from rcmcal.analysis.analyzer import analyse
    from rcmcal.analysis.protocol import (
        build_protocol,
        check_robot,
        declared_robot,
        with_software_urdf,
    )
    from rcmcal.analysis.protocol_io import load_protocol
    from rcmcal.cli.commands.robot_args import RegisteredRobots, robot_setup
    from rcmcal.robot.description import DescriptionOptions
    from rcmcal.robot.resolve import resolve_declared

    if protocol_file:
        protocol = load_protocol(protocol_file)
        setup = resolve_declared(declared_robot(protocol), robot, RegisteredRobots())
        check_robot(protocol, setup.model.checksum, f"protocol {protocol_file}")
    else:
        setup = robot_setup(robot, description=DescriptionOptions((), package_paths))
        protocol = build_protocol(analyse(setup, tolerance=tolerance), tolerance)
    if urdf:
        setup = with_software_urdf(setup, urdf)
        check_robot(protocol, setup.model.checksum, f"protocol for {urdf}")
    return protocol, setup


def _inputs(*paths: str | None) -> list[str]:
    return [p for p in paths if p and Path(p).is_file()]


# -- calibrate: the plan --------------------------------------------------------------------


def build_plan(
    args: argparse.Namespace,
) -> CalibrationPlan[RigMeasurement | TrackerMeasurement]:
    """The plan of ``rcmcal calibrate``'s arguments: the flags, else the rig file, else the
    defaults; every plugin name resolved here, once (the rig is built, not yet opened)."""
    from rcmcal.calibration.plan import CalibrationPlan
    from rcmcal.cli.commands.common import DEFAULT_SEGMENTER
    from rcmcal.cli.commands.rig_args import rig_choices, tracker_choice
    from rcmcal.drivers.rig import load_rig
    from rcmcal.plugin.manager import default_registry
    from rcmcal.plugin.resolve import (
        build_rig_measurement,
        build_tracker_measurement,
        make_segmenter,
    )

    rig = load_rig(args.rig) if args.rig else None
    settings = _loop_settings(args, rig)
    registry = default_registry()
    name = _first(args.segmenter, rig and rig.segmenter, DEFAULT_SEGMENTER)
    segmenter = make_segmenter(name, registry)  # an unknown backend fails before the analysis
    tolerance_mm = _first(args.tolerance_mm, rig and rig.tolerance_mm)
    tolerance_deg = _first(args.tolerance_deg, rig and rig.tolerance_deg)
    analysed = None if args.protocol else _tolerance(tolerance_mm, tolerance_deg)
    protocol, setup = _load_protocol_and_setup(
        args.robot, args.protocol, args.urdf, analysed, tuple(getattr(args, "package_path", ()))
    )
    protocol = protocol.with_tolerance(_tolerance(tolerance_mm, tolerance_deg, protocol))
    robot, cameras = rig_choices(args, rig, [spec.name for spec in setup.plane_specs])
    tracker = tracker_choice(args, rig)
    if tracker is not None:  # the tracker measures every plane instead of the cameras
        source = build_tracker_measurement(setup, registry, robot, tracker)
    else:
        source = build_rig_measurement(setup, registry, robot, cameras, segmenter, args.follow)
    return CalibrationPlan(setup, protocol, source, settings)


def _first(*values: T | None) -> T | None:
    """The first value that is not None (a flag, else the rig file's, else a default)."""
    return next((value for value in values if value is not None), None)


def _tolerance(
    position_mm: float | None, deviation_deg: float | None, protocol: Protocol | None = None
) -> Tolerance | None:
    """The tolerance override (flags or rig file), completed from the protocol's (or the
    defaults); None when neither is given."""
    from rcmcal.analysis.analyzer import Tolerance

    if position_mm is None and deviation_deg is None:
        return None
    base = protocol.tolerance if protocol is not None else Tolerance()
    return Tolerance(
        base.position_mm if position_mm is None else position_mm,
        base.deviation_deg if deviation_deg is None else deviation_deg,
    )


def _loop_settings(args: argparse.Namespace, rig: Rig | None) -> LoopSettings:
    """Method and iteration limit: the flags, else the rig file, else the defaults."""
    from rcmcal.calibration.loop import LoopSettings

    defaults = LoopSettings()
    return LoopSettings(
        _first(args.method, rig and rig.method, defaults.method),
        _first(args.max_iterations, rig and rig.max_iterations, defaults.max_iterations),
        args.max_step_mm,
        args.max_step_deg,
        getattr(args, "verify_repeats", 1),
    )


# -- calibrate: the run ---------------------------------------------------------------------


def run_calibrate(args: argparse.Namespace) -> int:
    from rcmcal.cli import preflight
    from rcmcal.cli.commands import calibrate_output as output
    from rcmcal.cli.commands.run_provenance import rig_provenance
    from rcmcal.history.provenance import utc_now

    started = utc_now()
    if args.log_frames is not None and not args.log:
        from rcmcal.errors import RcmcalError

        raise RcmcalError("--log-frames needs --log SESSION.mcap")
    history = history_location(args)  # a malformed --history is bad input, before any work
    check_outputs(
        [args.output, args.report, args.log],
        _inputs(args.protocol, args.urdf, args.robot, args.rig),
    )
    preflight.check_writable(_outputs(args))
    if args.keep_frames:
        output.check_keep_folder(Path(args.keep_frames))
    plan = build_plan(args)
    rig = plan.source
    rehearsal = rehearsal_of(getattr(rig, "robot_driver", None))
    progress = Progress.of(args)
    rig.progress = progress.counter("frames measured")
    try:
        # every camera opens, at its calibrated size, before the banner and any move
        with rig, progress:
            preflight.check_camera_sizes(rig)
            preflight.connect_robot(rig)
            preflight.passed()
            if not args.json:
                output.print_banner(plan)
                if rehearsal:
                    print(rehearsal.line(), file=sys.stderr)
            result = _run(plan, args.log, progress.line, args.log_frames)
    except KeyboardInterrupt:  # Ctrl-C or SIGTERM: the robot has been told to stop
        output.keep_interrupted_frames(rig, plan.setup, args.keep_frames, args.output)
        raise
    keep = result.converged or args.keep_unconverged
    urdf_out = args.output if keep else None
    document = output.calibration_document(plan, result, rig.truth(), urdf_out, args.decision)
    if rehearsal:
        document["rehearsal"] = rehearsal.document()
    document["provenance"] = rig_provenance(args, plan, rehearsal, started)
    predicted = output.predictions(plan)
    if predicted:
        document["prediction"] = predicted
    output.write_outputs(plan, result, document, urdf_out, args.report, rehearsal)  # all or none
    if args.output and not keep:
        document["output_urdf_withheld"] = args.output
    document["history"] = output.record_calibration(history, args, plan, result, document)
    if args.json:
        print_json(document)
    else:
        output.print_calibration(document)
    return output.exit_code(result, document)


def _outputs(args: argparse.Namespace) -> list[tuple[str, str | None]]:
    return [
        ("-o", args.output),
        ("--report", args.report),
        ("--keep-frames", args.keep_frames),
        ("--log", args.log),
    ]


def _run(
    plan: CalibrationPlan[RigMeasurement | TrackerMeasurement],
    log: str | None,
    progress: ReportLine,
    log_frames: LogFrames | None = None,
) -> CalibrationResult:
    """The loop, with ``--log``'s session log around it when given (``--log-frames``)."""
    if log:
        from rcmcal.ros.log_frames import ALL
        from rcmcal.ros.session_log import run_logged

        return run_logged(plan, log, progress, log_frames or ALL)
    return plan.run(progress)


# -- update ---------------------------------------------------------------------------------


def run_update(args: argparse.Namespace) -> int:
    from rcmcal.calibration import StepBounds, check_update
    from rcmcal.calibration.measured import read_measured
    from rcmcal.calibration.safety import verified_urdf
    from rcmcal.calibration.update import gauss_newton_step, rules_updates
    from rcmcal.cli.commands.update_output import tolerance_verdict, update_parameters

    measured_files = [m.partition("=")[2] if "=" in m else m for m in args.measured]
    check_outputs([args.output], _inputs(args.protocol, args.urdf, *measured_files))
    bounds = StepBounds(args.max_step_mm, args.max_step_deg)
    protocol, setup = _load_protocol_and_setup(None, args.protocol, args.urdf)
    errors = read_measured(args.measured, protocol.plane_names, protocol.rcm_distance_mm)
    if args.method == "gauss-newton":
        changes, unexplained = gauss_newton_step(setup, setup.model, protocol, errors, bounds)
        if unexplained > 1.0:
            print(
                f"rcmcal: warning: the instrument parameters cannot explain the measurements "
                f"(best fit leaves {unexplained:.1f} x the tolerance)",
                file=sys.stderr,
            )
    else:
        changes = rules_updates(protocol, errors, bounds, setup.model)
    software = check_update(
        setup.model, changes, bounds, protocol.instrument_parameters, protocol.display
    )
    from rcmcal.cli.commands.history_args import offline_provenance
    from rcmcal.history.provenance import mark_urdf

    prov = offline_provenance(
        args, measured_files, [], description=args.urdf, protocol=args.protocol
    )
    atomic_write_text(args.output, mark_urdf(verified_urdf(software), prov))
    document = {
        "method": args.method,
        "measured": {
            p: {"position_error_mm": e.position_error_mm, "deviation_deg": e.deviation_deg}
            for p, e in errors.items()
        },
        "updates": {protocol.display(n): v for n, v in changes.items()},
        "parameters": update_parameters(setup, software, list(changes), args.urdf),
        **tolerance_verdict(protocol, errors),
        "output_urdf": args.output,
        "provenance": prov,
    }
    if args.json:
        print_json(document)
    else:
        for name, value in document["updates"].items():
            p = document["parameters"][name]
            was = p.get("current", p["nominal"])
            print(f"{name}: {was:.3f} -> {p['calibrated']:.3f} {p['unit']} ({value:+.3f})")
        if document["within_tolerance"]:
            print("the measurements are already within the protocol's tolerance")
        print(f"wrote {args.output}")
    return 0
