"""The segmenter's shoulder bias, along and across the needle, per look (issue 32). JSON.

    python benchmarks/shoulder_bias.py [--seeds 2] [--robots eye5dof vs060] [--looks ...]

For every robot, look (:data:`rcmcal.sim.looks.LOOKS`) and seed: a random instrument assembly,
the software holding the physical values (a true pivot), each plane's maneuver rendered at
1006 x 759 px, 0.064 mm/px and segmented (OpenCV segmenter); each frame's shoulder point set
against the exact shoulder projected through the simulated camera, in pixels: ``along`` the
needle's image direction (hub to tip) and ``across`` it (to its left). The mean over frames is
the bias common to all frames, which no bootstrap sees (the budget's ``segmentation`` term is
0.1 px along; the across one, which would turn the deviation, is neglected).
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from rcmcal.analysis.analyzer import AnalysisSettings, analyse
from rcmcal.analysis.protocol import build_protocol
from rcmcal.calibration.loop import CalibrationLoop
from rcmcal.drivers.rig_session import RigMeasurement
from rcmcal.plugin.manager import default_registry
from rcmcal.robot.resolve import resolve_robot
from rcmcal.sim.looks import LOOKS
from rcmcal.sim.render import NeedleRenderer
from rcmcal.sim.scene import CameraSettings
from rcmcal.sim.world import SimulatedSession, random_assembly
from rcmcal.vision.evaluate import FrameEvaluator

SHARP_LOOKS = ["default", "color-orange-hub", "color-blue-hub", "dim-noisy", "dark-hub"]


def offsets(
    robot: str,
    look: str,
    seeds: list[int],
    size: tuple[int, int] = (1006, 759),
    mm_px: float = 0.064,
) -> np.ndarray:
    """(frames, 2): each used frame's shoulder minus the exact one, along and across, px, at
    ``size`` (width, height) px and ``mm_px`` mm per pixel."""
    registry = default_registry()
    setup = resolve_robot(robot, registry.robots)
    protocol = build_protocol(analyse(setup, AnalysisSettings(samples_per_cycle=24)))
    segmenter = registry.segmenter("opencv").factory()
    length = setup.needle_length_m
    out = []
    for seed in seeds:
        deltas = random_assembly(setup, seed)
        physical = setup.model.with_deltas(deltas)
        camera = CameraSettings(width=size[0], height=size[1], pixel_size_mm=mm_px, look_seed=seed)
        session = SimulatedSession(setup, deltas, camera)
        source = RigMeasurement.of_session(session, length * 1e3, segmenter)
        loop = CalibrationLoop(setup, protocol, source, progress=lambda _: None)
        loop.software = physical
        for plane in loop.plane_order:
            q = np.asarray(loop._maneuver(plane).q)
            cam = session.scene.camera(plane)
            renderer = NeedleRenderer(cam, session.scene.world_plane(plane), LOOKS[look], seed)
            evaluator = FrameEvaluator(mm_px, length * 1e3, segmenter)
            for image in session.scene.render_with(renderer, plane, q):
                evaluator.add(image)
            tips, dirs = setup.needle.on(physical).states(q)
            shoulders = tips - length * dirs
            a = cam.project(shoulders, distort=False)
            b = cam.project(shoulders + 5e-3 * dirs, distort=False)
            for o, pa, pb in zip(evaluator.observations(), a, b):
                if o is None or not o.ok:
                    continue
                d = (pb - pa) / np.linalg.norm(pb - pa)
                e = np.asarray(o.shoulder_px) - pa
                out.append([e @ d, e[0] * d[1] - e[1] * d[0]])
    return np.array(out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=2)
    parser.add_argument("--robots", nargs="+", default=["eye5dof", "vs060"])
    parser.add_argument(
        "--looks", nargs="+", default=[*SHARP_LOOKS, "bright-blurry"], choices=sorted(LOOKS)
    )
    parser.add_argument("--width", type=int, default=1006)
    parser.add_argument("--height", type=int, default=759)
    parser.add_argument("--pixel-size-mm", type=float, default=0.064)
    args = parser.parse_args()
    start = time.perf_counter()
    rows = []
    for robot in args.robots:
        for look in args.looks:
            seeds = list(range(1, args.seeds + 1))
            e = offsets(robot, look, seeds, (args.width, args.height), args.pixel_size_mm)
            rows.append(
                {
                    "robot": robot,
                    "look": look,
                    "frames": len(e),
                    "along_mean_px": float(e[:, 0].mean()),
                    "along_sd_px": float(e[:, 0].std(ddof=1)),
                    "across_mean_px": float(e[:, 1].mean()),
                    "across_sd_px": float(e[:, 1].std(ddof=1)),
                }
            )
    print(json.dumps({"rows": rows, "wall_s": time.perf_counter() - start}, indent=1))


if __name__ == "__main__":
    main()
