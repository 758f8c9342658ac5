"""``rcmcal simulate``: render the camera frames of one maneuver of a perturbed robot."""

from __future__ import annotations

import argparse

from rcmcal.commands.robot_args import add_robot_arguments
from rcmcal.io import print_json


def register(sub: argparse._SubParsersAction) -> None:
    sm = sub.add_parser(
        "simulate",
        help="render the camera frames of one maneuver of a (perturbed) robot",
        description="Render the frames of one pivot maneuver of the physical robot (nominal "
        "plus --perturb) driven by the nominal software model; writes DIR/frame_0000.png ... "
        "and DIR/truth.json computed from the geometry.",
    )
    add_robot_arguments(sm)
    sm.add_argument("--plane", required=True, help="working plane name (see `rcmcal protocol`)")
    sm.add_argument(
        "--perturb",
        default="",
        help="physical errors NAME=VALUE,... (mm, or degrees for angular parameters)",
    )
    sm.add_argument("--seed", type=int, default=0, help="noise seed (default 0)")
    sm.add_argument("--frames", type=int, default=60, help="number of frames (default 60)")
    sm.add_argument("--width", type=int, default=4024, help="image width (default 4024)")
    sm.add_argument("--height", type=int, default=3036, help="image height (default 3036)")
    sm.add_argument(
        "--pixel-size-mm", type=float, default=0.016, help="mm per pixel at the plane (0.016)"
    )
    sm.add_argument("--amplitude-deg", type=float, default=6.0, help="pivot amplitude (6)")
    sm.add_argument("-o", "--output", metavar="DIR", required=True, help="output folder")
    sm.add_argument("--json", action="store_true", help="print truth.json's content")
    sm.set_defaults(func=run_simulate)


def run_simulate(args: argparse.Namespace) -> int:
    from rcmcal.vision.simulate import simulate_from_args

    truth = simulate_from_args(args)
    if args.json:
        print_json(truth)
    else:
        print(
            f"wrote {truth['frames']} frames to {args.output}: RCM {truth['rcm_to_tip_mm']:.3f} mm "
            f"from the tip, deviation {truth['deviation_deg']:+.3f} deg (truth.json)"
        )
    return 0
