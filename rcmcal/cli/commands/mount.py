"""``rcmcal mount``: add an instrument (holder and needle) to a vendor's description.

``rcmcal mount DESCRIPTION --link FLANGE -o MOUNTED.urdf`` writes the expanded description with
the instrument of :mod:`rcmcal.robot.mount` added, and a matching YAML robot spec beside it
(``MOUNTED.yaml``: the tip frame, the needle, a derived home pose, the instrument parameters).
``rcmcal new-plugin NAME --urdf DESCRIPTION --mount FLANGE`` scaffolds a plugin straight from
the same mount (:func:`add_mount_arguments`, :func:`mount_from_args`).
"""

from __future__ import annotations

import argparse
import math
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING

from rcmcal.cli.commands.argtypes import finite, length_mm, offset_mm
from rcmcal.cli.commands.robot_args import add_package_path_argument
from rcmcal.cli.output import print_json
from rcmcal.errors import RcmcalError
from rcmcal.files import OutputTransaction, check_outputs, output_target

if TYPE_CHECKING:
    from rcmcal.robot.model import RobotModel
    from rcmcal.robot.mount import Mount
    from rcmcal.robot.spec import RobotSpec


def register(sub: argparse._SubParsersAction) -> None:
    sub.add_parser(
        "mount",
        help="add a needle holder and needle to a robot description (URDF or xacro)",
        description="Write MOUNTED.urdf: the description (xacro expanded) with a needle holder "
        "fixed to --link and a needle along the holder's +z, the tip frame at its end; and "
        "MOUNTED.yaml, a robot spec for it (ROBOT of every command).",
        configure=_arguments,
    )


def _triple(text: str) -> tuple[float, float, float]:
    parts = text.split(",")
    if len(parts) != 3:
        raise argparse.ArgumentTypeError(f"{text!r} is not X,Y,Z (three numbers)")
    x, y, z = (finite(p) for p in parts)
    return x, y, z


def _offset(text: str) -> tuple[float, float, float]:
    """``X,Y,Z`` in mm, each within +-10 m (:data:`~rcmcal.cli.commands.argtypes.MAX_LENGTH_MM`)."""
    parts = text.split(",")
    if len(parts) != 3:
        raise argparse.ArgumentTypeError(f"{text!r} is not X,Y,Z (three numbers)")
    x, y, z = (offset_mm(p) for p in parts)
    return x, y, z


def add_mount_arguments(parser: argparse.ArgumentParser, needle_length: bool = True) -> None:
    """The instrument's options (``--tip-frame`` is the command's own)."""
    from rcmcal.robot.mount import DEFAULT_NEEDLE_DIAMETER_MM, DEFAULT_NEEDLE_LENGTH_MM

    group = parser.add_argument_group("the instrument (holder and needle)")
    group.add_argument(
        "--offset-mm",
        type=_offset,
        default=(0.0, 0.0, 0.0),
        metavar="X,Y,Z",
        help="the holder's position in the link's frame, mm (0,0,0)",
    )
    group.add_argument(
        "--rpy-deg",
        type=_triple,
        default=(0.0, 0.0, 0.0),
        metavar="R,P,Y",
        help="the holder's roll, pitch, yaw from the link, degrees (0,0,0): the needle runs "
        "along the holder's +z",
    )
    if needle_length:
        group.add_argument(
            "--needle-length-mm",
            type=length_mm,
            default=DEFAULT_NEEDLE_LENGTH_MM,
            help=f"shoulder (the hub's front face) to tip ({DEFAULT_NEEDLE_LENGTH_MM:g})",
        )
    group.add_argument(
        "--needle-diameter-mm",
        type=length_mm,
        default=DEFAULT_NEEDLE_DIAMETER_MM,
        help=(
            f"the needle's outer diameter ({DEFAULT_NEEDLE_DIAMETER_MM:g}: 23G, "
            "the default of simulate and evaluate too)"
        ),
    )


def mount_from_args(args: argparse.Namespace, link: str) -> Mount:
    """The :class:`~rcmcal.robot.mount.Mount` of the command line (mm, deg -> SI)."""
    from rcmcal.robot.mount import DEFAULT_NEEDLE_LENGTH_MM, DEFAULT_TIP_FRAME, Mount

    length = getattr(args, "needle_length_mm", None) or DEFAULT_NEEDLE_LENGTH_MM
    x, y, z = (v * 1e-3 for v in args.offset_mm)
    roll, pitch, yaw = (math.radians(v) for v in args.rpy_deg)
    return Mount(
        link,
        (x, y, z),
        (roll, pitch, yaw),
        length * 1e-3,
        args.needle_diameter_mm * 1e-3,
        args.tip_frame or DEFAULT_TIP_FRAME,
    )


def mounted_text(description: str, args: argparse.Namespace, mount: Mount) -> str:
    """The mounted URDF text of ``description`` (URDF or xacro, read with the command line's
    xacro arguments and package paths)."""
    from rcmcal.cli.commands.robot_args import description_from_args
    from rcmcal.robot.description import read_description
    from rcmcal.robot.mount import mount_instrument

    text = read_description(description, description_from_args(args))
    return mount_instrument(text, description, mount)


def _arguments(parser: argparse.ArgumentParser) -> None:
    from rcmcal.robot.mount import DEFAULT_TIP_FRAME

    parser.add_argument("description", metavar="DESCRIPTION", help="URDF or xacro file")
    parser.add_argument("--link", required=True, help="the link the holder is fixed to")
    parser.add_argument(
        "--tip-frame", default=DEFAULT_TIP_FRAME, help=f"the new tip link ({DEFAULT_TIP_FRAME})"
    )
    add_mount_arguments(parser)
    parser.add_argument(
        "--rcm-distance-mm", type=length_mm, help="the spec's RCM distance from the tip (20)"
    )
    parser.add_argument("--name", help="the spec's robot name (default: the URDF's)")
    parser.add_argument(
        "--xacro-arg", action="append", metavar="NAME:=VALUE", help="argument of a xacro file"
    )
    add_package_path_argument(parser)
    parser.add_argument("-o", "--output", required=True, metavar="MOUNTED.urdf")
    parser.add_argument(
        "--spec-output", metavar="MOUNTED.yaml", help="the robot spec (default: beside -o)"
    )
    parser.add_argument("--json", action="store_true", help="print one JSON document")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Write the mounted description and its robot spec, both or neither: the description is
    resolved from a staged copy before either output is put in place (a device output such as
    ``-o /dev/null`` gets no spec beside it unless ``--spec-output`` names one)."""
    from rcmcal.robot.spec import dump_robot_spec

    spec_path = args.spec_output or _default_spec_path(args.output)
    check_outputs([args.output, spec_path], [args.description])
    mount = mount_from_args(args, args.link)
    text = mounted_text(args.description, args, mount)
    spec, model = _mounted_spec(args, mount, text)
    with OutputTransaction() as outputs:
        outputs.write_text(args.output, text)
        if spec_path is not None:
            header = f"written by `rcmcal mount` for {args.output}"
            outputs.write_text(
                spec_path, dump_robot_spec(spec, spec_path, header, write=False, model=model)
            )
    document = {
        "output_urdf": args.output,
        "robot_spec": spec_path,
        "tip_frame": mount.tip_frame,
        "link": mount.link,
        "needle_length_mm": mount.needle_length_m * 1e3,
        "instrument_parameters": list(spec.instrument_parameters),
    }
    if args.json:
        from rcmcal.cli.commands.history_args import offline_provenance

        # a model operation, as protocol's: nothing was measured
        document["provenance"] = offline_provenance(
            args, [], [], mode="simulation", description=args.description
        )
        print_json(document)
    else:
        print(
            f"wrote {args.output} (needle {mount.needle_length_m * 1e3:g} mm on {mount.link}, "
            f"tip frame {mount.tip_frame}) and its robot spec {spec_path or '(none)'}; instrument "
            f"parameters {', '.join(spec.instrument_parameters)}"
        )
    return 0


def _default_spec_path(output: str) -> str | None:
    """The spec beside the description (``arm.urdf`` -> ``arm.yaml``); none for a device or
    stream output, whose folder (``/dev``) is no place for it."""
    if output_target(output).in_place:
        return None
    return str(Path(output).with_suffix(".yaml"))


def _mounted_spec(
    args: argparse.Namespace, mount: Mount, text: str
) -> tuple[RobotSpec, RobotModel]:
    """The robot spec of the mounted description ``text``, resolved from a staged copy in
    the output's folder (so relative mesh paths mean what they will mean there)."""
    from dataclasses import replace

    from rcmcal.robot.resolve import resolve_robot

    target = output_target(args.output)
    folder = None if target.in_place else target.path.parent
    if folder is not None:
        folder.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix=".rcmcal-mount.", dir=folder) as staging:
        staged = Path(staging) / (Path(args.output).stem + ".urdf")
        staged.write_text(text, encoding="utf-8")
        rcm = None if args.rcm_distance_mm is None else args.rcm_distance_mm * 1e-3
        try:
            setup = resolve_robot(
                str(staged),
                {},
                tip_frame=mount.tip_frame,
                needle_length_m=mount.needle_length_m,
                rcm_distance_m=rcm,
            )
        except RcmcalError as exc:  # name the output, not the staged copy
            raise type(exc)(str(exc).replace(str(staged), args.output)) from None
    urdf = str(target.path) if not target.in_place else args.output
    spec = replace(
        setup.spec,
        name=args.name or setup.spec.name,
        description=f"{setup.spec.name} with the instrument of `rcmcal mount` on {mount.link}",
        urdf=urdf,
        home=dict(zip(setup.model.joint_names, map(float, setup.home))),
    )
    return spec, setup.model
