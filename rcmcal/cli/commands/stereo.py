"""``rcmcal camera-calibrate A_VIEW... --stereo B_VIEW... --cameras A.yaml B.yaml -o A_RIG.yaml
--side-output B_RIG.yaml``: both camera files in one rig frame (:mod:`rcmcal.vision.stereo_rig`)."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable

from rcmcal.cli.output import print_json


def run_stereo(
    args: argparse.Namespace, board_of: Callable, message: Callable[[Exception], str]
) -> int:
    """Make the rig frame and write both camera files (each atomically, after all is computed)."""
    from rcmcal.cli.preflight import check_writable
    from rcmcal.errors import RcmcalError
    from rcmcal.files import check_outputs
    from rcmcal.vision.camera_files import load_camera_model, save_camera_model
    from rcmcal.vision.stereo_rig import stereo_rig

    if not args.stereo or not args.cameras:
        raise RcmcalError("camera-calibrate: --stereo IMAGE_B ... needs --cameras A.yaml B.yaml")
    if not args.output or not args.side_output:
        raise RcmcalError("camera-calibrate --stereo: give -o CAMERA_A.yaml and --side-output")
    check_outputs([args.output, args.side_output], [*args.images, *args.stereo, *args.cameras])
    check_writable([("-o", args.output), ("--side-output", args.side_output)])
    try:
        board = board_of(args)
        camera_a, camera_b = (load_camera_model(path) for path in args.cameras)
        rig = stereo_rig(
            camera_a,
            camera_b,
            args.images,
            args.stereo,
            board,
            labels=(args.images, args.stereo),
        )
    except RcmcalError as exc:
        raise type(exc)(message(exc)) from None
    save_camera_model(args.output, rig.camera_a)
    save_camera_model(args.side_output, rig.camera_b)
    doc = {**rig.to_json(), "output": args.output, "side_output": args.side_output}
    if args.json:
        print_json(doc)
        return 0
    print(f"stereo views  {rig.views_used} of {len(args.images)} (both cameras saw the board)")
    print(f"RMS error     {rig.rms_px:.3f} px")
    print(f"baseline      {doc['baseline_mm']:.2f} mm (camera B in camera A's frame)")
    for text in rig.rejected:
        print(f"warning: skipped {text}", file=sys.stderr)
    print(f"wrote {args.output} and {args.side_output} (rig frame: camera A's)")
    return 0
