"""Evaluate a folder of camera frames through the Python API (what `rcmcal evaluate` does).

    python examples/api_evaluate_frames.py [DIR] [--pixel-size-mm 0.04] [--needle-length-mm 35]

Without DIR, it first renders one simulated maneuver of eye5dof (1600 x 1200 pixels of
0.04 mm) with a known error, ``d5=+2 mm`` (the RCM moves 2 mm along the needle), into a
temporary folder, so the measurement can be compared with the geometry's truth.
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

from rcmcal.plugin.manager import default_registry
from rcmcal.vision.evaluate import evaluate_folder


def simulated_frames(folder: Path, pixel_size_mm: float) -> dict:
    from rcmcal.plugin.manager import default_registry
    from rcmcal.robot.resolve import resolve_robot
    from rcmcal.sim.maneuver_frames import ManeuverFrames, simulate_maneuver
    from rcmcal.sim.scene import CameraSettings
    from rcmcal.sim.world import parse_perturbation

    setup = resolve_robot("eye5dof", default_registry().robots)
    job = ManeuverFrames(
        plane="xz",
        frames=40,
        camera=CameraSettings(width=1600, height=1200, pixel_size_mm=pixel_size_mm),
        perturbation=parse_perturbation(setup, "d5=2"),
    )
    return simulate_maneuver(setup, job, folder, overwrite=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder", nargs="?", help="frames (png, jpg, ...) in file-name order")
    parser.add_argument("--pixel-size-mm", type=float, default=0.04, help="mm per pixel")
    parser.add_argument("--needle-length-mm", type=float, default=35.0)
    args = parser.parse_args()

    with tempfile.TemporaryDirectory() as tmp:
        truth = None
        folder = Path(args.folder) if args.folder else Path(tmp)
        if args.folder is None:
            truth = simulated_frames(folder, args.pixel_size_mm)
        segmenter = default_registry().segmenter("opencv").factory()  # or a plugin's
        result = evaluate_folder(
            folder,
            pixel_size_mm=args.pixel_size_mm,
            needle_length_mm=args.needle_length_mm,
            segmenter=segmenter,
        )
    print(
        f"{result['frames_used']}/{result['frames']} frames: RCM {result['rcm_to_tip_mm']:.3f} "
        f"+- {result['rcm_to_tip_std_mm']:.3f} mm from the tip, deviation "
        f"{result['deviation_deg']:+.3f} +- {result['deviation_std_deg']:.3f} deg"
    )
    if truth is not None:
        print(
            f"truth (geometry): {truth['rcm_to_tip_mm']:.3f} mm, {truth['deviation_deg']:+.3f} deg"
        )
    for warning in result["warnings"]:
        print(f"warning: {warning}")
    print(json.dumps({k: result[k] for k in ("rcm_to_tip_mm", "deviation_deg", "rcm_px")}))


if __name__ == "__main__":
    main()
