"""Coverage of the uncertainty budget in simulation with known truth (issue 32). Prints JSON.

    python benchmarks/uncertainty_coverage.py [--seeds 10] [--width 1006 --height 759
        --pixel-size-mm 0.064] [--samples-per-cycle 24] [--robots eye5dof vs060]

For every robot, seed and plane: the physical robot is a random instrument assembly
(``random_assembly(setup, seed)``, every instrument parameter within +-3 mm or deg), the
simulated camera's noise and lighting are seeded by the seed, and the nominal software model
commands one pivot maneuver (``--states nominal``: the nominal software, so the needle does not
pivot about one point; ``calibrated``: the software holds the physical values, as the
verifying maneuver of a converged loop does). The cameras' frames are measured (OpenCV segmenter, the
estimator, the budget of :mod:`rcmcal.vision.measurement_budget`); the truth is the exact
geometry of the same maneuver of the physical robot (``GeometricMeasurement``). A maneuver is
covered when ``|measured - true| <= U`` (k = 2), for the RCM distance and the deviation each,
and ``covered_both`` when for both.

The camera is the simulator's own pixel size (exact), so the budget holds the line fit and the
segmentation bias; the intrinsics and a hand-given pixel size are not exercised here, and the
camera is not recalibrated per batch (the issue's fuller protocol; not done yet). The
prediction before moving (:mod:`rcmcal.uncertainty.predict`, from the maneuver's own measured
line noise, frames and amplitude) is set against the measured ``u_mm``: the median ratio
and the share within 30 %.
"""

from __future__ import annotations

import argparse
import json
import time

from rcmcal.analysis.analyzer import AnalysisSettings, analyse
from rcmcal.analysis.protocol import build_protocol
from rcmcal.calibration import GeometricMeasurement
from rcmcal.calibration.loop import CalibrationLoop
from rcmcal.drivers.rig_session import RigMeasurement
from rcmcal.plugin.manager import default_registry
from rcmcal.robot.resolve import resolve_robot
from rcmcal.sim.scene import CameraSettings
from rcmcal.sim.world import SimulatedSession, random_assembly
from rcmcal.uncertainty.predict import predict_camera


def maneuvers(
    robot: str, seeds: range, camera: CameraSettings, samples: int, state: str
) -> list[dict]:
    registry = default_registry()
    setup = resolve_robot(robot, registry.robots)
    protocol = build_protocol(analyse(setup, AnalysisSettings(samples_per_cycle=samples)))
    segmenter = registry.segmenter("opencv").factory()
    rows = []
    for seed in seeds:
        deltas = random_assembly(setup, seed)
        physical = setup.model.with_deltas(deltas)
        looks = CameraSettings(**{**camera.__dict__, "look_seed": seed})
        session = SimulatedSession(setup, deltas, looks)
        source = RigMeasurement.of_session(session, setup.needle_length_m * 1e3, segmenter)
        truth = GeometricMeasurement(setup, physical)
        loop = CalibrationLoop(setup, protocol, source, progress=lambda _: None)
        if state == "calibrated":  # the software knows the physical robot: a true pivot
            loop.software = physical
        for plane in loop.plane_order:
            m = loop.measure(plane)
            t = truth.measure(plane, loop._maneuver(plane))
            u = m.evaluation["uncertainty"]
            ev = m.evaluation
            noise_px = ev["line_residual_rms_mm"] / ev["pixel_size_mm"]
            predicted = predict_camera(
                ev["pixel_size_mm"],
                ev["frames_used"],
                protocol.maneuver.amplitude_deg,
                ev["shoulder_to_rcm_mm"],
                noise_px,
            )
            err_mm = m.evaluation["rcm_to_tip_mm"] - t.rcm_to_tip_mm
            err_deg = m.evaluation["deviation_deg"] - t.deviation_deg
            rows.append(
                {
                    "robot": robot,
                    "state": state,
                    "seed": seed,
                    "plane": plane,
                    "error_mm": err_mm,
                    "error_deg": err_deg,
                    "U_mm": u["U_mm"],
                    "u_mm": u["u_mm"],
                    "predicted_u_mm": predicted.u_mm,
                    "U_deg": u["U_deg"],
                    "covered_mm": abs(err_mm) <= u["U_mm"],
                    "covered_deg": abs(err_deg) <= u["U_deg"],
                }
            )
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--first-seed", type=int, default=1)
    parser.add_argument("--width", type=int, default=1006)
    parser.add_argument("--height", type=int, default=759)
    parser.add_argument("--pixel-size-mm", type=float, default=0.064)
    parser.add_argument("--samples-per-cycle", type=int, default=24)
    parser.add_argument("--robots", nargs="+", default=["eye5dof", "vs060"])
    parser.add_argument(
        "--states", nargs="+", default=["nominal", "calibrated"], choices=["nominal", "calibrated"]
    )
    args = parser.parse_args()
    camera = CameraSettings(width=args.width, height=args.height, pixel_size_mm=args.pixel_size_mm)
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    start = time.perf_counter()
    rows = [
        r
        for state in args.states
        for robot in args.robots
        for r in maneuvers(robot, seeds, camera, args.samples_per_cycle, state)
    ]
    n = len(rows)

    def share(key: str, subset: list[dict] | None = None) -> float:
        subset = rows if subset is None else subset
        return sum(bool(r[key]) for r in subset) / max(len(subset), 1)

    by_state = {
        state: {
            "maneuvers": len(part),
            "coverage_mm": share("covered_mm", part),
            "coverage_deg": share("covered_deg", part),
        }
        for state in args.states
        for part in [[r for r in rows if r["state"] == state]]
    }

    print(
        json.dumps(
            {
                "maneuvers": n,
                "robots": args.robots,
                "seeds": [seeds.start, seeds.stop - 1],
                "camera": {
                    "width": args.width,
                    "height": args.height,
                    "pixel_size_mm": args.pixel_size_mm,
                },
                "k": 2,
                "coverage_mm": share("covered_mm"),
                "coverage_deg": share("covered_deg"),
                "coverage_both": sum(r["covered_mm"] and r["covered_deg"] for r in rows) / n,
                "by_state": by_state,
                "predicted_over_measured_u_mm": sorted(
                    r["predicted_u_mm"] / r["u_mm"] for r in rows
                )[n // 2],
                "prediction_within_30_percent": sum(
                    abs(r["predicted_u_mm"] / r["u_mm"] - 1) <= 0.3 for r in rows
                )
                / n,
                "wall_s": time.perf_counter() - start,
                "rows": rows,
            },
            indent=1,
        )
    )


if __name__ == "__main__":
    main()
