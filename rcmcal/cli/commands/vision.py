"""``rcmcal segmenters``, ``rcmcal evaluate``, ``rcmcal camera-calibrate`` ."""

from __future__ import annotations

import argparse
import sys
from typing import TYPE_CHECKING, Any

from rcmcal.cli.commands.argtypes import (
    between,
    count,
    length_mm,
    plugin_name,
    positive,
    recording_s,
    workers,
)
from rcmcal.cli.commands.budget_text import print_budget
from rcmcal.cli.commands.common import DEFAULT_SEGMENTER, print_table
from rcmcal.cli.commands.history_args import add_history_arguments, history_location
from rcmcal.cli.commands.pivot import add_pose_arguments, run_pose_evaluate
from rcmcal.cli.output import print_json
from rcmcal.files import check_outputs
from rcmcal.uncertainty.budget import DEFAULT_PIXEL_SIZE_REL_STD
from rcmcal.vision.needle_depth import NEEDLE_DIAMETER_MM

if TYPE_CHECKING:
    from rcmcal.vision.boards import BoardSpec


def register(sub: argparse._SubParsersAction) -> None:
    seg = sub.add_parser("segmenters", help="list the segmentation backends")
    seg.add_argument("--json", action="store_true", help="print one JSON document")
    seg.set_defaults(func=run_segmenters)
    _register_evaluate(sub)
    _register_camera_calibrate(sub)


def _register_evaluate(sub: argparse._SubParsersAction) -> None:
    ev = sub.add_parser(
        "evaluate",
        help="measure the RCM of one recorded pivot maneuver from its camera frames",
        description="Measure the RCM distance from the tip and the radial deviation of one "
        "pivot maneuver from its frames (every image file of DIR, in file-name order, or the "
        "image topic of a ROS 1 or ROS 2 bag, docs/ros.md: each maneuver the bag holds, or "
        "--maneuver K).",
    )
    ev.add_argument(
        "dir",
        metavar="DIR|BAG",
        nargs="?",
        help="folder of frames (png, jpg, tif, bmp, ...), or a bag (.bag, .mcap, ROS 2 folder)",
    )
    scale = ev.add_mutually_exclusive_group()
    scale.add_argument(
        "--pixel-size-mm", type=positive, help="millimetres per pixel at the needle's plane"
    )
    scale.add_argument(
        "--camera",
        metavar="CAMERA.yaml",
        help="camera file (OpenCV FileStorage or ROS camera_info YAML, e.g. from `rcmcal "
        "camera-calibrate`): undistorts, then measures in the plane through its plane pose",
    )
    ev.add_argument("--needle-length-mm", type=length_mm, help="shoulder-to-tip needle length")
    ev.add_argument(
        "--needle-diameter-mm",
        type=length_mm,
        default=NEEDLE_DIAMETER_MM,
        help=f"needle outer diameter, for the depth check (default {NEEDLE_DIAMETER_MM}: 23G)",
    )
    ev.add_argument(
        "--pixel-size-std-pct",
        type=between(0.0, 50.0, "%"),
        default=100 * DEFAULT_PIXEL_SIZE_REL_STD,
        help="one sigma of --pixel-size-mm, in percent, for the uncertainty budget "
        f"(default {100 * DEFAULT_PIXEL_SIZE_REL_STD:g})",
    )
    ev.add_argument(
        "--hub-diameter-mm",
        type=length_mm,
        help="diameter of the hub's front face: with --camera, the shoulder is found under the "
        "pinhole from the face's silhouette (thick-part model; off by default)",
    )
    ev.add_argument(
        "--segmenter",
        type=plugin_name,
        default=DEFAULT_SEGMENTER,
        help=f"segmentation backend (default {DEFAULT_SEGMENTER})",
    )
    ev.add_argument(
        "--no-follow",
        "--no-track",  # the older name, kept for the scripts that use it
        dest="follow",
        action="store_false",
        help="segment every full frame instead of following the needle's window (same result)",
    )
    ev.add_argument(
        "--workers",
        type=workers,
        help="processes decoding and measuring the frames (default: one per available core); "
        "the same result as 1",
    )
    _bag_arguments(ev)
    _side_arguments(ev)
    ev.add_argument("--json", action="store_true", help="print one JSON document")
    add_pose_arguments(ev)
    ev.set_defaults(func=run_evaluate)


def _bag_arguments(ev: argparse.ArgumentParser) -> None:
    bag = ev.add_argument_group("a bag instead of a folder (the ros extra)")
    bag.add_argument("--image-topic", help="sensor_msgs/Image or CompressedImage topic")
    bag.add_argument("--camera-info-topic", help="CameraInfo topic: K and the distortion")
    bag.add_argument("--start-s", type=recording_s, help="from this many s after the first message")
    bag.add_argument("--end-s", type=recording_s, help="until this many s after the first message")
    bag.add_argument(
        "--maneuver",
        type=count,
        metavar="K",
        help="measure the bag's K-th maneuver only (default: each; docs/ros.md)",
    )


def _side_arguments(ev: argparse.ArgumentParser) -> None:
    side = ev.add_argument_group(
        "the needle's depth through the other camera (docs/vision.md; both camera files in "
        "one rig frame)"
    )
    side.add_argument("--side", metavar="DIR_B|BAG", help="the other camera's frames")
    side.add_argument("--side-camera", metavar="CAMERA_B.yaml", help="the other camera's file")
    side.add_argument("--side-topic", help="with a bag: the other camera's image topic")


def _register_camera_calibrate(sub: argparse._SubParsersAction) -> None:
    cc = sub.add_parser(
        "camera-calibrate",
        help="calibrate a camera from checkerboard images (Zhang)",
        description="Zhang calibration from checkerboard images. The camera file (OpenCV "
        "FileStorage YAML) holds K, the distortion, the lens model and the pose of the plane "
        "image's board (--plane-image, default the first): put that board in the needle's plane.",
    )
    cc.add_argument("images", metavar="IMAGE", nargs="+", help="board images (any order)")
    cc.add_argument(
        "--pattern", help="chessboard: inner corners per row x per column (default 9x7)"
    )
    cc.add_argument(
        "--square-mm",
        type=between(0.1, 1000.0, "mm"),  # rcmcal.vision.boards' MIN_SQUARE_MM, MAX_SQUARE_MM
        help="chessboard: square size (default 1.0)",
    )
    cc.add_argument(
        "--board",
        help="the board: chessboard:COLSxROWS:SQUARE_MM (inner corners, like --pattern) or "
        "charuco:COLSxROWS:SQUARE_MM:MARKER_MM:DICT (squares, e.g. "
        "charuco:5x7:40:20:DICT_6X6_250; partial views are used)",
    )
    _lens_arguments(cc)
    cc.add_argument("-o", "--output", metavar="CAMERA.yaml", help="write the camera file")
    cc.add_argument(
        "--stereo",
        metavar="IMAGE_B",
        nargs="+",
        help="the shared rig frame (docs/vision.md): IMAGEs are camera A's views of one board, "
        "these camera B's views of it taken at the same instants (paired by order); needs "
        "--cameras, writes -o and --side-output with rig_rvec / rig_tvec",
    )
    cc.add_argument(
        "--cameras",
        metavar=("CAMERA_A.yaml", "CAMERA_B.yaml"),
        nargs=2,
        help="with --stereo: each camera's own calibration (intrinsics, plane pose)",
    )
    cc.add_argument("--side-output", metavar="CAMERA_B.yaml", help="with --stereo: camera B's file")
    cc.add_argument("--json", action="store_true", help="print one JSON document")
    add_history_arguments(cc, ("camera_serial",))
    cc.set_defaults(func=run_camera_calibrate)


def _lens_arguments(cc: argparse.ArgumentParser) -> None:
    from rcmcal.vision.lens import MODEL_NAMES

    cc.add_argument(
        "--model",
        choices=MODEL_NAMES,
        help="force the lens model (default: the simplest valid one the held-out views "
        "support; docs/vision.md, Lens models)",
    )
    cc.add_argument(
        "--plane-image",
        metavar="IMAGE",
        help="the image whose board sets the plane pose (default: the first image given)",
    )
    cc.add_argument(
        "--fix-aspect-ratio",
        action="store_true",
        help="fit one focal length (fx = fy), as OpenCV's CALIB_FIX_ASPECT_RATIO",
    )
    cc.add_argument(
        "--subpix-window",
        type=count,
        metavar="N",
        help="corner refinement window N x N px, odd (OpenCV's calibration sample: 23, its "
        "cornerSubPix half-size 11; default: sized from the corner spacing)",
    )


def segmenter_rows() -> list[dict]:
    from rcmcal.plugin.manager import default_registry

    registry = default_registry()
    rows = []
    for name in sorted(registry.segmenters):
        spec = registry.segmenters[name]
        rows.append(
            {
                "name": name,
                "plugin": registry.origin[("segmenter", name)],
                "description": spec.description,
                "available": bool(spec.available),
            }
        )
    return rows


def run_segmenters(args: argparse.Namespace) -> int:
    rows = segmenter_rows()
    if args.json:
        print_json(rows)
    else:
        print_table(
            ["name", "available", "plugin", "description"],
            [
                [r["name"], "yes" if r["available"] else "no", r["plugin"], r["description"]]
                for r in rows
            ],
        )
        missing = [r["name"] for r in rows if not r["available"]]
        if missing:
            from rcmcal.plugin.manager import default_registry

            for name in missing:
                hint = default_registry().segmenters[name].install_hint
                if hint:
                    print(f"\n{name}: {hint}")
    return 0


#: Library argument names -> the flags that set them, for messages that reach users.
_FLAG_OF = {
    "pixel_size_mm": "--pixel-size-mm",
    "needle_length_mm": "--needle-length-mm",
    "square_mm": "--square-mm",
    "needle_diameter_mm": "--needle-diameter-mm",
    "hub_diameter_mm": "--hub-diameter-mm",
}


def _cli_message(exc: Exception) -> str:
    text = str(exc)
    for name, flag in _FLAG_OF.items():
        text = text.replace(name, flag)
    return text


def run_evaluate(args: argparse.Namespace) -> int:
    from rcmcal.cli.preflight import check_frame_size
    from rcmcal.cli.progress import Progress
    from rcmcal.errors import RcmcalError
    from rcmcal.history.provenance import utc_now
    from rcmcal.plugin.resolve import make_segmenter
    from rcmcal.ros.bags import is_bag
    from rcmcal.vision.camera_files import load_camera_model, weak_camera_warning
    from rcmcal.vision.evaluate import evaluate_folder

    started = utc_now()
    if args.poses:
        return run_pose_evaluate(args)
    _check_frame_arguments(args)
    if args.side or args.side_camera or args.side_topic:
        from rcmcal.cli.commands.side import run_side_evaluate

        return run_side_evaluate(
            args, _cli_message, _print_evaluation, lambda: _evaluate_provenance(args, started)
        )
    camera = load_camera_model(args.camera) if args.camera else None
    if not is_bag(args.dir):
        check_frame_size(args.dir, camera, args.camera)  # before any frame is decoded
    segmenter = make_segmenter(args.segmenter)
    settings = {
        "pixel_size_mm": args.pixel_size_mm,
        "needle_length_mm": args.needle_length_mm,
        "segmenter": segmenter,
        "camera": camera,
        "needle_diameter_mm": args.needle_diameter_mm,
        "hub_diameter_mm": args.hub_diameter_mm,
        "follow": args.follow,
    }
    bag = {"camera_info_topic": args.camera_info_topic, "start_s": args.start_s}
    bag.update(end_s=args.end_s, maneuver=args.maneuver)
    progress = Progress.of(args)
    hand_given = args.pixel_size_mm is not None
    rel_std = args.pixel_size_std_pct / 100 if hand_given else None
    try:
        if is_bag(args.dir):
            from rcmcal.ros.bag_evaluate import evaluate_bag

            result = evaluate_bag(
                args.dir, args.image_topic, **settings, **bag, pixel_size_rel_std=rel_std
            )
        elif args.image_topic or any(v is not None for v in bag.values()):
            raise RcmcalError(f"{args.dir} is not a bag: --image-topic and the like need one")
        else:
            result = evaluate_folder(
                args.dir,
                workers=args.workers,
                pixel_size_rel_std=rel_std,
                on_frame=progress.counter("measuring"),
                **settings,
            )
    except RcmcalError as exc:
        raise type(exc)(_cli_message(exc)) from None
    finally:
        progress.close()
    result["segmenter"] = args.segmenter
    weak = None if camera is None else weak_camera_warning(camera)
    if weak and "warnings" in result:
        result["warnings"].append(weak)
    result["provenance"] = _evaluate_provenance(args, started)
    if args.json:
        print_json(result)
        return 0
    _print_evaluation(result)
    return 0


def _evaluate_provenance(args: argparse.Namespace, utc: str) -> dict[str, Any]:
    """The recording's checksum and camera file; ``simulation`` for ``rcmcal simulate``'s
    frames (their ``truth.json``)."""
    from pathlib import Path

    from rcmcal.cli.commands.history_args import offline_provenance

    simulated = (Path(args.dir) / "truth.json").is_file()
    mode = "simulation" if simulated else "hardware"
    cameras = {"camera": args.camera} if args.camera else {}
    return offline_provenance(args, [args.dir], [], None, utc, mode, cameras=cameras)


def _check_frame_arguments(args: argparse.Namespace) -> None:
    """Frames need a folder, a scale and the needle length (--poses needs none of them)."""
    from rcmcal.errors import RcmcalError

    if args.dir is None:
        raise RcmcalError("evaluate: give the frames' folder DIR (or --poses POSES --tool TOOL)")
    if args.pixel_size_mm is None and args.camera is None:
        raise RcmcalError("evaluate: one of --pixel-size-mm or --camera is required")
    if args.needle_length_mm is None:
        raise RcmcalError("evaluate: --needle-length-mm is required")


def _print_evaluation(result: dict) -> None:
    if "maneuvers" in result:
        for one in result["maneuvers"]:
            print(
                f"maneuver {one['maneuver']}  [{one['start_s']:.3f}, {one['end_s']:.3f}) s  "
                f"{one['rcm_to_tip_mm']:.3f} mm (+- {one['rcm_to_tip_std_mm']:.3f}), "
                f"{one['deviation_deg']:+.3f} deg (+- {one['deviation_std_deg']:.3f}), "
                f"{one['frames_used']} of {one['frames']} frames"
            )
        for text in result["warnings"]:
            print(f"warning: {text}", file=sys.stderr)
        return
    print(f"frames            {result['frames_used']} used of {result['frames']}")
    budget = result.get("uncertainty")
    u_mm = budget["U_mm"] if budget else 2 * result["rcm_to_tip_std_mm"]
    u_deg = budget["U_deg"] if budget else 2 * result["deviation_std_deg"]
    k = f"U, k = {budget['k']:g}" if budget else "2 sigma"
    print(f"RCM to tip        {result['rcm_to_tip_mm']:.3f} mm +- {u_mm:.3f} ({k})")
    print(f"radial deviation  {result['deviation_deg']:+.3f} deg +- {u_deg:.3f} ({k})")
    if budget:
        print_budget(budget)
    print(f"RCM in the image  ({result['rcm_px'][0]:.1f}, {result['rcm_px'][1]:.1f}) px")
    print(
        f"measured through  {'the camera model' if result['scale'] == 'camera' else 'the pixel size'}"
    )
    for text in result["warnings"] + list((budget or {}).get("weak", ())):
        print(f"warning: {text}", file=sys.stderr)


def _board(args: argparse.Namespace) -> BoardSpec:
    """The board of ``--board``, else the chessboard of ``--pattern`` and ``--square-mm``."""
    from rcmcal.vision.boards import BoardError, BoardSpec, parse_board
    from rcmcal.vision.calibrate_camera import parse_pattern

    if args.board is not None:
        if args.pattern is not None or args.square_mm is not None:
            raise BoardError("give --board, or --pattern and --square-mm, not both")
        return parse_board(args.board)
    cols, rows = parse_pattern(args.pattern or "9x7")
    return BoardSpec("chessboard", cols, rows, args.square_mm or 1.0)


def _lens_options(args: argparse.Namespace):  # noqa: ANN202 - LensOptions, imported late
    from rcmcal.vision.calibrate_camera import CalibrationError, LensOptions

    window = args.subpix_window
    if window is not None and (window % 2 == 0 or window < 3):
        raise CalibrationError(f"--subpix-window {window}: an odd number of pixels, 3 or more")
    half = None if window is None else (window - 1) // 2
    return LensOptions(args.model, args.fix_aspect_ratio, half)


def _record_camera(args: argparse.Namespace, doc: dict, history: Any, utc: str) -> Any:
    """Provenance into ``doc``; the run into the history (``{store, run_id}`` or None)."""
    from rcmcal.cli.commands.history_args import offline_provenance, record_run
    from rcmcal.history.provenance import device
    from rcmcal.history.record import RunRecord

    camera = device("camera", "image files", "image files", args.camera_serial)
    doc["provenance"] = offline_provenance(args, list(args.images), [camera], None, utc)
    keys = ("rms_px", "pixel_size_mm", "images_used", "intrinsics_std", "distortion_model")
    K = doc["camera_matrix"]
    result = {k: doc[k] for k in keys if k in doc}
    result.update(fx_px=K[0][0], fy_px=K[1][1], cx_px=K[0][2], cy_px=K[1][2])
    record = RunRecord("camera-calibrate", doc["provenance"], results={"camera": result})
    return record_run(history, record)


def run_camera_calibrate(args: argparse.Namespace) -> int:
    from rcmcal.errors import RcmcalError
    from rcmcal.history.provenance import utc_now
    from rcmcal.vision.calibrate_camera import calibrate_camera, calibration_yaml_extra
    from rcmcal.vision.camera_files import save_camera_model

    if args.stereo or args.cameras or args.side_output:
        from rcmcal.cli.commands.stereo import run_stereo

        return run_stereo(args, _board, _cli_message)
    started, history = utc_now(), history_location(args)
    if args.output:
        from rcmcal.cli.preflight import check_writable

        check_outputs([args.output], args.images)
        check_writable([("-o", args.output)])  # before the images are searched
    try:
        board = _board(args)
        cal = calibrate_camera(
            args.images, board=board, lens=_lens_options(args), plane_image=args.plane_image
        )
    except RcmcalError as exc:
        raise type(exc)(_cli_message(exc)) from None
    doc = cal.to_json()
    if args.output:
        extra = calibration_yaml_extra(cal, board)
        save_camera_model(args.output, cal.model, extra)
        doc["output"] = args.output
    doc["history"] = _record_camera(args, doc, history, started)
    if args.json:
        print_json(doc)
        return 0
    print(f"images used   {cal.images_used} of {cal.images_total}")
    print(f"RMS error     {cal.rms_px:.3f} px")
    print(f"lens model    {cal.distortion_model} ({cal.lens.how}; quality {cal.quality})")
    print(f"plane image   {cal.plane_image} ({cal.plane_image_chosen_by})")
    print(f"pixel size    {cal.pixel_size_mm:.5f} mm at the plane image's board")
    K = cal.camera.K
    print(f"focal length  {K[0, 0]:.1f}, {K[1, 1]:.1f} px; centre {K[0, 2]:.1f}, {K[1, 2]:.1f}")
    print("distortion    " + ", ".join(f"{v:.4g}" for v in cal.camera.dist))
    sd = cal.intrinsics_std
    print(
        f"1 sigma       focal {sd['fx']:.2f}, {sd['fy']:.2f} px; centre {sd['cx']:.2f}, "
        f"{sd['cy']:.2f} px"
    )
    print("models        held-out RMS px (+- s.e.), centre px; * chosen, ~ plausible")
    for cand in cal.lens.candidates.values():
        mark = "*" if cand.name == cal.distortion_model else (
            "~" if cand.name in cal.lens.plausible else " ")  # fmt: skip
        doc = cand.to_json()
        score = "-" if doc["cv_rms_px"] is None else f"{doc['cv_rms_px']:.4f}"
        centre = f"{doc['cx']:.1f}, {doc['cy']:.1f}" if "cx" in doc else "-"
        why = f"  refused: {cand.refused}" if cand.refused else ""
        print(f"  {mark} {cand.name:<9} {score} (+- {cand.standard_error_px:.4f})  {centre}{why}")
    for view, rms in zip(cal.views, cal.per_view_rms_px):
        flag = "  (far above the others)" if view in cal.flagged_views else ""
        print(f"  {rms:.3f} px  {view}{flag}")
    for text in cal.rejected:
        print(f"warning: skipped {text}", file=sys.stderr)
    for text in cal.warnings:
        print(f"warning: {text}", file=sys.stderr)
    if args.output:
        print(f"wrote {args.output}")
    return 0
