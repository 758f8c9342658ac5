"""``rcmcal record``: grab frames from a camera driver into a folder ``evaluate`` reads."""

from __future__ import annotations

import argparse

from rcmcal.cli.commands import argtypes
from rcmcal.cli.progress import Progress
from rcmcal.errors import RcmcalError
from rcmcal.io import print_json


def register(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser(
        "record",
        help="grab frames from a camera into a folder (for evaluate, or to check a rig)",
        description="Grab N frames from a camera driver (see `rcmcal plugins` for the drivers "
        "and their options) into DIR/frame_0000.png ... with DIR/frames.json (timestamps).",
    )
    parser.add_argument(
        "--camera-driver", required=True, metavar="NAME", help="e.g. basler, opencv"
    )
    parser.add_argument(
        "--camera-option",
        action="append",
        default=[],
        metavar="K=V",
        help="a driver option (repeatable), e.g. serial=40012345 or source=video.mp4",
    )
    parser.add_argument("--frames", type=argtypes.count, required=True, help="frames to grab")
    parser.add_argument("-o", "--output", metavar="DIR", required=True, help="new or empty folder")
    parser.add_argument("--json", action="store_true", help="print frames.json's content")
    parser.set_defaults(func=run_record)


def run_record(args: argparse.Namespace) -> int:
    from rcmcal.drivers.options import parse_options, split_option
    from rcmcal.drivers.record import record
    from rcmcal.plugin.manager import default_registry

    spec = default_registry().camera_driver(args.camera_driver)
    spec.check_available()
    if spec.context:  # a simulated camera renders a robot's motion: there is none here
        raise RcmcalError(
            f"camera driver {spec.name!r} captures only inside `rcmcal calibrate` (it needs "
            f"the {', '.join(spec.context)} of a rig); record from a real camera"
        )
    given = [split_option(text, "--camera-option") for text in args.camera_option]
    options = parse_options(spec.options, given, spec.name)
    camera = spec.factory(**options)

    with Progress.of(args) as progress:
        document = record(
            camera,
            args.frames,
            args.output,
            progress=progress.counter("recording"),
            describe={
                "camera_driver": spec.name,
                "options": {k: v for k, v in options.items() if v is not None},
            },
        )
    if args.json:
        print_json(document)
    else:
        print(f"wrote {len(document['frames'])} frames to {args.output} (frames.json)")
    return 0
