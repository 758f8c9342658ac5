"""What ``rcmcal calibrate`` shows and writes: the banner, the JSON document (with the hidden
robot's truth when the robot driver simulates one), the human summary, and the frames an
interrupt cut short."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from rcmcal.cli.commands.common import print_table
from rcmcal.errors import RcmcalError

if TYPE_CHECKING:  # the kinematics (Pinocchio) load when a command runs, not at start-up
    from rcmcal.calibration.loop import CalibrationResult
    from rcmcal.calibration.plan import CalibrationPlan
    from rcmcal.cli.commands.rehearsal import Rehearsal
    from rcmcal.drivers.rig_session import PlaneCamera, RigMeasurement
    from rcmcal.history.location import StoreLocation
    from rcmcal.robot.model import RobotModel
    from rcmcal.robot.setup import RobotSetup

#: Appended to ``-o`` for the folder of an interrupted maneuver's frames.
INTERRUPTED_SUFFIX = ".interrupted-frames"


def simulated_robot_words(driver: object) -> str:
    """``assembly seed 3, gravity off`` for a simulated robot (``sim``, ``pybullet``), which
    assembly it rehearses and whether gravity (m/s^2) acts; "" for a real robot's driver."""
    if not hasattr(driver, "assembly_seed"):
        return ""
    seed = driver.assembly_seed
    rehearsal = getattr(driver, "rehearsal", None) or {}
    if seed is not None:
        assembly = f"assembly seed {seed}"
    elif rehearsal.get("physical_urdf"):
        assembly = f"assembly of {rehearsal['physical_urdf']}"
    elif getattr(driver, "perturb", None):
        assembly = f"assembly perturbed by {driver.perturb}"
    else:
        assembly = "the nominal assembly (perfect)"
    gravity = float(getattr(driver, "gravity_m_s2", 0.0) or 0.0)
    return f"{assembly}, gravity " + (f"on ({gravity:g} m/s^2)" if gravity else "off")


def print_banner(plan: CalibrationPlan[RigMeasurement]) -> None:
    """The robot, its drivers and devices, the method, the tolerance, the home pose (needle tip,
    RCM, clearance, singularity measure, joint travel) and the joint limits."""
    rig, t = plan.source, plan.protocol.tolerance
    cameras = ", ".join(
        f"{plane} {camera.label or type(camera.driver).__name__}"
        for plane, camera in rig.plane_cameras.items()
    )
    robot = rig.robot_label or type(rig.robot_driver).__name__
    tracker = getattr(rig, "tracker_label", None)  # a TrackerMeasurement measures instead
    measured = f"tracker {tracker}" if tracker else f"cameras {cameras}"
    print(
        f"calibrating {plan.setup.name} with robot driver {robot}, {measured}, "
        f"method {plan.settings.method}, tolerance "
        f"{t.position_mm:g} mm / {t.deviation_deg:g} deg" + _predicted_words(plan),
        file=sys.stderr,
    )
    print(plan.setup.home_report().line(), file=sys.stderr)
    simulated = simulated_robot_words(rig.robot_driver)
    if simulated:
        print(f"simulated robot: {simulated}", file=sys.stderr)
    side = getattr(rig, "side_camera", None)
    depth = {p: side(p) for p in rig.plane_cameras} if side and not tracker else {}
    if any(depth.values()):
        print(
            "needle depth: measured through the other plane's camera ("
            + ", ".join(f"plane {p} by camera {s}" for p, s in depth.items() if s)
            + "; the camera files share a rig frame)",
            file=sys.stderr,
        )
    limits = rig.joint_limits
    if limits:
        print(
            f"joint limits: {limits.source} (acceleration limits on "
            f"{', '.join(limits.max_acceleration) or 'no joint'}; maneuvers slowed to fit)",
            file=sys.stderr,
        )


def _predicted_words(plan: CalibrationPlan[RigMeasurement]) -> str:
    """``; predicted U 0.0160 mm (xz), ...`` (the banner's, before anything moves)."""
    predicted = predictions(plan)
    if not predicted:
        return ""
    return "; predicted U (k = 2) " + ", ".join(
        f"{u['U_mm']:.4f} mm ({p})" for p, u in predicted.items()
    )


def predictions(plan: CalibrationPlan[RigMeasurement]) -> dict[str, dict[str, Any]]:
    """Each camera plane's predicted budget (:mod:`rcmcal.uncertainty.predict`) from its pixel
    size (or its camera model's at the plane), the protocol's frames and amplitude, at the
    default line noise and the maneuver's own RMS angle (as ``protocol`` predicts), and a
    simulated camera's hub face (:mod:`rcmcal.uncertainty.face_size`); none for a tracker."""
    import math

    from rcmcal.geometry.pivot import pivot_angles
    from rcmcal.uncertainty.predict import predict_camera

    m, setup = plan.protocol.maneuver, plan.setup
    frames = m.samples_per_cycle * m.repetitions + 1
    shoulder_to_rcm = setup.needle_length_m * 1e3 - plan.protocol.rcm_distance_mm
    amplitude = math.radians(m.amplitude_deg)
    angles = pivot_angles(amplitude, m.repetitions, m.samples_per_cycle)[1]
    sweep_rms = math.sqrt(float((angles**2).mean())) / amplitude
    out = {}
    for plane, camera in plan.source.plane_cameras.items():
        pixel = camera.pixel_size_mm
        if pixel is None and camera.camera_model is not None and camera.camera_model.has_plane:
            pixel = camera.camera_model.nominal_pixel_size_mm()
        if pixel:
            face = getattr(camera.driver, "face_size", None)  # a simulated camera's hub
            budget = predict_camera(
                pixel, frames, m.amplitude_deg, shoulder_to_rcm, sweep_rms=sweep_rms,
                face=face() if callable(face) else None,
            )  # fmt: skip
            out[plane] = budget.as_dict()
    return out


def calibration_document(
    plan: CalibrationPlan[RigMeasurement],
    result: CalibrationResult,
    physical: RobotModel | None,
    output_urdf: str | None,
    decision_rule: str = "guarded",
) -> dict[str, Any]:
    """The ``--json`` document; ``physical``: the hidden robot of a simulated or dry-run robot
    driver (its values go to ``simulation`` and ``parameters.NAME.true``), else None;
    ``decision_rule``: the verdict's (:mod:`rcmcal.calibration.verdict`)."""
    from rcmcal.calibration.loop import parameter_table
    from rcmcal.calibration.verdict import decide_calibration, verdict_document, verifications

    setup, protocol = plan.setup, plan.protocol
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
        "parameters": parameter_table(setup, result.software, list(protocol.instrument_parameters)),
        "output_urdf": output_urdf,
        "tolerance": {
            "position_mm": tolerance.position_mm,
            "deviation_deg": tolerance.deviation_deg,
        },
        "home_pose": setup.home_report().as_dict(),  # the software model's, base frame, mm
    }
    if result.diagnosis:
        document["diagnosis"] = result.diagnosis
    planes = verifications(result)
    decision = decide_calibration(
        planes, tolerance.position_mm, tolerance.deviation_deg, decision_rule
    )
    document.update(verdict_document(planes, decision))
    for p in planes:
        document["final"][p.plane]["uncertainty"] = p.budget.as_dict()
        document["final"][p.plane]["verdict"] = document["verification"][p.plane]["verdict"]
    if any(len(p.readings) > 1 for p in planes):
        document["repeats"] = [
            {"plane": p.plane, "position_error_mm": e, "deviation_deg": d}
            for p in planes
            for e, d in p.readings
        ]
    if physical is not None:
        from rcmcal.sim.world import simulation_truth

        document["simulation"] = simulation_truth(setup, protocol, physical, result.software)
        for name, value in document["simulation"]["physical_parameters"].items():
            if name in document["parameters"]:
                document["parameters"][name]["true"] = value
    return document


def write_outputs(
    plan: CalibrationPlan[RigMeasurement],
    result: CalibrationResult,
    document: dict[str, Any],
    output_urdf: str | None,
    report: str | None,
    rehearsal: Rehearsal | None = None,
) -> None:
    """The calibrated URDF (``-o``) and the HTML report (``--report``): both written or
    neither (:class:`~rcmcal.files.OutputTransaction`); ``document["report"]`` names the report.
    A dry run's ``rehearsal`` marks both (the URDF's comment, the report's title);
    ``document["provenance"]`` goes into the URDF's header comment and the report, whose title
    says the mode (simulation, rehearsal, hardware)."""
    from rcmcal.calibration.safety import verified_urdf
    from rcmcal.calibration.verdict import mark_unconverged
    from rcmcal.files import OutputTransaction
    from rcmcal.history.provenance import MODE_WORDS, mark_urdf

    prov = document.get("provenance")
    urdf = verified_urdf(result.software) if output_urdf else None
    if urdf is not None and not result.converged:  # written only under --keep-unconverged
        urdf = mark_unconverged(urdf, result.stop_reason)
    if urdf is not None and prov:
        urdf = mark_urdf(urdf, prov)
    with OutputTransaction() as outputs:
        if output_urdf and urdf is not None:
            outputs.write_text(output_urdf, rehearsal.mark(urdf) if rehearsal else urdf)
        if report:
            from rcmcal.report.html import write_report

            title = rehearsal.title(plan.setup.name) if rehearsal else None
            if title is None and prov:
                title = f"RCM calibration of {plan.setup.name} ({MODE_WORDS[prov['mode']]})"
            write_report(
                outputs.stage(report), plan.setup, plan.protocol, result, document, title=title
            )
            document["report"] = report


def record_calibration(
    history: StoreLocation | None,
    args: Any,
    plan: CalibrationPlan[RigMeasurement],
    result: CalibrationResult,
    document: dict[str, Any],
) -> dict[str, Any] | None:
    """Record the run in the history (``{store, run_id}``, or None: not recorded)."""
    from rcmcal.cli.commands.history_args import rcm_results, record_run
    from rcmcal.history.record import RunRecord

    results = rcm_results(
        result.final, result.measurements, result.software.values, plan.protocol.tolerance
    )
    record = RunRecord(
        "calibrate",
        document["provenance"],
        plan.setup.name,
        args.robot_serial,
        args.instrument_id,
        "within" if result.converged else "out",
        results,
        0 if result.converged else 1,
    )
    return record_run(history, record)


def _iteration_rows(doc: dict[str, Any]) -> list[list[Any]]:
    """The console's iteration rows. A Gauss-Newton update is fitted to every plane's latest
    measurement at once: it gets its own row (plane ``all: xz+xy``), not the first plane's."""
    joint = doc.get("method") == "gauss-newton"
    planes = "+".join(doc["maneuvers"])
    rows: list[list[Any]] = []
    pending: dict[int, str] = {}  # row index after which an update row goes
    for i, it in enumerate(doc["iterations"]):
        text = ", ".join(f"{n} {v:+.3f}" for n, v in it["updates"].items()) or "-"
        row = [i + 1, it["plane"], f"{it['position_error_mm']:+.3f}", f"{it['deviation_deg']:+.3f}"]
        if joint and it["updates"]:  # fitted after the round's last plane was measured
            last = min(i + len(doc["maneuvers"]) - 1, len(doc["iterations"]) - 1)
            pending[last] = text
            text = "-"
        rows.append([*row, text])
        if i in pending:
            rows.append(["", f"all: {planes}", "", "", pending.pop(i)])
    return rows


def print_calibration(doc: dict[str, Any]) -> None:
    print(
        f"\n{'converged' if doc['converged'] else 'NOT converged'} ({doc['stop_reason']}); "
        f"maneuvers per plane: " + ", ".join(f"{p} {n}" for p, n in doc["maneuvers"].items())
    )
    print()
    print_table(
        ["#", "plane", "position error mm", "deviation deg", "updates"], _iteration_rows(doc)
    )
    print()
    _print_parameters(doc)
    print()
    sim = doc.get("simulation")
    for plane, e in doc["final"].items():
        line = (
            f"final {plane}: position error {e['position_error_mm']:+.3f} mm, "
            f"deviation {e['deviation_deg']:+.3f} deg"
        )
        if sim:
            t = sim["true_final"][plane]
            line += f" (true: {t['position_error_mm']:+.3f} mm, {t['deviation_deg']:+.3f} deg)"
        print(line)
    _print_diagnosis(doc)
    _print_verdict(doc)
    if doc.get("output_urdf"):
        print(f"calibrated URDF: {doc['output_urdf']}")
    if doc.get("output_urdf_withheld"):
        print(
            f"no calibrated URDF written to {doc['output_urdf_withheld']}: the loop did not "
            "converge (--keep-unconverged writes it, marked as not converged)"
        )
    if doc.get("report"):
        print(f"report: {doc['report']}")
    if doc.get("history"):
        print(f"history: run {doc['history']['run_id']} in {doc['history']['store']}")


def _print_verdict(doc: dict[str, Any]) -> None:
    from rcmcal.cli.commands.budget_text import plus_minus, print_budget

    for plane, v in doc.get("verification", {}).items():
        n = len(v["repeats"])
        print(
            f"verified {plane}: position error {v['position_error_mm']:+.3f} mm, deviation "
            f"{v['deviation_deg']:+.3f} deg, {plus_minus(v['uncertainty'])}"
            + (f", mean of {n} repeats" if n > 1 else "")
            + f": {v['verdict']}"
        )
        print_budget(v["uncertainty"])
    rule = doc.get("decision_rule", "guarded")
    print(f"verdict ({rule} rule): {doc.get('verdict')}")
    if doc.get("verdict_reason"):
        print(doc["verdict_reason"])


def _print_diagnosis(doc: dict[str, Any]) -> None:
    ranked = doc.get("diagnosis")
    if not ranked:
        return
    print("diagnosis (what explains both planes' errors, with the instrument parameters):")
    for c in ranked:
        tie = " (cannot be told apart from the best)" if c["tied"] and c is not ranked[0] else ""
        print(
            f"  {_candidate(c)}: leaves {c['residual_mm']:.3f} mm, {c['residual_deg']:.3f} deg{tie}"
        )
    if sum(c["tied"] for c in ranked) > 1:
        print(
            "  (the measurements cannot tell the tied ones apart: they are ranked by the error "
            "each needs against the arm's accuracy class)"
        )


def _candidate(c: dict[str, Any]) -> str:
    """``name (same error: other) +0.200 deg (4.0 x its class)``, its parameters joined."""
    parts = []
    for name in c["parameters"]:
        same = c.get("equivalent", {}).get(name)
        shown = f"{name} (same error: {', '.join(same)})" if same else name
        if name in c.get("sizes", {}):
            shown += f" {c['sizes'][name]:+.3f} {c.get('units', {}).get(name, '')}".rstrip()
        parts.append(shown)
    multiple = f" ({c['class_multiple']:.1f} x its class)" if "class_multiple" in c else ""
    return " + ".join(parts) + multiple


def exit_code(result: CalibrationResult, doc: dict[str, Any]) -> int:
    """0 within, 1 not converged (or out), 3 undecided (SPEC.md's exit codes)."""
    if not result.converged or doc.get("verdict") == "out":
        return 1
    return 3 if doc.get("verdict") == "undecided" else 0


def _print_parameters(doc: dict[str, Any]) -> None:
    sim = doc.get("simulation")
    headers = ["parameter", "unit", "nominal", "calibrated"] + (["true"] if sim else [])
    table = []
    for name, p in doc["parameters"].items():
        row = [name, p["unit"], f"{p['nominal']:.3f}", f"{p['calibrated']:.3f}"]
        if sim:
            row.append(f"{sim['physical_parameters'][name]:.3f}")
        table.append(row)
    print_table(headers, table)


# -- the frames of an interrupted maneuver --------------------------------------------------


def check_keep_folder(folder: Path) -> None:
    """``--keep-frames`` must be a new or an empty folder (checked before anything moves)."""
    from rcmcal.errors import OutputError

    if folder.exists() and not folder.is_dir():
        raise OutputError(f"--keep-frames {folder} exists and is not a folder")
    if folder.is_dir() and any(folder.iterdir()):
        raise OutputError(f"--keep-frames {folder} is not empty; give a new or empty folder")


def _keep_folder(keep_frames: str | None, output: str | None) -> Path | None:
    """``--keep-frames``, else a free ``OUTPUT.interrupted-frames`` (``-2``, ``-3`` ... when an
    earlier interrupt left one), else None (no ``-o``: nothing is kept)."""
    if keep_frames:
        return Path(keep_frames)
    if not output:
        return None
    base = Path(f"{output}{INTERRUPTED_SUFFIX}")
    candidate, number = base, 1
    while candidate.exists() and not (candidate.is_dir() and not any(candidate.iterdir())):
        number += 1
        candidate = base.with_name(f"{base.name}-{number}")
    return candidate


def keep_interrupted_frames(
    rig: RigMeasurement, setup: RobotSetup, keep_frames: str | None, output: str | None
) -> None:
    """Write the frames an interrupt cut short into a folder ``rcmcal evaluate`` reads (all or
    nothing), and say so in one line on stderr. A second interrupt abandons the writing."""
    from rcmcal.drivers.record import write_frames

    held = rig.interrupted
    if held is None:
        return
    what = f"{len(held.frames)} frames of plane {held.plane} (maneuver {held.number}"
    what += ", complete)" if held.complete else f", {len(held.maneuver.q)} samples commanded)"
    target = _keep_folder(keep_frames, output)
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
        "needle_length_mm": rig.needle_length_mm,
        "rcm_distance_mm": held.maneuver.rcm_distance_m * 1e3,
    }
    try:
        write_frames(held.frames, target, document)
    except RcmcalError as exc:
        print(f"rcmcal: the {what} could not be kept: {exc}", file=sys.stderr)
        return
    print(
        f"rcmcal: kept the {what} in {target}; measure them with `rcmcal evaluate {target} "
        f"{_scale_flag(camera)} --needle-length-mm {rig.needle_length_mm:g}`",
        file=sys.stderr,
    )


def _scale_flag(camera: PlaneCamera) -> str:
    """How ``rcmcal evaluate`` scales a plane camera's frames."""
    if camera.camera_file:
        return f"--camera {camera.camera_file}"
    if camera.pixel_size_mm is not None:
        return f"--pixel-size-mm {camera.pixel_size_mm:g}"
    return "--camera CAMERA.yaml"
