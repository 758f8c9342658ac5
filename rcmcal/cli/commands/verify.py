"""``rcmcal verify``: the verifying maneuver of each plane, nothing updated.

ROBOT names the robot (its spec, planes and simulator); ``--urdf`` is the calibrated
description under test (default: the robot's own). The rig, driver and tracker options are
``calibrate``'s (:mod:`rcmcal.cli.commands.rig_args`). In simulation the physical robot is
ROBOT with ``--perturb`` or ``--assembly-seed`` (not ``--urdf``): a verify of a calibrated URDF
with the calibration's own seed measures the robot that calibration calibrated.

Each plane's maneuver runs ``--repeats`` times (1); the verdict is ``calibrate``'s rule
(:mod:`rcmcal.calibration.verdict`) on the mean of the repeats, their spread counted as the
robot's repeatability: ``--decision guarded`` (the default, ISO 14253-1: within when |error| + U
<= tolerance, out when |error| - U > tolerance, else undecided, exit 3) or ``simple`` (|error| <
tolerance). A measurement that is not a number is undecided (exit 3). Duration: one
maneuver per plane and repeat; on hardware each maneuver lasts the protocol's pivot time (the
``trajectory`` command prints it) plus the measurement of its frames.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import replace
from typing import TYPE_CHECKING, Any

from rcmcal.cli.commands.argtypes import integer, plugin_name, tolerance_deg, tolerance_mm
from rcmcal.cli.commands.history_args import add_history_arguments, history_location
from rcmcal.cli.commands.rig_args import add_rig_arguments
from rcmcal.cli.output import print_json
from rcmcal.files import check_outputs

if TYPE_CHECKING:
    from rcmcal.calibration.loop import Measurement
    from rcmcal.calibration.plan import CalibrationPlan

#: Largest ``--repeats``.
MAX_REPEATS = 20


def register(sub: argparse._SubParsersAction) -> None:
    sub.add_parser(
        "verify",
        help="check a calibrated robot: the verifying maneuver per plane, nothing updated",
        description="Run only the verifying maneuver of each plane with the calibrated URDF "
        "(--urdf) and judge it by calibrate's rule: exit 0 within tolerance, 1 out of it.",
        configure=_arguments,
    )


def _arguments(parser: argparse.ArgumentParser) -> None:
    from rcmcal.calibration.safety import MAX_STEP_DEG, MAX_STEP_MM

    parser.add_argument("robot", metavar="ROBOT", help="registered robot name, URDF, xacro, spec")
    parser.add_argument(
        "--urdf", metavar="CALIBRATED.urdf", help="the description under test (default: ROBOT's)"
    )
    parser.add_argument(
        "--protocol", metavar="FILE", help="protocol file (default: analyse the robot now)"
    )
    parser.add_argument(
        "--repeats", type=integer(1, MAX_REPEATS), default=1, help="maneuvers per plane (1)"
    )
    parser.add_argument("--segmenter", type=plugin_name, help="segmentation backend")
    parser.add_argument(
        "--no-follow", dest="follow", action="store_false", help="segment every full frame"
    )
    parser.add_argument("--tolerance-mm", type=tolerance_mm, help="position tolerance (0.5)")
    parser.add_argument("--tolerance-deg", type=tolerance_deg, help="deviation tolerance (1.0)")
    from rcmcal.uncertainty.decision import DECISION_RULES

    parser.add_argument(
        "--decision",
        choices=DECISION_RULES,
        default="guarded",
        help="the verdict's rule, as calibrate's: guarded (default) or simple",
    )
    add_rig_arguments(parser)
    parser.add_argument("--json", action="store_true", help="print one JSON document")
    add_history_arguments(parser)
    # what build_plan reads of calibrate's loop flags: no update is made, so their defaults
    parser.set_defaults(
        func=run_verify,
        method=None,
        max_iterations=None,
        max_step_mm=MAX_STEP_MM,
        max_step_deg=MAX_STEP_DEG,
    )


def verify_plan(args: argparse.Namespace) -> CalibrationPlan:
    """``calibrate``'s plan of the physical robot (ROBOT and the sim flags), whose software
    model is then ``--urdf``'s."""
    from rcmcal.analysis.protocol import check_robot, with_software_urdf
    from rcmcal.cli.commands.calibrate import build_plan

    plan = build_plan(argparse.Namespace(**{**vars(args), "urdf": None}))
    if not args.urdf:
        return plan
    software = with_software_urdf(plan.setup, args.urdf)
    check_robot(plan.protocol, software.model.checksum, f"protocol for {args.urdf}")
    return replace(plan, setup=software)


def run_verify(args: argparse.Namespace) -> int:
    from rcmcal.cli import preflight
    from rcmcal.cli.commands.calibrate import _inputs
    from rcmcal.cli.commands.rehearsal import rehearsal_of
    from rcmcal.cli.commands.run_provenance import rig_provenance
    from rcmcal.cli.progress import Progress
    from rcmcal.history.provenance import utc_now

    started, clock = utc_now(), time.perf_counter()
    history = history_location(args)
    check_outputs([], _inputs(args.protocol, args.urdf, args.robot, args.rig))
    plan = verify_plan(args)
    rig = plan.source
    rehearsal = rehearsal_of(rig.robot_driver)
    progress = Progress.of(args)
    rig.progress = progress.counter("frames measured")
    with rig, progress:
        preflight.check_camera_sizes(rig)
        preflight.passed()
        if not args.json and rehearsal:
            print(rehearsal.line(), file=sys.stderr)
        measured, undecided = _measure(plan, args.repeats, progress.line)
    document = verify_document(plan, measured, undecided, rig.truth(), args.urdf, args.decision)
    document["duration_s"] = time.perf_counter() - clock
    document["provenance"] = rig_provenance(args, plan, rehearsal, started)
    document["history"] = _record(history, args, plan, document)
    if args.json:
        print_json(document)
    else:
        _print(document)
    return {"within": 0, "out": 1, "undecided": 3}[document["verdict"]]


def _measure(plan: CalibrationPlan, repeats: int, progress: Any) -> tuple[list[Measurement], bool]:
    """Every plane's verifying maneuver, ``repeats`` times; True when one is not a number."""
    from rcmcal.calibration import loop as loop_module

    loop = loop_module.CalibrationLoop(
        plan.setup, plan.protocol, plan.source, plan.settings, progress
    )
    try:
        for _ in range(repeats):
            for plane in loop.plane_order:
                loop.measure(plane)
    except loop_module._Stop:  # a measurement that is not a number: the loop's own stop
        return loop.measurements, True
    return loop.measurements, False


def verify_document(
    plan: CalibrationPlan,
    measured: list[Measurement],
    undecided: bool,
    physical: Any,
    urdf: str | None,
    decision_rule: str = "guarded",
) -> dict[str, Any]:
    """The ``--json`` document: the verdict (``decision_rule``'s, on every plane's repeats),
    each plane's mean error with its budget, and the repeats."""
    from rcmcal.calibration.update import PlaneResidual, error_norm
    from rcmcal.calibration.verdict import decide_calibration, verdict_document, verify_plane
    from rcmcal.history.record import measurement_uncertainty

    protocol, t = plan.protocol, plan.protocol.tolerance
    final, maneuvers, planes = {}, {}, []
    for plane in protocol.plane_names:
        mine = [m for m in measured if m.plane == plane]
        maneuvers[plane] = len(mine)
        if not mine:
            continue
        mean = PlaneResidual(
            sum(m.error.position_error_mm for m in mine) / len(mine),
            sum(m.error.deviation_deg for m in mine) / len(mine),
        )
        readings = [(m.error.position_error_mm, m.error.deviation_deg, m.evaluation) for m in mine]
        planes.append(verify_plane(plane, readings))
        final[plane] = {
            "position_error_mm": mean.position_error_mm,
            "deviation_deg": mean.deviation_deg,
            "within_tolerance": error_norm(mean, protocol) < 1.0,
            # the error bars the history keeps: U of the plane's whole budget, repeats included
            "uncertainty": measurement_uncertainty({"uncertainty": planes[-1].budget.as_dict()}),
        }
    decision = decide_calibration(planes, t.position_mm, t.deviation_deg, decision_rule)
    verdict_keys = verdict_document(planes, decision)
    if undecided or len(final) < len(protocol.plane_names):
        verdict_keys["verdict"] = "undecided"
        verdict_keys["verdict_reason"] = "a plane's measurement is missing or not a number"
    document: dict[str, Any] = {
        "robot": plan.setup.name,
        "urdf": urdf,
        **verdict_keys,
        "maneuvers": maneuvers,
        "final": final,
        "repeats": [
            {
                "plane": m.plane,
                "position_error_mm": m.error.position_error_mm,
                "deviation_deg": m.error.deviation_deg,
            }
            for m in measured
        ],
        "tolerance": {"position_mm": t.position_mm, "deviation_deg": t.deviation_deg},
    }
    if physical is not None:
        from rcmcal.sim.world import simulation_truth

        document["simulation"] = simulation_truth(plan.setup, protocol, physical, plan.setup.model)
    return document


def _record(history: Any, args: argparse.Namespace, plan: CalibrationPlan, doc: dict) -> Any:
    from rcmcal.cli.commands.history_args import record_run
    from rcmcal.history.record import RunRecord, rcm_result

    t = plan.protocol.tolerance
    results = {
        plane: rcm_result(
            f["position_error_mm"], f["deviation_deg"], {}, t.position_mm, t.deviation_deg
        )
        | {"uncertainty": f["uncertainty"]}
        for plane, f in doc["final"].items()
    }
    record = RunRecord(
        "verify",
        doc["provenance"],
        plan.setup.name,
        args.robot_serial,
        args.instrument_id,
        doc["verdict"],
        results,
        {"within": 0, "out": 1, "undecided": 3}[doc["verdict"]],
    )
    return record_run(history, record)


def _print(doc: dict[str, Any]) -> None:
    t = doc["tolerance"]
    print(
        f"{doc['verdict'].upper()}: {doc['robot']} "
        f"({doc['urdf'] or 'its own description'}), tolerance {t['position_mm']:g} mm / "
        f"{t['deviation_deg']:g} deg, {doc['duration_s']:.1f} s"
    )
    sim = doc.get("simulation")
    for plane, f in doc["final"].items():
        u = f["uncertainty"]
        bar = f" (+- {u['position_mm']:.3f} mm, {u['deviation_deg']:.3f} deg)" if u["kind"] else ""
        line = (
            f"plane {plane}: position error {f['position_error_mm']:+.3f} mm, deviation "
            f"{f['deviation_deg']:+.3f} deg{bar} over {doc['maneuvers'][plane]} maneuver(s)"
        )
        if sim:
            true = sim["true_final"][plane]
            line += (
                f" (true: {true['position_error_mm']:+.3f} mm, {true['deviation_deg']:+.3f} deg)"
            )
        print(line)
    if doc.get("history"):
        print(f"history: run {doc['history']['run_id']} in {doc['history']['store']}")
