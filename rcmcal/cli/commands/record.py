"""``rcmcal record``: grab frames from a camera driver into a folder ``evaluate`` reads, or
(``--tracker-driver``, :mod:`rcmcal.cli.commands.record_tracker`) one maneuver's tracker poses
into a CSV file ``evaluate --poses`` reads."""

from __future__ import annotations

import argparse

from rcmcal.cli.commands import argtypes
from rcmcal.cli.commands.record_tracker import (
    TRACKER_ONLY,
    add_tracker_arguments,
    given_flag,
    run_tracker_record,
)
from rcmcal.cli.output import print_json
from rcmcal.cli.progress import Progress


def register(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser(
        "record",
        help="grab camera frames into a folder, or a maneuver's tracker poses into a file "
        "(for evaluate, or to check a rig)",
        description="Grab N frames from a camera driver (see `rcmcal plugins` for the drivers "
        "and their options) into DIR/frame_0000.png ... with DIR/frames.json (timestamps); or, "
        "with --tracker-driver, record the tracker's poses of one maneuver into POSES.csv "
        "(NDI Track's CSV: time in s, mm, quaternions) while rcmcal moves --robot through "
        "--plane's maneuver, or for --duration seconds while the lab moves it.",
    )
    parser.add_argument(
        "--camera-driver",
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
    parser.add_argument("--frames", type=argtypes.count, help="frames to grab (a camera)")
    parser.add_argument(
        "-o",
        "--output",
        metavar="DIR|FILE.mcap|POSES.csv",
        required=True,
        help="a camera: new or empty folder (or the bag); a tracker: the pose file",
    )
    parser.add_argument(
        "--format",
        choices=("folder", "mcap"),
        default="folder",
        help="folder: PNG files and frames.json; mcap: a ROS 2 bag file (the ros extra)",
    )
    parser.add_argument("--topic", default="/rcmcal/image_raw", help="--format mcap: image topic")
    parser.add_argument("--json", action="store_true", help="print what was recorded")
    add_tracker_arguments(parser)
    parser.set_defaults(func=run_record)


def run_record(args: argparse.Namespace) -> int:
    from rcmcal.errors import RcmcalError

    if args.tracker_driver is not None:
        return run_tracker_record(args)
    if args.camera_driver is None:
        raise RcmcalError("record: give --camera-driver NAME (frames) or --tracker-driver NAME")
    if args.frames is None:
        raise RcmcalError("record --camera-driver: give --frames N")
    tracker_only = [f for f in TRACKER_ONLY if given_flag(args, f)]
    if tracker_only:
        raise RcmcalError(f"record: {tracker_only[0]} is for --tracker-driver")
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
