"""``rcmcal segmenters``, ``rcmcal evaluate``, ``rcmcal camera-calibrate`` ."""

from __future__ import annotations

import argparse
import sys

from rcmcal.cli.commands.argtypes import positive
from rcmcal.cli.commands.common import DEFAULT_SEGMENTER, print_table
from rcmcal.io import check_outputs, print_json
from rcmcal.vision.needle_depth import NEEDLE_DIAMETER_MM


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
        "pivot maneuver from its frames (every image file of DIR, in file-name order).",
    )
    ev.add_argument("dir", metavar="DIR", help="folder of frames (png, jpg, tif, bmp, ...)")
    scale = ev.add_mutually_exclusive_group(required=True)
    scale.add_argument(
        "--pixel-size-mm", type=positive, help="millimetres per pixel at the needle's plane"
    )
    scale.add_argument(
        "--camera",
        metavar="CAMERA.yaml",
        help="camera file (OpenCV FileStorage or ROS camera_info YAML, e.g. from `rcmcal "
        "camera-calibrate`): undistorts, then measures in the plane through its plane pose",
    )
    ev.add_argument(
        "--needle-length-mm", type=positive, required=True, help="shoulder-to-tip needle length"
    )
    ev.add_argument(
        "--needle-diameter-mm",
        type=positive,
        default=NEEDLE_DIAMETER_MM,
        help=f"needle outer diameter, for the depth check (default {NEEDLE_DIAMETER_MM}: 23G)",
    )
    ev.add_argument(
        "--hub-diameter-mm",
        type=positive,
        help="diameter of the hub's front face: with --camera, the shoulder is found under the "
        "pinhole from the face's silhouette (thick-part model; off by default)",
    )
    ev.add_argument(
        "--segmenter",
        default=DEFAULT_SEGMENTER,
        help=f"segmentation backend (default {DEFAULT_SEGMENTER})",
    )
    ev.add_argument(
        "--no-track",
        dest="track",
        action="store_false",
        help="segment every full frame instead of following the needle's window (same result)",
    )
    ev.add_argument("--json", action="store_true", help="print one JSON document")
    ev.set_defaults(func=run_evaluate)


def _register_camera_calibrate(sub: argparse._SubParsersAction) -> None:
    cc = sub.add_parser(
        "camera-calibrate",
        help="calibrate a camera from checkerboard images (Zhang)",
        description="Zhang calibration from checkerboard images. The camera file (OpenCV "
        "FileStorage YAML) holds K, the distortion and the pose of the first image's board: "
        "put that board in the needle's plane.",
    )
    cc.add_argument("images", metavar="IMAGE", nargs="+", help="board images (first: at the plane)")
    cc.add_argument(
        "--pattern", default="9x7", help="inner corners per row x per column (default 9x7)"
    )
    cc.add_argument("--square-mm", type=positive, default=1.0, help="square size (default 1.0)")
    cc.add_argument("-o", "--output", metavar="CAMERA.yaml", help="write the camera file")
    cc.add_argument("--json", action="store_true", help="print one JSON document")
    cc.set_defaults(func=run_camera_calibrate)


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
    from rcmcal.cli.progress import Progress
    from rcmcal.errors import RcmcalError
    from rcmcal.plugin.resolve import make_segmenter
    from rcmcal.vision.camera_files import load_camera_model
    from rcmcal.vision.evaluate import evaluate_folder

    camera = load_camera_model(args.camera) if args.camera else None
    segmenter = make_segmenter(args.segmenter)
    progress = Progress.of(args)
    try:
        result = evaluate_folder(
            args.dir,
            pixel_size_mm=args.pixel_size_mm,
            needle_length_mm=args.needle_length_mm,
            segmenter=segmenter,
            camera=camera,
            needle_diameter_mm=args.needle_diameter_mm,
            hub_diameter_mm=args.hub_diameter_mm,
            track=args.track,
            progress=progress.counter("measuring"),
        )
    except RcmcalError as exc:
        raise type(exc)(_cli_message(exc)) from None
    finally:
        progress.close()
    result["segmenter"] = args.segmenter
    if args.json:
        print_json(result)
        return 0
    _print_evaluation(result)
    return 0


def _print_evaluation(result: dict) -> None:
    print(f"frames            {result['frames_used']} used of {result['frames']}")
    print(
        f"RCM to tip        {result['rcm_to_tip_mm']:.3f} mm (+- {result['rcm_to_tip_std_mm']:.3f})"
    )
    print(
        f"radial deviation  {result['deviation_deg']:+.3f} deg "
        f"(+- {result['deviation_std_deg']:.3f})"
    )
    print(f"RCM in the image  ({result['rcm_px'][0]:.1f}, {result['rcm_px'][1]:.1f}) px")
    print(
        f"measured through  {'the camera model' if result['scale'] == 'camera' else 'the pixel size'}"
    )
    for text in result["warnings"]:
        print(f"warning: {text}", file=sys.stderr)


def run_camera_calibrate(args: argparse.Namespace) -> int:
    from rcmcal.errors import RcmcalError
    from rcmcal.vision.calibrate_camera import (
        calibrate_camera,
        calibration_yaml_extra,
        parse_pattern,
    )
    from rcmcal.vision.camera_files import save_camera_model

    if args.output:
        check_outputs([args.output], args.images)
    try:
        pattern = parse_pattern(args.pattern)
        cal = calibrate_camera(args.images, pattern=pattern, square_mm=args.square_mm)
    except RcmcalError as exc:
        raise type(exc)(_cli_message(exc)) from None
    doc = cal.to_json()
    if args.output:
        extra = calibration_yaml_extra(cal, pattern, args.square_mm)
        save_camera_model(args.output, cal.model, extra)
        doc["output"] = args.output
    if args.json:
        print_json(doc)
        return 0
    print(f"images used   {cal.images_used} of {cal.images_total}")
    print(f"RMS error     {cal.rms_px:.3f} px")
    print(f"pixel size    {cal.pixel_size_mm:.5f} mm at the first image's board")
    K = cal.camera.K
    print(f"focal length  {K[0, 0]:.1f}, {K[1, 1]:.1f} px; centre {K[0, 2]:.1f}, {K[1, 2]:.1f}")
    print("distortion    " + ", ".join(f"{v:.4g}" for v in cal.camera.dist))
    for text in cal.rejected:
        print(f"warning: skipped {text}", file=sys.stderr)
    if args.output:
        print(f"wrote {args.output}")
    return 0
