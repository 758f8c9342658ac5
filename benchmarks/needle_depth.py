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

    python benchmarks/needle_depth.py --looks [--pixel-sizes 0.016 0.032 0.064]

instead surveys the single camera's depth status on every look of the renderer
(:data:`rcmcal.sim.looks.LOOKS`): a pinhole at 150 mm, the needle ``--depths`` mm off the
board, two noise seeds, three frames each; per case the status ("measured" for a matte needle,
always), the median light stripe and rim (:mod:`rcmcal.vision.needle_rims`) and the depth, and
the largest stripe of all.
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
        "depth_warning": any(
            "off the calibrated plane" in w or "depth" in w for w in d["warnings"]
        ),
    }
    if "depth_correction" in d:
        out["depth_mm"] = round(d["depth_correction"]["depth_mm"], 4)
        out["depth_std_mm"] = round(d["depth_correction"]["std_mm"], 5)
    return out


def survey_looks(pixel_sizes: list[float], depths: list[float]) -> dict:
    """The depth status, stripe and rim of every look (see the module docstring)."""
    from rcmcal.geometry.plane import Plane
    from rcmcal.plugin.manager import default_registry
    from rcmcal.sim.looks import LOOKS
    from rcmcal.sim.maneuver import stage_maneuver
    from rcmcal.sim.render import NeedleRenderer
    from rcmcal.vision.camera import plane_camera
    from rcmcal.vision.camera_model import CameraModel
    from rcmcal.vision.evaluate import plane_map_for
    from rcmcal.vision.needle_depth import needle_depth
    from rcmcal.vision.observe import observe_frame

    seg = default_registry().segmenter("opencv").factory()
    board = Plane(np.zeros(3), np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]))
    m = stage_maneuver(needle_angle=np.pi, lateral_offset=0.8e-3, frames=3)
    mid = tuple(np.mean(m.shoulders + 0.5 * m.needle_length * m.directions, axis=0))
    rows = []
    for px in pixel_sizes:
        scale = px / 0.016
        cam = plane_camera(board, px * 1e-3, int(4024 / scale), int(3036 / scale), 0.150, mid)
        model = CameraModel.from_camera(cam)
        for name, look in LOOKS.items():
            for depth_mm in depths:
                plane = Plane(np.array([0.0, 0.0, depth_mm * 1e-3]), board.e1, board.e2)
                for seed in (3, 4):
                    renderer = NeedleRenderer(cam, plane, look, seed=seed, solids=True)
                    obs = []
                    for s, d in zip(m.shoulders, m.directions):
                        frame = renderer.render(s, d, m.needle_length)
                        obs.append(observe_frame(frame, seg.segment(frame), model))
                    dep = needle_depth(
                        [o for o in obs if o.ok],
                        plane_map_for(None, model, None),
                        2e3 * look.needle_radius_m,
                    )
                    rows.append(
                        {
                            "pixel_size_mm": px,
                            "look": name,
                            "depth_mm": depth_mm,
                            "seed": seed,
                            "status": dep.status,
                            "stripe": dep.stripe_frac,
                            "rim_px": dep.rim_px,
                            "depth_read_mm": dep.depth_mm,
                        }
                    )
    stripes = [r["stripe"] for r in rows if r["stripe"] is not None]
    return {
        "cases": len(rows),
        "all_measured": all(r["status"] == "measured" for r in rows),
        "stripe_max": max(stripes) if stripes else None,
        "rows": rows,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scale", type=int, default=1)
    ap.add_argument("--depths", type=float, nargs="+", default=[-2.0, -1.0, 0.0, 1.0, 2.0])
    ap.add_argument("--robot", default="eye5dof")
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--samples-per-cycle", type=int, default=24)
    ap.add_argument("--looks", action="store_true", help="survey every look's depth status")
    ap.add_argument("--pixel-sizes", type=float, nargs="+", default=[0.016, 0.032, 0.064])
    args = ap.parse_args(argv)
    if args.looks:
        print(json.dumps(survey_looks(args.pixel_sizes, args.depths), indent=1))
        return 0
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
