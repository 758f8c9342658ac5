"""``rcmcal evaluate ... --side DIR_B|BAG --side-camera CAMERA_B.yaml [--side-topic TOPIC]``:
the plane camera measured on the plane at the needle's depth the other camera sees
(:mod:`rcmcal.vision.side_camera`, :mod:`rcmcal.ros.bag_side`)."""

from __future__ import annotations

import argparse
from collections.abc import Callable

from rcmcal.cli.output import print_json


def _check(args: argparse.Namespace, bag: bool) -> None:
    from rcmcal.errors import RcmcalError

    if args.side_camera is None:
        raise RcmcalError("evaluate: --side needs --side-camera CAMERA_B.yaml")
    if args.camera is None:
        raise RcmcalError("evaluate: --side needs --camera (a camera file with a rig pose)")
    if bag and args.side_topic is None:
        raise RcmcalError("evaluate: with a bag, give the other camera's --side-topic")
    if not bag and args.side_topic is not None:
        raise RcmcalError(f"{args.dir} is not a bag: --side-topic needs one")
    if not bag and args.side is None:
        raise RcmcalError("evaluate: --side-camera needs --side DIR_B (the other camera's frames)")


def run_side_evaluate(
    args: argparse.Namespace,
    message: Callable[[Exception], str],
    show: Callable[[dict], None],
    provenance: Callable[[], dict],
) -> int:
    """Run ``evaluate`` with the other camera; ``message`` turns errors into the CLI's words,
    ``show`` prints a result for people, ``provenance`` gives the result's provenance."""
    from rcmcal.cli.preflight import check_frame_size
    from rcmcal.cli.progress import Progress
    from rcmcal.errors import RcmcalError
    from rcmcal.plugin.resolve import make_segmenter
    from rcmcal.ros.bags import is_bag
    from rcmcal.vision.camera_files import load_camera_model, weak_camera_warning

    bag = is_bag(args.dir)
    _check(args, bag)
    camera = load_camera_model(args.camera)
    side_camera = load_camera_model(args.side_camera)
    if not bag:
        check_frame_size(args.dir, camera, args.camera)
        check_frame_size(args.side, side_camera, args.side_camera)
    settings = {
        "needle_length_mm": args.needle_length_mm,
        "segmenter": make_segmenter(args.segmenter),
        "camera": camera,
        "side_camera": side_camera,
        "needle_diameter_mm": args.needle_diameter_mm,
        "hub_diameter_mm": args.hub_diameter_mm,
        "follow": args.follow,
    }
    progress = Progress.of(args)
    try:
        if bag:
            from rcmcal.ros.bag_side import evaluate_bag_side

            result = evaluate_bag_side(
                args.dir,
                args.image_topic,
                args.side_topic,
                side_path=args.side,
                start_s=args.start_s,
                end_s=args.end_s,
                **settings,
            )
        else:
            from rcmcal.vision.side_camera import evaluate_folders

            result = evaluate_folders(
                args.dir,
                args.side,
                workers=args.workers,
                on_frame=progress.counter("measuring"),
                **settings,
            )
    except RcmcalError as exc:
        raise type(exc)(message(exc)) from None
    finally:
        progress.close()
    result["segmenter"] = args.segmenter
    for model in (camera, side_camera):
        weak = weak_camera_warning(model)
        if weak:
            result["warnings"].append(weak)
    result["provenance"] = provenance()
    if args.json:
        print_json(result)
        return 0
    show(result)
    d = result["depth_correction"]
    print(
        f"needle depth      {d['depth_mm']:+.4f} mm (+- {d['std_mm']:.4f}) off the board, "
        f"through the other camera ({result['side']['pairs']} pairs by {result['side']['pairing']})"
    )
    return 0
