"""``rcmcal calibrate`` (the adjust-test loop) and ``rcmcal update`` (its offline step)."""

from __future__ import annotations

import argparse
import contextlib
import sys
from pathlib import Path
from typing import Any

from rcmcal.calibration.safety import MAX_STEP_DEG, MAX_STEP_MM, verified_urdf
from rcmcal.calibration.update import METHODS
from rcmcal.cli.commands.argtypes import integer, positive, seed
from rcmcal.cli.commands.common import print_table
from rcmcal.cli.commands.rig_args import add_rig_arguments
from rcmcal.errors import RcmcalError
from rcmcal.io import atomic_write_text, check_outputs, print_json
from rcmcal.sim.world import CAMERA_HEIGHT, CAMERA_PIXEL_SIZE_MM, CAMERA_WIDTH

IMAGE_SIZE = integer(64, 16_384)
#: Appended to ``-o`` for the folder of an interrupted maneuver's frames.
INTERRUPTED_SUFFIX = ".interrupted-frames"


def _step_arguments(parser: argparse.ArgumentParser) -> None:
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


def _register_calibrate(sub: argparse._SubParsersAction) -> None:
    cal = sub.add_parser(
        "calibrate",
        help="run the adjust-test calibration loop (simulated robot by default)",
        description="Maneuver in each plane, measure the RCM from the camera frames, update the "
        "software's instrument parameters, repeat until within tolerance; writes the calibrated "
        "URDF (the best verified parameters when the loop stops without converging).",
    )
    cal.add_argument("robot", metavar="ROBOT", help="registered robot name or URDF path")
    cal.add_argument(
        "--protocol", metavar="FILE", help="protocol file (default: analyse the robot now)"
    )
    cal.add_argument("--urdf", metavar="CURRENT.urdf", help="start from these software values")
    cal.add_argument(
        "--driver",
        help="a driver-session plugin (rcmcal_drivers) instead of robot and camera drivers",
    )
    cal.add_argument("--perturb", help="sim: physical errors NAME=VALUE,... (mm or deg)")
    cal.add_argument("--seed", type=seed, help="sim: random instrument assembly seed (0)")
    cal.add_argument("--width", type=IMAGE_SIZE, help=f"sim: image width ({CAMERA_WIDTH})")
    cal.add_argument(
        "--height",
        type=IMAGE_SIZE,
        help=f"sim: image height ({CAMERA_HEIGHT})",
    )
    cal.add_argument(
        "--pixel-size-mm",
        type=positive,
        help=f"sim: mm per pixel ({CAMERA_PIXEL_SIZE_MM:g})",
    )
    cal.add_argument("--segmenter", help="segmentation backend (default: the rig's, or opencv)")
    cal.add_argument(
        "--no-track",
        dest="track",
        action="store_false",
        help="segment every full frame instead of following the needle's window (same result, "
        "about twice the time per frame)",
    )
    cal.add_argument("--method", choices=METHODS, help="update method (default: gauss-newton)")
    cal.add_argument(
        "--tolerance-mm",
        type=positive,
        help="position tolerance (default: the protocol's; 0.5 for a new analysis)",
    )
    cal.add_argument(
        "--tolerance-deg",
        type=positive,
        help="deviation tolerance (default: the protocol's; 1.0 for a new analysis)",
    )
    cal.add_argument(
        "--max-iterations", type=integer(1, 100), help="updates per plane at most (default 6)"
    )
    _step_arguments(cal)
    add_rig_arguments(cal)
    cal.add_argument("-o", "--output", metavar="CALIBRATED.urdf", help="write the calibrated URDF")
    cal.add_argument(
        "--keep-frames",
        metavar="DIR",
        help="where Ctrl-C or SIGTERM mid-maneuver keeps the frames grabbed so far (default: "
        f"CALIBRATED.urdf{INTERRUPTED_SUFFIX} beside -o; without either they are not kept)",
    )
    cal.add_argument("--report", metavar="REPORT.html", help="write a self-contained HTML report")
    cal.add_argument("--json", action="store_true", help="print one JSON document")
    cal.set_defaults(func=run_calibrate)


def register(sub: argparse._SubParsersAction) -> None:
    _register_calibrate(sub)
    up = sub.add_parser(
        "update",
        help="compute the next software parameters from measurements (offline step)",
        description="From the `rcmcal evaluate` results of each plane, compute the next "
        "software parameters and write the URDF (for labs without a driver plugin).",
    )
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


def _tolerance(args: argparse.Namespace, protocol=None):  # noqa: ANN001, ANN202
    """The CLI's tolerance override, completed from the protocol (or the defaults)."""
    from rcmcal.analysis.analyzer import Tolerance

    if args.tolerance_mm is None and args.tolerance_deg is None:
        return None
    base = protocol.tolerance if protocol is not None else Tolerance()
    return Tolerance(
        base.position_mm if args.tolerance_mm is None else args.tolerance_mm,
        base.deviation_deg if args.tolerance_deg is None else args.tolerance_deg,
    )


def _load_protocol_and_setup(
    robot: str | None, protocol_file: str | None, urdf: str | None, tolerance=None
):  # noqa: ANN001, ANN202
    from rcmcal.analysis.analyzer import analyse
    from rcmcal.analysis.protocol import (
        build_protocol,
        check_robot,
        declared_robot,
        with_software_urdf,
    )
    from rcmcal.analysis.protocol_io import load_protocol
    from rcmcal.cli.commands.robot_args import RegisteredRobots, robot_setup
    from rcmcal.robot.resolve import resolve_declared

    if protocol_file:
        protocol = load_protocol(protocol_file)
        setup = resolve_declared(declared_robot(protocol), robot, RegisteredRobots())
        check_robot(protocol, setup.model.checksum, f"protocol {protocol_file}")
    else:
        setup = robot_setup(robot)
        protocol = build_protocol(analyse(setup, tolerance=tolerance), tolerance)
    if urdf:
        setup = with_software_urdf(setup, urdf)
        check_robot(protocol, setup.model.checksum, f"protocol for {urdf}")
    return protocol, setup


def _inputs(*paths: str | None) -> list[str]:
    return [p for p in paths if p and Path(p).is_file()]


# -- calibrate ------------------------------------------------------------------------------


def _session(args: argparse.Namespace, setup, rig):  # noqa: ANN001, ANN202
    """A driver-session plugin (``--driver``), or a robot driver and a camera per plane."""
    from rcmcal.cli.commands.rig_args import rig_choices, uses_rig
    from rcmcal.drivers.rig_session import build_rig_measurement
    from rcmcal.plugin.manager import default_registry

    registry = default_registry()
    if args.driver:
        if uses_rig(args):
            raise RcmcalError(
                "--driver names a driver session: give it, or the rig flags, not both"
            )
        return registry.driver(args.driver).factory(
            setup=setup,
            perturb=args.perturb,
            seed=0 if args.seed is None else args.seed,
            width=args.width,
            height=args.height,
            pixel_size_mm=args.pixel_size_mm,
        )
    robot, cameras = rig_choices(args, rig, [spec.name for spec in setup.plane_specs])
    return build_rig_measurement(
        setup, registry, robot, cameras, setup.needle_length_m * 1e3, args.segmenter, args.track
    )


def _loop_settings(args: argparse.Namespace, rig):  # noqa: ANN001, ANN202
    """Method, iteration limit and segmenter: the flags, else the rig file, else the defaults."""
    from rcmcal.calibration import LoopSettings

    def pick(flag, key, default):  # noqa: ANN001, ANN202
        value = getattr(args, flag)
        if value is None and rig is not None:
            value = getattr(rig, key)
        return default if value is None else value

    defaults = LoopSettings()
    args.segmenter = pick("segmenter", "segmenter", defaults.segmenter)
    return LoopSettings(
        pick("method", "method", defaults.method),
        pick("max_iterations", "max_iterations", defaults.max_iterations),
        args.max_step_mm,
        args.max_step_deg,
        args.segmenter,
        args.track,
    )


def _calibration_document(args, setup, protocol, result, session) -> dict[str, Any]:  # noqa: ANN001
    from rcmcal.calibration import parameter_table

    instrument = list(protocol.instrument_parameters)
    tolerance = protocol.tolerance
    document: dict[str, Any] = {
        "robot": setup.name,
        "converged": result.converged,
        "stop_reason": result.stop_reason,
        "method": result.method,
        "maneuvers": result.maneuvers,
        "iterations": result.iterations,
        "final": {
            p: {"position_error_mm": e.position_error_mm, "deviation_deg": e.deviation_deg}
            for p, e in result.final.items()
        },
        "parameters": parameter_table(setup, result.software, instrument),
        "output_urdf": args.output,
        "tolerance": {
            "position_mm": tolerance.position_mm,
            "deviation_deg": tolerance.deviation_deg,
        },
    }
    truth = session.truth() if hasattr(session, "truth") else None
    if truth is not None:  # a simulated or dry-run robot: what the hidden robot says
        from rcmcal.sim.world import simulation_truth

        document["simulation"] = simulation_truth(setup, protocol, truth, result.software)
        for name, value in document["simulation"]["physical_parameters"].items():
            if name in document["parameters"]:
                document["parameters"][name]["true"] = value
    return document


def run_calibrate(args: argparse.Namespace) -> int:
    from rcmcal.calibration import run_calibration
    from rcmcal.vision.segment import get_segmenter

    check_outputs(
        [args.output, args.report], _inputs(args.protocol, args.urdf, args.robot, args.rig)
    )
    if args.keep_frames:
        _check_keep_folder(Path(args.keep_frames))
    rig = _rig(args)
    settings = _loop_settings(args, rig)
    get_segmenter(args.segmenter)  # fail early on an unknown or unavailable backend
    override = None if args.protocol else _tolerance(args)
    protocol, setup = _load_protocol_and_setup(args.robot, args.protocol, args.urdf, override)
    protocol = protocol.with_tolerance(_tolerance(args, protocol))
    session = _session(args, setup, rig)
    quiet = args.json
    progress = (
        (lambda text: None) if quiet else (lambda text: print(text, file=sys.stderr, flush=True))
    )
    if not quiet:
        t = protocol.tolerance
        print(
            f"calibrating {setup.name} with {_describe_drivers(args, session)}, method "
            f"{settings.method}, tolerance "
            f"{t.position_mm:g} mm / {t.deviation_deg:g} deg",
            file=sys.stderr,
        )
        if hasattr(session, "describe"):
            print(session.describe(), file=sys.stderr)
        limits = getattr(session, "joint_limits", None)
        if limits:
            print(
                f"joint limits: {limits.source} (acceleration limits on "
                f"{', '.join(limits.max_acceleration) or 'no joint'}; maneuvers slowed to fit)",
                file=sys.stderr,
            )
    try:
        with contextlib.ExitStack() as stack:
            if hasattr(session, "open"):  # every camera opens before anything moves
                stack.enter_context(session)
            result = run_calibration(setup, protocol, session, settings, progress)
    except KeyboardInterrupt:  # Ctrl-C or SIGTERM: the robot has been told to stop
        _keep_interrupted_frames(args, setup, session)
        raise
    document = _calibration_document(args, setup, protocol, result, session)
    if args.output:
        atomic_write_text(args.output, verified_urdf(result.software))
    if args.report:
        from rcmcal.report.html import write_report

        write_report(args.report, setup, protocol, result, document)
        document["report"] = args.report
    if args.json:
        print_json(document)
    else:
        print_calibration(document)
    return 0 if result.converged else 1


def _rig(args: argparse.Namespace):  # noqa: ANN202 - rcmcal.drivers.rig.Rig | None
    """The rig file, whose tolerance (when given) acts as the ``--tolerance-*`` flags."""
    if not args.rig:
        return None
    from rcmcal.drivers.rig import load_rig

    rig = load_rig(args.rig)
    if args.tolerance_mm is None:
        args.tolerance_mm = rig.tolerance_mm
    if args.tolerance_deg is None:
        args.tolerance_deg = rig.tolerance_deg
    return rig


def _check_keep_folder(folder: Path) -> None:
    """``--keep-frames`` must be a new or an empty folder (checked before anything moves)."""
    from rcmcal.errors import OutputError

    if folder.exists() and not folder.is_dir():
        raise OutputError(f"--keep-frames {folder} exists and is not a folder")
    if folder.is_dir() and any(folder.iterdir()):
        raise OutputError(f"--keep-frames {folder} is not empty; give a new or empty folder")


def _keep_folder(args: argparse.Namespace) -> Path | None:
    """``--keep-frames``, else a free ``OUTPUT.interrupted-frames`` (``-2``, ``-3`` ... when an
    earlier interrupt left one), else None (no ``-o``: nothing is kept)."""
    if args.keep_frames:
        return Path(args.keep_frames)
    if not args.output:
        return None
    base = Path(f"{args.output}{INTERRUPTED_SUFFIX}")
    candidate, number = base, 1
    while candidate.exists() and not (candidate.is_dir() and not any(candidate.iterdir())):
        number += 1
        candidate = base.with_name(f"{base.name}-{number}")
    return candidate


def _keep_interrupted_frames(args: argparse.Namespace, setup, session) -> None:  # noqa: ANN001
    """Write the frames an interrupt cut short into a folder ``rcmcal evaluate`` reads (all or
    nothing), and say so in one line on stderr. A second interrupt abandons the writing."""
    from rcmcal.drivers.record import write_frames

    held = getattr(session, "interrupted", None)
    if held is None:
        return
    what = f"{len(held.frames)} frames of plane {held.plane} (maneuver {held.number}"
    what += ", complete)" if held.complete else f", {len(held.maneuver.q)} samples commanded)"
    target = _keep_folder(args)
    if target is None:
        print(
            f"rcmcal: the {what} were not kept (give -o or --keep-frames DIR to keep them)",
            file=sys.stderr,
        )
        return
    camera = held.camera
    document = {
        "interrupted": True,
        "robot": setup.name,
        "plane": held.plane,
        "maneuver": held.number,
        "complete": held.complete,
        "commanded_samples": len(held.maneuver.q),
        "camera_driver": type(camera.driver).__name__,
        "camera_file": camera.camera_file,
        "pixel_size_mm": camera.pixel_size_mm,
        "needle_length_mm": session.needle_length_mm,
        "rcm_distance_mm": held.maneuver.rcm_distance_m * 1e3,
    }
    try:
        write_frames(held.frames, target, document)
    except RcmcalError as exc:
        print(f"rcmcal: the {what} could not be kept: {exc}", file=sys.stderr)
        return
    if camera.camera_file:
        scale = f"--camera {camera.camera_file}"
    elif camera.pixel_size_mm is not None:
        scale = f"--pixel-size-mm {camera.pixel_size_mm:g}"
    else:
        scale = "--camera CAMERA.yaml"
    print(
        f"rcmcal: kept the {what} in {target}; measure them with `rcmcal evaluate {target} "
        f"{scale} --needle-length-mm {session.needle_length_mm:g}`",
        file=sys.stderr,
    )


def _describe_drivers(args: argparse.Namespace, session) -> str:  # noqa: ANN001
    if args.driver:
        return f"the {args.driver} driver session"
    cameras = ", ".join(
        f"{plane} {camera.label or type(camera.driver).__name__}"
        for plane, camera in session.plane_cameras.items()
    )
    robot = session.robot_label or type(session.robot_driver).__name__
    return f"robot driver {robot}, cameras {cameras}"


def print_calibration(doc: dict[str, Any]) -> None:
    print(
        f"\n{'converged' if doc['converged'] else 'NOT converged'} ({doc['stop_reason']}); "
        f"maneuvers per plane: " + ", ".join(f"{p} {n}" for p, n in doc["maneuvers"].items())
    )
    rows = [
        [
            i + 1,
            it["plane"],
            f"{it['position_error_mm']:+.3f}",
            f"{it['deviation_deg']:+.3f}",
            ", ".join(f"{n} {v:+.3f}" for n, v in it["updates"].items()) or "-",
        ]
        for i, it in enumerate(doc["iterations"])
    ]
    print()
    print_table(["#", "plane", "position error mm", "deviation deg", "updates"], rows)
    print()
    sim = doc.get("simulation")
    headers = ["parameter", "unit", "nominal", "calibrated"] + (["true"] if sim else [])
    table = []
    for name, p in doc["parameters"].items():
        row = [name, p["unit"], f"{p['nominal']:.3f}", f"{p['calibrated']:.3f}"]
        if sim:
            row.append(f"{sim['physical_parameters'][name]:.3f}")
        table.append(row)
    print_table(headers, table)
    print()
    for plane, e in doc["final"].items():
        line = f"final {plane}: position error {e['position_error_mm']:+.3f} mm, deviation {e['deviation_deg']:+.3f} deg"
        if sim:
            t = sim["true_final"][plane]
            line += f" (true: {t['position_error_mm']:+.3f} mm, {t['deviation_deg']:+.3f} deg)"
        print(line)
    if doc.get("output_urdf"):
        print(f"calibrated URDF: {doc['output_urdf']}")
    if doc.get("report"):
        print(f"report: {doc['report']}")


# -- update ---------------------------------------------------------------------------------


def run_update(args: argparse.Namespace) -> int:
    from rcmcal.calibration import StepBounds, check_update, parameter_table
    from rcmcal.calibration.measured import read_measured
    from rcmcal.calibration.update import gauss_newton_step, rules_updates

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
    atomic_write_text(args.output, verified_urdf(software))
    document = {
        "method": args.method,
        "measured": {
            p: {"position_error_mm": e.position_error_mm, "deviation_deg": e.deviation_deg}
            for p, e in errors.items()
        },
        "updates": {protocol.display(n): v for n, v in changes.items()},
        "parameters": parameter_table(setup, software, list(changes)),
        "output_urdf": args.output,
    }
    if args.json:
        print_json(document)
    else:
        for name, value in document["updates"].items():
            p = document["parameters"][name]
            print(f"{name}: {p['nominal']:.3f} -> {p['calibrated']:.3f} {p['unit']} ({value:+.3f})")
        print(f"wrote {args.output}")
    return 0
