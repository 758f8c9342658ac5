"""``rcmcal simulate``: render the camera frames of one maneuver of a perturbed robot."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from rcmcal.cli.commands.argtypes import finite, integer, positive
from rcmcal.cli.commands.robot_args import add_robot_arguments
from rcmcal.cli.commands.seeds import add_seed_arguments
from rcmcal.cli.output import print_json
from rcmcal.errors import RcmcalError

if TYPE_CHECKING:
    from rcmcal.robot.setup import RobotSetup

#: Largest camera tilt, degrees (beyond it the plane is seen too obliquely to measure).
MAX_TILT_DEG = 60.0


def _tilt(text: str) -> tuple[float, float]:
    """``AX,AY`` in degrees, each within +-MAX_TILT_DEG."""
    parts = text.split(",")
    if len(parts) != 2:
        raise argparse.ArgumentTypeError(f"{text!r} is not AX,AY (two angles in degrees)")
    angles = tuple(finite(p) for p in parts)
    if any(abs(a) > MAX_TILT_DEG for a in angles):
        raise argparse.ArgumentTypeError(f"{text!r}: each angle within +-{MAX_TILT_DEG:g} deg")
    return angles


def register(sub: argparse._SubParsersAction) -> None:
    sub.add_parser(
        "simulate",
        help="render the camera frames of one maneuver of a (perturbed) robot",
        description="Render the frames of one pivot maneuver of the physical robot (nominal "
        "plus --perturb, or a random assembly from --assembly-seed) driven by the software "
        "model (nominal, or --urdf: the next round of the offline path, the same --perturb); "
        "writes DIR/frame_0000.png ... and DIR/truth.json computed from the geometry.",
        configure=_arguments,
    )


def _arguments(sm: argparse.ArgumentParser) -> None:
    from rcmcal.sim.maneuver_frames import MAX_FRAMES, MIN_FRAMES

    add_robot_arguments(sm)
    sm.add_argument("--plane", required=True, help="working plane name (see `rcmcal protocol`)")
    sm.add_argument(
        "--perturb",
        default="",
        help="physical errors NAME=VALUE,... (mm, or degrees for angular parameters), relative "
        "to the nominal robot (ROBOT's own values) whatever --urdf says: --urdf changes the "
        "software that drives it, not the physical robot",
    )
    add_seed_arguments(
        sm,
        "physical errors: a random instrument assembly (+-3 mm or deg) instead of --perturb",
        "image noise and lighting (0)",
        noise_default=0,
    )
    sm.add_argument(
        "--frames",
        type=integer(MIN_FRAMES, MAX_FRAMES),
        default=60,
        help=f"number of frames (default 60, at least {MIN_FRAMES})",
    )
    sm.add_argument("--amplitude-deg", type=positive, default=6.0, help="pivot amplitude (6)")
    _camera_arguments(sm)
    sm.add_argument("-o", "--output", metavar="DIR", required=True, help="output folder")
    sm.add_argument(
        "--overwrite",
        action="store_true",
        help="replace the frame_*.png and truth.json of an earlier run in DIR",
    )
    sm.add_argument("--json", action="store_true", help="print truth.json's content")
    sm.set_defaults(func=run_simulate)


def _camera_arguments(sm: argparse.ArgumentParser) -> None:
    from rcmcal.sim.maneuver_frames import MAX_IMAGE_SIZE, MIN_IMAGE_SIZE
    from rcmcal.sim.scene import (
        CAMERA_HEIGHT,
        CAMERA_PIXEL_SIZE_MM,
        CAMERA_WIDTH,
        CAMERA_WORKING_DISTANCE_MM,
    )

    size = integer(MIN_IMAGE_SIZE, MAX_IMAGE_SIZE)
    sm.add_argument(
        "--width", type=size, default=CAMERA_WIDTH, help=f"image width ({CAMERA_WIDTH})"
    )
    sm.add_argument(
        "--height", type=size, default=CAMERA_HEIGHT, help=f"image height ({CAMERA_HEIGHT})"
    )
    sm.add_argument(
        "--pixel-size-mm",
        type=positive,
        default=CAMERA_PIXEL_SIZE_MM,
        help=f"mm per pixel at the plane ({CAMERA_PIXEL_SIZE_MM:g})",
    )
    lens = sm.add_argument_group("the simulated camera's lens and view (pinhole)")
    lens.add_argument(
        "--working-distance-mm",
        type=positive,
        default=CAMERA_WORKING_DISTANCE_MM,
        help=f"the camera's distance from the plane ({CAMERA_WORKING_DISTANCE_MM:g})",
    )
    lens.add_argument(
        "--tilt-deg",
        type=_tilt,
        default=(0.0, 0.0),
        metavar="AX,AY",
        help="tilt the camera about its x and y axes (degrees; 0,0)",
    )
    lens.add_argument("--k1", type=finite, default=0.0, help="radial lens distortion k1 (0)")
    lens.add_argument(
        "--solids", action="store_true", help="needle and hub as cylinders in perspective"
    )


def run_simulate(args: argparse.Namespace) -> int:
    from pathlib import Path

    from rcmcal.cli.commands.robot_args import robot_from_args
    from rcmcal.cli.preflight import check_writable
    from rcmcal.cli.progress import Progress
    from rcmcal.sim.maneuver_frames import ManeuverFrames, check_frame_folder, simulate_maneuver
    from rcmcal.sim.scene import CameraSettings

    check_frame_folder(Path(args.output), args.overwrite)  # before the robot is resolved
    check_writable([("-o", args.output)])
    setup = robot_from_args(args)
    if args.perturb and args.assembly_seed is not None:
        raise RcmcalError("give --perturb or --assembly-seed, not both")
    job = ManeuverFrames(
        plane=args.plane,
        frames=args.frames,
        amplitude_deg=args.amplitude_deg,
        camera=CameraSettings(
            args.width,
            args.height,
            args.pixel_size_mm,
            working_distance_mm=args.working_distance_mm,
            tilt_deg=args.tilt_deg,
            k1=args.k1,
            solids=args.solids,
        ),
        seed=args.noise_seed,
        perturbation=physical_deltas(setup, args),
    )
    with Progress.of(args) as progress:
        tick = progress.counter("rendering")
        truth = simulate_maneuver(setup, job, args.output, args.overwrite, progress=tick)
    if args.json:
        from rcmcal.cli.commands.history_args import offline_provenance
        from rcmcal.history.provenance import device

        seeds = {"noise_seed": args.noise_seed, "assembly_seed": args.assembly_seed}
        if args.perturb:
            seeds["perturb"] = args.perturb
        cameras = [device("camera", "sim", "rendered frames")]
        truth["provenance"] = offline_provenance(
            args, [], cameras, seeds, mode="simulation", description=setup.spec.urdf
        )
        print_json(truth)
    else:
        print(
            f"wrote {truth['frames']} frames to {args.output}: RCM {truth['rcm_to_tip_mm']:.3f} mm "
            f"from the tip, deviation {truth['deviation_deg']:+.3f} deg (truth.json; the true "
            f"camera file: {truth['camera_file']})"
        )
    return 0


def physical_deltas(setup: RobotSetup, args: argparse.Namespace) -> dict[str, float]:
    """The physical robot as deltas from ``setup``'s software model (SI): the nominal robot
    plus ``--perturb`` (or the assembly of ``--assembly-seed``), whatever ``--urdf`` set the
    software to. Without ``--urdf`` these are ``--perturb`` itself."""
    from rcmcal.sim.world import parse_perturbation, random_assembly

    if args.assembly_seed is not None:
        wanted = random_assembly(setup, args.assembly_seed)
    else:
        wanted = parse_perturbation(setup, args.perturb)
    if not getattr(args, "urdf", None):
        return wanted
    from rcmcal.robot.model import RobotModel

    nominal = RobotModel.load(setup.spec.urdf, setup.model.tip_frame, setup.model.description)
    software = setup.model.values
    deltas = {}
    for name, value in nominal.values.items():
        delta = value + wanted.get(name, 0.0) - software[name]
        if delta != 0.0:
            deltas[name] = delta
    return deltas
