"""``rcmcal protocol``: the plane-decomposition analysis and the calibration protocol."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TextIO

from rcmcal.cli.commands.argtypes import integer, positive, tolerance_deg, tolerance_mm
from rcmcal.cli.commands.common import print_table
from rcmcal.cli.commands.protocol_prediction import add_prediction_arguments, print_prediction
from rcmcal.cli.commands.protocol_prediction import prediction as _prediction
from rcmcal.cli.commands.robot_args import add_robot_arguments, robot_from_args
from rcmcal.cli.output import print_json
from rcmcal.files import atomic_write_text, check_outputs


def register(sub: argparse._SubParsersAction) -> None:
    sub.add_parser(
        "protocol",
        help="analyse how every kinematic parameter affects the RCM and write the protocol",
        description="Perturb every kinematic parameter of the physical robot while the software "
        "model stays nominal, measure the RCM position and radial deviation in two working "
        "planes, and write the calibration protocol (YAML).",
        configure=_arguments,
    )


def _arguments(parser: argparse.ArgumentParser) -> None:
    add_robot_arguments(parser)
    _analysis_arguments(parser)
    add_prediction_arguments(parser)
    parser.add_argument(
        "--all", action="store_true", help="list every parameter, not only those with an effect"
    )
    parser.add_argument(
        "--plot", metavar="DIR", help="write per-parameter trajectory figures (PNG)"
    )
    parser.add_argument("-o", "--output", metavar="FILE.yaml", help="write the protocol file")
    parser.add_argument(
        "--json", action="store_true", help="print the protocol as one JSON document"
    )
    parser.set_defaults(func=run)


def _analysis_arguments(parser: argparse.ArgumentParser) -> None:
    from rcmcal.analysis.analyzer import (
        DEFAULT_DELTA_DEG,
        DEFAULT_DELTA_MM,
        DEFAULT_TOLERANCE_DEG,
        DEFAULT_TOLERANCE_MM,
        DEVIATION_THRESHOLD_DEG,
        POSITION_THRESHOLD_MM,
    )
    from rcmcal.analysis.protocol_fields import MAX_REPETITIONS

    parser.add_argument("--amplitude-deg", type=positive, default=6.0, help="pivot amplitude (6)")
    parser.add_argument(
        "--repetitions",
        type=integer(1, MAX_REPETITIONS),
        default=2,
        help=f"pivots per maneuver (2; at most {MAX_REPETITIONS})",
    )
    parser.add_argument(
        "--delta-mm",
        type=positive,
        default=DEFAULT_DELTA_MM,
        help=f"ablation step of translations ({DEFAULT_DELTA_MM:g})",
    )
    parser.add_argument(
        "--delta-deg",
        type=positive,
        default=DEFAULT_DELTA_DEG,
        help=f"ablation step of rotations and joint offsets ({DEFAULT_DELTA_DEG:g})",
    )
    parser.add_argument(
        "--threshold-mm",
        type=positive,
        default=POSITION_THRESHOLD_MM,
        help=f"position effect counted above this ({POSITION_THRESHOLD_MM:g} mm)",
    )
    parser.add_argument(
        "--threshold-deg",
        type=positive,
        default=DEVIATION_THRESHOLD_DEG,
        help=f"deviation effect counted above this ({DEVIATION_THRESHOLD_DEG:g} deg)",
    )
    parser.add_argument(
        "--tolerance-mm",
        type=tolerance_mm,
        default=DEFAULT_TOLERANCE_MM,
        help=f"calibration tolerance on the RCM position ({DEFAULT_TOLERANCE_MM:g})",
    )
    parser.add_argument(
        "--tolerance-deg",
        type=tolerance_deg,
        default=DEFAULT_TOLERANCE_DEG,
        help=f"calibration tolerance on the deviation ({DEFAULT_TOLERANCE_DEG:g})",
    )


def run(args: argparse.Namespace) -> int:
    from rcmcal.analysis.analyzer import AnalysisSettings, Tolerance, analyse
    from rcmcal.analysis.protocol import build_protocol
    from rcmcal.analysis.protocol_io import dump_yaml, protocol_document

    given = (args.robot, getattr(args, "spec", None), args.rig, args.tool, args.joint_limits)
    inputs = [p for p in given if p and Path(p).is_file()]
    check_outputs([args.output], inputs)
    setup = robot_from_args(args)
    settings = AnalysisSettings(
        amplitude_deg=args.amplitude_deg,
        repetitions=args.repetitions,
        delta_mm=args.delta_mm,
        delta_deg=args.delta_deg,
        position_threshold_mm=args.threshold_mm,
        deviation_threshold_deg=args.threshold_deg,
    )
    tolerance = Tolerance(args.tolerance_mm, args.tolerance_deg)
    analysis = analyse(setup, settings, tolerance)
    protocol = build_protocol(analysis, tolerance)
    prediction = _prediction(args, protocol, setup)  # its inputs refused before any output
    home = setup.home_report()
    if args.plot:
        from rcmcal.report.plots import plot_ablation

        written = plot_ablation(analysis, args.plot)
        print(f"wrote {len(written)} figures to {args.plot}", file=sys.stderr)
    if args.output:
        atomic_write_text(args.output, dump_yaml(protocol))
    if args.json:
        from rcmcal.cli.commands.history_args import offline_provenance

        description = args.robot if Path(args.robot).is_file() else setup.spec.urdf
        document = {**protocol_document(protocol), "prediction": prediction}
        document["home_pose"] = home.as_dict()
        document["provenance"] = offline_provenance(
            args, [], [], mode="simulation", description=description
        )
        print_json(document)
    else:
        print_human(protocol_document(protocol), show_all=args.all)
        print(f"\n{home.line()}")
        print_prediction(prediction)
        if args.output:
            print(f"\nprotocol written to {args.output}")
    return 0


def print_human(protocol: dict, show_all: bool = False, out: TextIO | None = None) -> None:
    """The protocol document as tables: the paper's layout of the named parameters, the
    effects, the identifiability, the steps and the warnings."""
    out = out or sys.stdout
    planes = [p["name"] for p in protocol["planes"]]
    print(
        f"robot {protocol['robot']} ({protocol['dof']} joints), tip frame {protocol['tip_frame']}"
        f"{' (' + protocol['tip_frame_reason'] + ')' if protocol.get('tip_frame_reason') else ''}, "
        f"RCM {protocol['rcm_distance_mm']:g} mm from the tip, maneuver +-{protocol['amplitude_deg']:g} deg "
        f"x{protocol['repetitions']}, delta {protocol['delta_mm']:g} mm / {protocol['delta_deg']:g} deg",
        file=out,
    )
    named = [p for p in protocol["parameters"] if p["name"] != p["urdf_parameter"]]
    if named:  # the paper's Table 1 layout for the named (aliased) parameters
        print("\nNamed parameters (paper layout):", file=out)
        rows = [[plane.upper()] + [p["effects"][plane]["class"] for p in named] for plane in planes]
        rows.append(["instrument"] + ["yes" if p["instrument"] else "" for p in named])
        print_table(["param"] + [p["name"] for p in named], rows, file=out)
    shown = [
        p
        for p in protocol["parameters"]
        if show_all or p["instrument"] or any(e["class"] != "none" for e in p["effects"].values())
    ]
    print(
        f"\nEffects of +delta on the physical robot ({len(shown)} of {len(protocol['parameters'])} "
        "parameters" + ("" if show_all else "; the rest have none, --all lists them") + "):",
        file=out,
    )
    headers = ["parameter", "unit", "nominal"]
    for plane in planes:
        headers += [f"{plane} class", f"{plane} pos mm", f"{plane} dev deg"]
    rows = []
    for p in shown:
        row = [p["name"] + (" *" if p["instrument"] else ""), p["unit"], f"{p['nominal']:.4g}"]
        for plane in planes:
            e = p["effects"][plane]
            row += [e["class"], f"{e['position_mm']:+.3f}", f"{e['deviation_deg']:+.3f}"]
        rows.append(row)
    print_table(headers, rows, file=out)
    print("  * instrument parameter", file=out)
    _print_identifiability(protocol, out)
    _print_steps(protocol, out)
    for warning in protocol["warnings"]:
        print(f"warning: {warning}", file=out)


def _print_identifiability(protocol: dict, out: TextIO) -> None:
    ident = protocol.get("identifiability", {})
    if ident.get("parameters"):
        print(
            f"\nInstrument parameters: rank {ident['rank']} of {len(ident['parameters'])}, "
            f"condition number {ident['condition_number'] or float('inf'):.3g}; identifiable: "
            f"{', '.join(ident['identifiable']) or 'none'}"
            + (
                f"; not identifiable: {', '.join(ident['not_identifiable'])}"
                if ident["not_identifiable"]
                else ""
            ),
            file=out,
        )
    coupled = [
        g
        for g in protocol["coupled"]
        if any(p["name"] in g and p["instrument"] for p in protocol["parameters"])
    ]
    for group in coupled:
        print(f"  acts only jointly: {', '.join(group)}", file=out)


def _print_steps(protocol: dict, out: TextIO) -> None:
    print(
        f"\nCalibration steps (tolerance {protocol['tolerance']['position_mm']:g} mm, "
        f"{protocol['tolerance']['deviation_deg']:g} deg):",
        file=out,
    )
    units = {p["name"]: p.get("unit") or "mm" for p in protocol["parameters"]}
    for i, step in enumerate(protocol["steps"], start=1):
        # a gain is the parameter's change (mm or deg) per mm of position / deg of deviation
        pos = (
            ", ".join(
                f"{n} (gain {step['gains']['position'][n]:+.3g} {units.get(n, 'mm')}/mm)"
                for n in step["position"]
            )
            or "nothing"
        )
        dev = (
            ", ".join(
                f"{n} (gain {step['gains']['deviation'][n]:+.3g} {units.get(n, 'mm')}/deg)"
                for n in step["deviation"]
            )
            or "nothing"
        )
        print(
            f"  {i}. plane {step['plane']}: position -> adjust {pos}; deviation -> adjust {dev}",
            file=out,
        )
