"""``rcmcal pivot`` (pivot calibration of a tracked tool's tip) and the tracker half of
``rcmcal evaluate`` (``--poses POSES --tool tool.yaml``: one maneuver measured by a tracker).

``pivot -o tool.yaml`` writes the tool definition: the tip, the needle axis (from a second
pivot ``--axis-from`` about a point further back on the needle, or given ``--axis``) and the
needle length. Units: mm, degrees.
"""

from __future__ import annotations

import argparse
import sys
from typing import TYPE_CHECKING, Any

from rcmcal.cli.commands.argtypes import length_mm, positive, seed
from rcmcal.cli.commands.history_args import add_history_arguments, history_location
from rcmcal.cli.output import print_json
from rcmcal.files import check_outputs

if TYPE_CHECKING:
    from rcmcal.tracking.pivot import PivotResult

#: Shortest distance (mm) between the tip and the ``--axis-from`` point that defines an axis.
MIN_AXIS_BASE_MM = 5.0


def register(sub: argparse._SubParsersAction) -> None:
    sub.add_parser(
        "pivot",
        help="pivot calibration of a tracked tool's tip (least squares or RANSAC)",
        description="Find the tip in the marker frame and the pivot in the tracker frame from "
        "poses of a tool pivoted about its tip in a divot. POSES: folders of 4x4 matrix files, "
        "matrix files, NDI Track CSV exports or PLUS .mha sequence files.",
        configure=_pivot_arguments,
    )


def _pivot_arguments(pv: argparse.ArgumentParser) -> None:
    from rcmcal.tracking.pivot import DEFAULT_THRESHOLD_MM, METHODS
    from rcmcal.tracking.pivot_segments import SEGMENT_RADIUS_MM

    pv.add_argument("poses", metavar="POSES", nargs="+", help="pose files or folders")
    pv.add_argument("--method", choices=METHODS, default="lsq", help="lsq (default) or ransac")
    pv.add_argument(
        "--threshold-mm",
        type=positive,
        default=DEFAULT_THRESHOLD_MM,
        help=f"ransac: inlier distance from the pivot ({DEFAULT_THRESHOLD_MM:g} mm)",
    )
    pv.add_argument("--seed", type=seed, default=0, help="ransac: random seed (0)")
    pv.add_argument("--tool-name", help="the PLUS tool (<Tool>ToTrackerTransform) when several")
    pv.add_argument(
        "--reference-tool",
        metavar="NAME",
        help="PLUS: pivot in this tool's frame (<Tool>ToNAMETransform, or NAME's and the "
        "tool's ToTrackerTransform frame by frame), as PLUS does",
    )
    pv.add_argument(
        "--segments",
        action="store_true",
        help="a recording of several pivots: split it, and fit and report each pivot",
    )
    pv.add_argument(
        "--segment-radius-mm",
        type=positive,
        default=SEGMENT_RADIUS_MM,
        help=f"the radius a pivot's tip stays within ({SEGMENT_RADIUS_MM:g} mm)",
    )
    axis = pv.add_mutually_exclusive_group()
    axis.add_argument(
        "--axis-from",
        metavar="POSES",
        nargs="+",
        help="-o: poses of a second pivot about a point further back on the needle axis",
    )
    axis.add_argument("--axis", help="-o: the needle axis (hub -> tip) in the marker frame")
    pv.add_argument("--needle-length-mm", type=length_mm, help="-o: shoulder-to-tip length")
    pv.add_argument("-o", "--output", metavar="TOOL.yaml", help="write the tool definition")
    pv.add_argument("--json", action="store_true", help="print one JSON document")
    add_history_arguments(pv, ("instrument_id", "tracker_serial"))
    pv.set_defaults(func=run_pivot)


def run_pivot(args: argparse.Namespace) -> int:
    from rcmcal.history.provenance import utc_now
    from rcmcal.tracking.pivot import pivot_calibration
    from rcmcal.tracking.pose_files import read_poses

    if args.segments:
        if args.output:
            raise _usage("--segments reports each pivot; -o writes one tool: give one pivot")
        return _run_segments(args)
    started, history = utc_now(), history_location(args)
    if args.output:
        check_outputs([args.output], args.poses)
        if args.needle_length_mm is None or not (args.axis or args.axis_from):
            raise _usage("-o needs --needle-length-mm and the axis (--axis-from or --axis)")
    poses = read_poses(args.poses, args.tool_name, args.reference_tool)
    result = pivot_calibration(
        poses, args.method, args.threshold_mm, args.seed, args.segment_radius_mm
    )
    document = {**result.to_json(), "reference_tool": args.reference_tool}
    if args.output:
        document["output"] = args.output
        document["tool"], axis = _write_tool(args, result)
        if axis is not None:  # the axis from a second pivot: its direction's uncertainty
            document["uncertainty"] = _with_axis(document["uncertainty"], axis)
    _warn(document["warnings"])
    document["history"] = _record(args, document, history, started)
    if args.json:
        print_json(document)
    else:
        _print_pivot(document)
    return 0


def _record(args: argparse.Namespace, document: dict, history: Any, utc: str) -> Any:
    """Provenance into ``document``; the run into the history (``{store, run_id}`` or None)."""
    from rcmcal.cli.commands.history_args import offline_provenance, record_run
    from rcmcal.history.provenance import device
    from rcmcal.history.record import RunRecord

    tracker = device("tracker", "pose files", "pose files", args.tracker_serial)
    seeds = {"seed": args.seed} if args.method == "ransac" else {}
    inputs = list(args.poses) + list(args.axis_from or [])
    document["provenance"] = offline_provenance(args, inputs, [tracker], seeds, utc)
    keys = ("tip_in_marker_mm", "tip_std_mm", "pivot_in_tracker_mm", "pivot_std_mm", "rms_mm")
    tool = {k: document[k] for k in (*keys, "poses_used") if k in document}
    record = RunRecord(
        "pivot", document["provenance"], instrument_id=args.instrument_id, results={"tool": tool}
    )
    return record_run(history, record)


def _run_segments(args: argparse.Namespace) -> int:
    """``pivot --segments``: ``{segments: [...]}``, one pivot calibration each."""
    from rcmcal.tracking.pivot import segment_calibration
    from rcmcal.tracking.pose_files import read_poses

    poses = read_poses(args.poses, args.tool_name, args.reference_tool)
    results, split = segment_calibration(
        poses, args.method, args.threshold_mm, args.seed, args.segment_radius_mm
    )
    segments = []
    for number, result in enumerate(results):
        index = result.indices
        segments.append(
            {
                "segment": number,
                "first_pose": int(index[0]),
                "last_pose": int(index[-1]),
                "first_label": result.labels[0],
                "last_label": result.labels[len(index) - 1],
                **result.to_json(),
            }
        )
    assigned = sum(len(s) for s in split.segments)
    document = {
        "segments": segments,
        "poses": len(poses),
        "poses_in_segments": assigned,
        "still_poses": split.still,
        "segment_radius_mm": args.segment_radius_mm,
        "method": args.method,
        "reference_tool": args.reference_tool,
    }
    for number, segment in enumerate(segments):
        _warn(f"segment {number}: {text}" for text in segment["warnings"])
    if args.json:
        from rcmcal.cli.commands.history_args import offline_provenance
        from rcmcal.history.provenance import device

        tracker = device("tracker", "pose files", "pose files", args.tracker_serial)
        seeds = {"seed": args.seed} if args.method == "ransac" else {}
        document["provenance"] = offline_provenance(args, list(args.poses), [tracker], seeds)
        print_json(document)
        return 0
    print(
        f"{len(segments)} pivots in {len(poses)} poses ({assigned} in pivots, "
        f"{split.still} held still; tip within {args.segment_radius_mm:g} mm)"
    )
    for segment in segments:
        tip = ", ".join(f"{v:.3f}" for v in segment["tip_in_marker_mm"])
        pivot = ", ".join(f"{v:.2f}" for v in segment["pivot_in_tracker_mm"])
        print(
            f"pivot {segment['segment']}  poses {segment['first_pose']}-{segment['last_pose']}"
            f" ({segment['poses_used']} used)  tip ({tip}) mm "
            f"+- {segment['uncertainty']['U_mm']:.3f} (U, k = 2)  pivot ({pivot}) mm  "
            f"RMS {segment['rms_mm']:.3f} mm"
        )
    return 0


def _warn(texts) -> None:  # noqa: ANN001 - an iterable of str
    for text in texts:
        print(f"rcmcal: warning: {text}", file=sys.stderr)


def _usage(message: str) -> Exception:
    from rcmcal.errors import RcmcalError

    return RcmcalError(f"pivot: {message}")


def _with_axis(budget: dict[str, Any], axis: Any) -> dict[str, Any]:
    from rcmcal.uncertainty.budget import Budget

    return Budget.from_dict(budget).with_component(axis).as_dict()


def _write_tool(args: argparse.Namespace, result: PivotResult) -> tuple[dict[str, Any], Any]:
    """Write the tool file; its definition, and the axis's uncertainty component (degrees:
    both tips' sigmas across the base between them; None for a given ``--axis``)."""
    import math

    import numpy as np

    from rcmcal.geometry.plane import parse_axis
    from rcmcal.tracking.pivot import pivot_calibration, tip_budget
    from rcmcal.tracking.pose_files import read_poses
    from rcmcal.tracking.tool import ToolDefinition, save_tool
    from rcmcal.uncertainty.budget import Component

    tip = result.tip_in_marker_mm
    if args.axis_from:
        back = read_poses(args.axis_from, args.tool_name, args.reference_tool)
        other = pivot_calibration(
            back, args.method, args.threshold_mm, args.seed, args.segment_radius_mm
        )
        base = tip - other.tip_in_marker_mm
        if np.linalg.norm(base) < MIN_AXIS_BASE_MM:
            raise _usage(
                f"--axis-from: its pivot lies {np.linalg.norm(base):.2f} mm from the tip "
                f"(at least {MIN_AXIS_BASE_MM:g} mm needed for an axis)"
            )
        axis = base
        spread = math.hypot(tip_budget(result).u_mm, tip_budget(other).u_mm)
        length = float(np.linalg.norm(base))
        component = Component(
            "axis",
            0.0,
            math.degrees(math.atan2(spread, length)),
            f"both pivots' tips over the {length:.1f} mm between them",
        )
    else:
        axis = np.array(parse_axis(args.axis, "axis"))
        component = None
    tool = ToolDefinition(tip, axis, args.needle_length_mm, "tool")
    budget = tip_budget(result)
    provenance = {
        "rms_mm": float(result.rms_mm),
        "poses_used": int(result.used.sum()),
        "tip_std_mm": [float(v) for v in result.tip_std_mm],
        "tip_u_mm": budget.u_mm,
        "tip_U_mm": budget.U_mm,
    }
    save_tool(args.output, tool, provenance)
    return tool.to_dict(), component


def _print_pivot(doc: dict[str, Any]) -> None:
    def triple(values: list[float]) -> str:
        return ", ".join(f"{v:.3f}" for v in values)

    frame = doc.get("reference_tool") or "tracker"
    print(f"poses              {doc['poses_used']} used of {doc['poses']} ({doc['method']})")
    print(
        f"tip in marker      ({triple(doc['tip_in_marker_mm'])}) mm "
        f"+- ({triple(doc['tip_std_mm'])})"
    )
    print(
        f"pivot in {frame:<10}({triple(doc['pivot_in_tracker_mm'])}) mm "
        f"+- ({triple(doc['pivot_std_mm'])})"
    )
    u = doc["uncertainty"]
    print(
        f"tip uncertainty    u = {u['u_mm']:.3f} mm, +- {u['U_mm']:.3f} mm (U, k = {u['k']:g})"
        + (f"; axis +- {u['U_deg']:.3f} deg" if u["u_deg"] else "")
    )
    print(f"RMS residual       {doc['rms_mm']:.3f} mm")
    print(f"rotation spread    {doc['rotation_spread_deg']:.1f} deg")
    if doc["outliers"]:
        print(
            f"outliers           {len(doc['outliers'])} beyond {doc['threshold_mm']:g} mm "
            "(--json lists them)"
        )
    if doc.get("output"):
        print(f"wrote {doc['output']}")


# -- rcmcal evaluate --poses ------------------------------------------------------------------


def add_pose_arguments(ev: argparse.ArgumentParser) -> None:
    """``evaluate``'s tracker flags: ``--poses``, ``--tool``, ``--plane``, ``--tool-name``."""
    group = ev.add_argument_group("a tracker instead of frames")
    group.add_argument("--poses", metavar="POSES", nargs="+", help="the maneuver's pose files")
    group.add_argument("--tool", metavar="TOOL.yaml", help="the tool definition (rcmcal pivot -o)")
    group.add_argument("--plane", default="", help="the plane's name, for the report")
    group.add_argument("--tool-name", help="the PLUS tool (<Tool>ToTrackerTransform) when several")


def run_pose_evaluate(args: argparse.Namespace) -> int:
    """``rcmcal evaluate --poses POSES --tool tool.yaml``."""
    from rcmcal.tracking.pose_files import read_poses
    from rcmcal.tracking.sweep import evaluate_poses
    from rcmcal.tracking.tool import load_tool, tip_sigma_along_mm

    if not args.tool:
        raise _evaluate_usage("--poses needs --tool TOOL.yaml (from `rcmcal pivot -o`)")
    if args.dir or args.pixel_size_mm or args.camera:
        raise _evaluate_usage(
            "--poses measures poses: give no frame folder, --pixel-size-mm or --camera"
        )
    tool = load_tool(args.tool)
    result = evaluate_poses(
        read_poses(args.poses, args.tool_name),
        tool,
        args.plane,
        tip_std_along_mm=tip_sigma_along_mm(args.tool, tool),
    )
    from rcmcal.cli.commands.history_args import offline_provenance

    result["provenance"] = offline_provenance(args, list(args.poses), [], tool=args.tool)
    if args.json:
        print_json(result)
        return 0
    print(f"poses             {result['frames_used']} used of {result['frames']}")
    print(
        f"RCM to tip        {result['rcm_to_tip_mm']:.3f} mm (+- {result['rcm_to_tip_std_mm']:.3f})"
    )
    print(
        f"radial deviation  {result['deviation_deg']:+.3f} deg "
        f"(+- {result['deviation_std_deg']:.3f})"
    )
    point = ", ".join(f"{v:.2f}" for v in result["rcm_point_mm"])
    print(f"RCM in tracker    ({point}) mm, scatter {result['rcm_scatter_mm']:.3f} mm")
    print(
        f"out of plane      {result['out_of_plane_deviation_deg']:+.3f} deg, "
        f"{result['out_of_plane_range_mm']:.3f} mm"
    )
    for text in result["warnings"]:
        print(f"rcmcal: warning: {text}", file=sys.stderr)
    return 0


def _evaluate_usage(message: str) -> Exception:
    from rcmcal.errors import RcmcalError

    return RcmcalError(f"evaluate: {message}")
