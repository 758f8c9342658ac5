"""``rcmcal calibrate`` (the adjust-test loop) and ``rcmcal update`` (its offline step)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from rcmcal.commands.common import print_table
from rcmcal.errors import RcmcalError
from rcmcal.io import atomic_write_text, print_json
from rcmcal.update import MAX_STEP_DEG, MAX_STEP_MM, METHODS


def register(sub: argparse._SubParsersAction) -> None:
    cal = sub.add_parser(
        "calibrate",
        help="run the adjust-test calibration loop (simulated robot by default)",
        description="Maneuver in each plane, measure the RCM from the camera frames, update the "
        "software's instrument parameters, repeat until within tolerance; writes the calibrated URDF.",
    )
    cal.add_argument("robot", metavar="ROBOT", help="registered robot name or URDF path")
    cal.add_argument(
        "--protocol", metavar="FILE", help="protocol file (default: analyse the robot now)"
    )
    cal.add_argument("--urdf", metavar="CURRENT.urdf", help="start from these software values")
    cal.add_argument("--driver", default="sim", help="robot driver plugin (default: sim)")
    cal.add_argument("--perturb", help="sim: physical errors NAME=VALUE,... (mm or deg)")
    cal.add_argument("--seed", type=int, default=0, help="sim: random instrument assembly seed (0)")
    cal.add_argument("--width", type=int, default=4024, help="sim: image width (4024)")
    cal.add_argument("--height", type=int, default=3036, help="sim: image height (3036)")
    cal.add_argument("--pixel-size-mm", type=float, default=0.016, help="sim: mm per pixel (0.016)")
    cal.add_argument("--segmenter", default="opencv", help="segmentation backend (opencv)")
    cal.add_argument("--method", choices=METHODS, default="gauss-newton", help="update method")
    cal.add_argument("--tolerance-mm", type=float, default=0.5, help="position tolerance (0.5)")
    cal.add_argument("--tolerance-deg", type=float, default=1.0, help="deviation tolerance (1.0)")
    cal.add_argument("--max-iterations", type=int, default=6, help="updates per plane at most (6)")
    cal.add_argument(
        "--max-step-mm",
        type=float,
        default=MAX_STEP_MM,
        help=f"bound of one update of a translation ({MAX_STEP_MM:g} mm)",
    )
    cal.add_argument(
        "--max-step-deg",
        type=float,
        default=MAX_STEP_DEG,
        help=f"bound of one update of a rotation ({MAX_STEP_DEG:g} deg)",
    )
    cal.add_argument("-o", "--output", metavar="CALIBRATED.urdf", help="write the calibrated URDF")
    cal.add_argument("--report", metavar="REPORT.html", help="write a self-contained HTML report")
    cal.add_argument("--json", action="store_true", help="print one JSON document")
    cal.set_defaults(func=run_calibrate)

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
    up.add_argument("--max-step-mm", type=float, default=MAX_STEP_MM)
    up.add_argument("--max-step-deg", type=float, default=MAX_STEP_DEG)
    up.add_argument("-o", "--output", required=True, metavar="NEXT.urdf", help="the next URDF")
    up.add_argument("--json", action="store_true", help="print one JSON document")
    up.set_defaults(func=run_update)


# -- shared ---------------------------------------------------------------------------------


def _load_protocol_and_setup(
    robot: str | None,
    protocol_file: str | None,
    urdf: str | None,
    tolerance_mm: float,
    tolerance_deg: float,
):  # noqa: ANN202
    from rcmcal.analysis import analyse
    from rcmcal.commands.robot_args import robot_setup
    from rcmcal.protocol import (
        build_protocol,
        check_robot,
        load_protocol,
        setup_from_protocol,
        with_software_urdf,
    )

    if protocol_file:
        protocol = load_protocol(protocol_file)
        setup = setup_from_protocol(protocol, robot)
        check_robot(protocol, setup.model.checksum, f"protocol {protocol_file}")
    else:
        setup = robot_setup(robot)
        protocol = build_protocol(
            analyse(setup, tolerance_mm=tolerance_mm, tolerance_deg=tolerance_deg),
            tolerance_mm,
            tolerance_deg,
        )
    if urdf:
        setup = with_software_urdf(setup, urdf)
        check_robot(protocol, setup.model.checksum, f"protocol for {urdf}")
    return protocol, setup


def _positive(args: argparse.Namespace, *names: str) -> None:
    for name in names:
        if getattr(args, name) <= 0:
            raise RcmcalError(f"--{name.replace('_', '-')} must be positive")


# -- calibrate ------------------------------------------------------------------------------


def run_calibrate(args: argparse.Namespace) -> int:
    from rcmcal.calibration import CalibrationLoop, LoopSettings, parameter_table
    from rcmcal.plugins import default_registry
    from rcmcal.vision.segment import get_segmenter

    _positive(args, "tolerance_mm", "tolerance_deg", "max_step_mm", "max_step_deg", "pixel_size_mm")
    get_segmenter(args.segmenter)  # fail early on an unknown or unavailable backend
    driver = default_registry().driver(args.driver)
    protocol, setup = _load_protocol_and_setup(
        args.robot, args.protocol, args.urdf, args.tolerance_mm, args.tolerance_deg
    )
    session = driver.factory(
        setup=setup,
        perturb=args.perturb,
        seed=args.seed,
        width=args.width,
        height=args.height,
        pixel_size_mm=args.pixel_size_mm,
    )
    quiet = args.json
    progress = (
        (lambda text: None) if quiet else (lambda text: print(text, file=sys.stderr, flush=True))
    )
    if not quiet:
        print(
            f"calibrating {setup.name} with {args.driver} driver, method {args.method}, tolerance "
            f"{args.tolerance_mm:g} mm / {args.tolerance_deg:g} deg",
            file=sys.stderr,
        )
        if hasattr(session, "describe"):
            print(session.describe(), file=sys.stderr)
    settings = LoopSettings(
        args.method,
        args.tolerance_mm,
        args.tolerance_deg,
        args.max_iterations,
        args.max_step_mm,
        args.max_step_deg,
        args.segmenter,
    )
    loop = CalibrationLoop(setup, protocol, session, settings, progress)
    result = loop.run()
    instrument = [setup.canonical(p["name"]) for p in protocol["parameters"] if p["instrument"]]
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
        "tolerance": {"position_mm": args.tolerance_mm, "deviation_deg": args.tolerance_deg},
    }
    if hasattr(session, "truth"):
        document["simulation"] = simulation_truth(
            setup, protocol, session, result.software, instrument
        )
    if args.output:
        atomic_write_text(args.output, result.software.to_xml())
    if args.report:
        from rcmcal.report import write_report

        write_report(args.report, setup, protocol, result, document, session)
        document["report"] = args.report
    if args.json:
        print_json(document)
    else:
        print_calibration(document)
    return 0 if result.converged else 1


def simulation_truth(setup, protocol, session, software, instrument) -> dict[str, Any]:  # noqa: ANN001
    """What the hidden physical robot says (reports only): true parameters and true errors."""
    from rcmcal.analysis import PlaneAnalyzer, user_scale
    from rcmcal.update import analysis_settings

    physical = session.truth()
    analyzer = PlaneAnalyzer(setup, analysis_settings(protocol), software=software)
    true_errors = analyzer.measure(physical)
    return {
        "physical_parameters": {
            setup.display(n): physical.values[n] / user_scale(physical, n) for n in instrument
        },
        "true_final": {
            p: {"position_error_mm": m.position_mm, "deviation_deg": m.deviation_deg}
            for p, m in true_errors.items()
        },
        "parameter_error": {
            setup.display(n): (software.values[n] - physical.values[n]) / user_scale(physical, n)
            for n in instrument
        },
    }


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


def _read_measurements(items: list[str], planes: list[str]) -> dict[str, dict]:
    measured: dict[str, dict] = {}
    for item in items:
        plane, _, path = item.partition("=") if "=" in item else ("", "", item)
        file = Path(path)
        if not file.is_file():
            raise RcmcalError(f"measurement file not found: {file}")
        try:
            doc = json.loads(file.read_text())
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise RcmcalError(f"{file}: not JSON ({exc})") from None
        entries = {plane: doc} if plane else doc
        if not isinstance(entries, dict):
            raise RcmcalError(f"{file}: expected an `rcmcal evaluate` result or {{PLANE: result}}")
        for name, result in entries.items():
            if name not in planes:
                raise RcmcalError(
                    f"{file}: unknown plane {name!r} (protocol planes: {', '.join(planes)})"
                )
            if not isinstance(result, dict) or not all(
                isinstance(result.get(k), (int, float)) for k in ("rcm_to_tip_mm", "deviation_deg")
            ):
                raise RcmcalError(
                    f"{file}: plane {name}: needs rcm_to_tip_mm and deviation_deg "
                    "(the JSON of `rcmcal evaluate`)"
                )
            measured[name] = result
    return measured


def run_update(args: argparse.Namespace) -> int:
    from rcmcal.calibration import parameter_table
    from rcmcal.update import PlaneError, apply_changes, gauss_newton_step, rules_update

    _positive(args, "max_step_mm", "max_step_deg")
    protocol, setup = _load_protocol_and_setup(None, args.protocol, args.urdf, 0.5, 1.0)
    planes = [p["name"] for p in protocol["planes"]]
    measured = _read_measurements(args.measured, planes)
    target_mm = protocol["rcm_distance_mm"]
    errors = {
        p: PlaneError(r["rcm_to_tip_mm"] - target_mm, r["deviation_deg"])
        for p, r in measured.items()
    }
    if args.method == "gauss-newton":
        changes, unexplained = gauss_newton_step(
            setup, setup.model, protocol, errors, args.max_step_mm, args.max_step_deg
        )
        if unexplained > 1.0:
            print(
                f"rcmcal: warning: the instrument parameters cannot explain the measurements "
                f"(best fit leaves {unexplained:.1f} x the tolerance)",
                file=sys.stderr,
            )
    else:
        changes = {}
        for plane, error in errors.items():
            for name, value in rules_update(
                setup, protocol, plane, error, args.max_step_mm, args.max_step_deg
            ).items():
                changes[name] = changes.get(name, 0.0) + value
    software = apply_changes(setup.model, changes)
    atomic_write_text(args.output, software.to_xml())
    document = {
        "method": args.method,
        "measured": {
            p: {"position_error_mm": e.position_error_mm, "deviation_deg": e.deviation_deg}
            for p, e in errors.items()
        },
        "updates": {setup.display(n): v for n, v in changes.items()},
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
