"""Simulated calibrations: maneuvers per plane, final errors (measured and true), wall time
and where it goes. Prints one JSON document.

Run: ``python benchmarks/calibrate.py`` (the paper's camera, 4024 x 3036 at 0.016 mm/px), or
``python benchmarks/calibrate.py --quick`` (1600 x 1200 at 0.04 mm/px, fewer scenarios).
The true errors come from the hidden physical parameters (exact geometry), not from images.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import platform
import time
from collections import defaultdict

from rcmcal_plugins.opencv_segmenter import OpenCVSegmenter

import rcmcal.calibration.loop as calibration_module
from rcmcal.analysis.analyzer import PlaneAnalyzer, Tolerance, analyse
from rcmcal.analysis.protocol import build_protocol
from rcmcal.calibration import CalibrationLoop, LoopSettings
from rcmcal.drivers.rig_session import RigMeasurement
from rcmcal.plugin.manager import default_registry
from rcmcal.robot.resolve import resolve_robot
from rcmcal.sim.scene import CameraSettings
from rcmcal.sim.world import SimulatedSession, parse_perturbation, random_assembly
from rcmcal.units import user_scale

TIMES: dict[str, float] = defaultdict(float)


def timed(name, fn):  # noqa: ANN001, ANN201
    def wrapper(*args, **kwargs):  # noqa: ANN002, ANN003, ANN202
        start = time.perf_counter()
        try:
            return fn(*args, **kwargs)
        finally:
            TIMES[name] += time.perf_counter() - start

    return wrapper


def instrument() -> None:
    from rcmcal.sim.render import NeedleRenderer
    from rcmcal.vision.evaluate import FrameEvaluator

    # frames are rendered and evaluated one at a time, as the camera delivers them
    NeedleRenderer.render = timed("render_s", NeedleRenderer.render)
    FrameEvaluator.add = timed("evaluate_s", FrameEvaluator.add)
    FrameEvaluator.result = timed("evaluate_s", FrameEvaluator.result)
    CalibrationLoop._maneuver = timed("ik_maneuver_s", CalibrationLoop._maneuver)
    calibration_module.gauss_newton_step = timed("update_s", calibration_module.gauss_newton_step)
    calibration_module.rules_update = timed("update_s", calibration_module.rules_update)


def scenario(setup, protocol, deltas, camera, method, tol_mm, tol_deg, label):  # noqa: ANN001, ANN201
    TIMES.clear()
    session = SimulatedSession(setup, deltas, camera)
    start = time.perf_counter()
    protocol = protocol.with_tolerance(Tolerance(tol_mm, tol_deg))
    source = RigMeasurement.of_session(session, setup.needle_length_m * 1e3, OpenCVSegmenter())
    result = CalibrationLoop(setup, protocol, source, LoopSettings(method, 8)).run()
    wall = time.perf_counter() - start
    physical = session.truth()
    true = PlaneAnalyzer(setup, protocol.maneuver, software=result.software).measure(physical)
    names = setup.instrument_parameters
    return {
        "scenario": label,
        "robot": setup.name,
        "method": method,
        "tolerance": [tol_mm, tol_deg],
        "perturbation": {
            setup.display(n): round(v / user_scale(setup.model, n), 4) for n, v in deltas.items()
        },
        "converged": result.converged,
        "maneuvers": result.maneuvers,
        "final_measured": {
            p: [round(e.position_error_mm, 4), round(e.deviation_deg, 4)]
            for p, e in result.final.items()
        },
        "final_true": {
            p: [round(m.position_mm, 4), round(m.deviation_deg, 4)] for p, m in true.items()
        },
        "parameter_error": {
            setup.display(n): round(
                (result.software.values[n] - physical.values[n]) / user_scale(physical, n), 4
            )
            for n in names
        },
        "wall_s": round(wall, 2),
        "time_s": {k: round(v, 2) for k, v in TIMES.items()},
    }


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args()
    camera = CameraSettings(1600, 1200, 0.04) if args.quick else CameraSettings()
    seeds = [1, 2] if args.quick else [1, 2, 3]
    instrument()
    runs = []
    for robot in ("eye5dof", "vs060"):
        setup = resolve_robot(robot, default_registry().robots)
        protocol = build_protocol(analyse(setup))
        for seed in seeds:
            deltas = random_assembly(setup, seed)
            for method in ("gauss-newton", "rules"):
                runs.append(
                    scenario(setup, protocol, deltas, camera, method, 0.5, 1.0, f"seed {seed}")
                )
            runs.append(
                scenario(
                    setup, protocol, deltas, camera, "gauss-newton", 0.05, 0.1, f"seed {seed} tight"
                )
            )
        if robot == "eye5dof":
            paper = parse_perturbation(setup, "d5=2.65,o2=-1.8,l2=-1.42")
            for method in ("gauss-newton", "rules"):
                runs.append(
                    scenario(setup, protocol, paper, camera, method, 0.5, 1.0, "paper corrections")
                )
            o1 = parse_perturbation(setup, "o1=2.0")
            runs.append(
                scenario(
                    setup,
                    protocol,
                    o1,
                    camera,
                    "gauss-newton",
                    0.5,
                    1.0,
                    "o1 +2 mm (not instrument)",
                )
            )
    print(
        json.dumps(
            {
                "python": platform.python_version(),
                "camera": dataclasses.asdict(camera),
                "runs": runs,
            },
            indent=1,
        )
    )


if __name__ == "__main__":
    main()
