"""``rcmcal record``: grab frames from a camera driver into a folder ``evaluate`` reads."""

from __future__ import annotations

import argparse

from rcmcal.cli.commands import argtypes
from rcmcal.cli.output import print_json
from rcmcal.cli.progress import Progress


def register(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser(
        "record",
        help="grab frames from a camera into a folder (for evaluate, or to check a rig)",
        description="Grab N frames from a camera driver (see `rcmcal plugins` for the drivers "
        "and their options) into DIR/frame_0000.png ... with DIR/frames.json (timestamps).",
    )
    parser.add_argument(
        "--camera-driver",
        required=True,
        metavar="NAME",
        type=argtypes.plugin_name,
        help="e.g. basler, opencv",
    )
    parser.add_argument(
        "--camera-option",
        action="append",
        default=[],
        metavar="K=V",
        help="a driver option (repeatable), e.g. serial=40012345 or source=video.mp4",
    )
    parser.add_argument("--frames", type=argtypes.count, required=True, help="frames to grab")
    parser.add_argument(
        "-o", "--output", metavar="DIR|FILE.mcap", required=True, help="new or empty folder"
    )
    parser.add_argument(
        "--format",
        choices=("folder", "mcap"),
        default="folder",
        help="folder: PNG files and frames.json; mcap: a ROS 2 bag file (the ros extra)",
    )
    parser.add_argument("--topic", default="/rcmcal/image_raw", help="--format mcap: image topic")
    parser.add_argument("--json", action="store_true", help="print frames.json's content")
    parser.set_defaults(func=run_record)


def run_record(args: argparse.Namespace) -> int:
    from rcmcal.cli.preflight import check_writable
    from rcmcal.drivers.options import parse_options, split_option
    from rcmcal.drivers.record import record
    from rcmcal.plugin.manager import default_registry
    from rcmcal.plugin.resolve import make_camera_driver

    check_writable([("-o", args.output)])
    registry = default_registry()
    spec = registry.camera_driver(args.camera_driver)
    spec.check_available()
    given = [split_option(text, "--camera-option") for text in args.camera_option]
    options = parse_options(spec.options, given, spec.name)
    # a simulated camera needs a rig (refused); a camera that only wants its plane gets none
    plugin = registry.plugin_of("camera driver", spec.name)
    camera = make_camera_driver(spec, options, {"plane": ""}, plugin)

    write = record
    if args.format == "mcap":
        from functools import partial

        from rcmcal.ros.recording import record_bag

        write = partial(record_bag, topic=args.topic)
    with Progress.of(args) as progress:
        document = write(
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
        from rcmcal.cli.commands.history_args import offline_provenance
        from rcmcal.contracts import complete
        from rcmcal.history.provenance import device

        serial = complete(camera, "camera driver").serial
        mode = "simulation" if spec.name == "sim" else "hardware"
        cameras = [device("camera", spec.name, spec.name, serial)]
        document["provenance"] = offline_provenance(args, [], cameras, mode=mode)
        print_json(document)
    else:
        where = "frames.json" if args.format == "folder" else f"topic {args.topic}"
        print(f"wrote {len(document['frames'])} frames to {args.output} ({where})")
    return 0
