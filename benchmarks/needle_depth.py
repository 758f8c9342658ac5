"""The needle off its camera's board plane: one maneuver measured three ways. Prints JSON.

    python benchmarks/needle_depth.py [--scale 1] [--depths -2 -1 0 1 2] [--robot eye5dof]
        [--seed 3] [--samples-per-cycle 24]

The ``sim`` robot (random assembly ``--seed``) executes the first plane's pivot maneuver; the
``sim`` cameras render it (``--scale 1``: the paper's 4024 x 3036 px at 0.016 mm/px, pinhole at
150 mm); the first plane's board lay ``depth`` mm behind the needle (its camera file measures
on the wrong plane; towards the camera: +). For each depth:

- ``corrected``: both cameras grab; their camera files share a rig frame, so the other plane's
  camera measures the needle's depth and the first camera measures on the plane at that depth
  (``rcmcal.vision.needle_offset``): ``error_mm`` (RCM distance minus the exact geometry's),
  ``depth_mm`` and ``depth_std_mm`` (the other camera's), the bootstrap sigma, wall seconds;
- ``uncorrected``: the first camera alone through its camera file: ``error_mm``, and the
  single camera's own depth estimate from the needle's apparent diameter
  (``needle_depth_mm``, ``needle_depth_std_mm`` when reported) and whether it warned.

Truth: :class:`~rcmcal.calibration.measure.GeometricMeasurement` of the hidden physical robot
on the commanded joints (the shared estimator on exact geometry).
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np


def _rig(setup, depth_mm: float, rig_frame: bool, size: dict, seed: int):
    from rcmcal.drivers.rig import CameraChoice, RobotChoice
    from rcmcal.plugin.manager import default_registry
    from rcmcal.plugin.resolve import build_rig_measurement, make_segmenter

    registry = default_registry()
    first = setup.plane_specs[0].name
    cameras = {}
    for spec in setup.plane_specs:
        options = {**size, "rig_frame": rig_frame}
        options["needle_depth_mm"] = depth_mm if spec.name == first else 0.0
        cameras[spec.name] = CameraChoice("sim", options)
    robot = RobotChoice("sim", {"seed": seed})
    segmenter = make_segmenter("opencv", registry)
    return build_rig_measurement(setup, registry, robot, cameras, segmenter)


def _measure(setup, rig, samples: int) -> dict:
    from rcmcal.calibration.measure import GeometricMeasurement

    spec = setup.plane_specs[0]
    maneuver = setup.controller().maneuver(
        spec.name, np.asarray(spec.normal, float), samples_per_cycle=samples
    )
    start = time.perf_counter()
    with rig:
        reading = rig.measure(spec.name, maneuver)
    wall = time.perf_counter() - start
    truth = GeometricMeasurement(setup, rig.truth()).measure(spec.name, maneuver)
    d = reading.details
    out = {
        "error_mm": round(reading.rcm_to_tip_mm - truth.rcm_to_tip_mm, 5),
        "deviation_error_deg": round(reading.deviation_deg - truth.deviation_deg, 4),
        "bootstrap_std_mm": round(d["rcm_to_tip_std_mm"], 4),
        "frames": d["frames"],
        "wall_s": round(wall, 2),
        "needle_depth_mm": d.get("needle_depth_mm"),
        "needle_depth_std_mm": d.get("needle_depth_std_mm"),
        "depth_warning": any("off the calibrated plane" in w or "depth" in w for w in d["warnings"]),
    }
    if "depth_correction" in d:
        out["depth_mm"] = round(d["depth_correction"]["depth_mm"], 4)
        out["depth_std_mm"] = round(d["depth_correction"]["std_mm"], 5)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scale", type=int, default=1)
    ap.add_argument("--depths", type=float, nargs="+", default=[-2.0, -1.0, 0.0, 1.0, 2.0])
    ap.add_argument("--robot", default="eye5dof")
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--samples-per-cycle", type=int, default=24)
    args = ap.parse_args(argv)
    from rcmcal.plugin.manager import default_registry
    from rcmcal.robot.resolve import resolve_robot

    setup = resolve_robot(args.robot, default_registry().robots)
    s = args.scale
    size = {"width": 4024 // s, "height": 3036 // s, "pixel_size_mm": 0.016 * s}
    rows = []
    for depth in args.depths:
        row: dict = {"depth_mm": depth}
        for name, rig_frame in (("corrected", True), ("uncorrected", False)):
            rig = _rig(setup, depth, rig_frame, size, args.seed)
            row[name] = _measure(setup, rig, args.samples_per_cycle)
        rows.append(row)
    doc = {"robot": args.robot, "image": f"{size['width']}x{size['height']}", "rows": rows}
    print(json.dumps(doc, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
