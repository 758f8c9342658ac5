"""Tracker benchmark: pivot calibration speed, the tracker-vs-camera agreement, and the loop
through the sim tracker at several noise levels. Prints one JSON document.

    python benchmarks/tracker.py            # everything (~1 minute)
    python benchmarks/tracker.py --quick    # the pivot timings and the agreement only

- ``pivot``: ``pivot_calibration`` on 1,000 noisy poses (0.1 mm), least squares and RANSAC
  (10 % outliers moved by 5 mm, 200 samples), median of ``--repeats`` runs (ms); and reading the
  same poses from a folder of 4x4 matrix files, an NDI CSV and a PLUS .mha (ms).
- ``agreement``: the noise-free sim tracker (one pose per commanded sample) against the exact
  camera geometry (``GeometricMeasurement``) on eye5dof, per perturbation and plane: the
  largest differences (mm, deg).
- ``loop``: ``CalibrationLoop`` with the sim tracker at 0.1 mm / 0.05 deg and at 0.3 mm /
  0.15 deg (2 % dropped frames) over ``--seeds`` noise seeds, eye5dof with the paper's
  corrections and vs060 with a random assembly: maneuvers per plane and the true residual (mm).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tests.tracking.synthetic import (  # noqa: E402
    pivot_poses,
    write_matrix_folder,
    write_ndi_csv,
    write_plus,
)

PERTURBATIONS = ("d5=1.5,o2=-1.0", "d5=2.65,o2=-1.8,l2=-1.42")


def _median_ms(run: Callable[[], object], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        run()
        times.append(1e3 * (time.perf_counter() - start))
    return round(statistics.median(times), 3)


def pivot_timings(repeats: int) -> dict:
    from rcmcal.tracking.pivot import pivot_calibration
    from rcmcal.tracking.pose_files import read_poses
    from rcmcal.tracking.poses import series_of

    poses = pivot_poses(1000, noise_mm=0.1, seed=1)
    rng = np.random.default_rng(2)
    planted = rng.choice(1000, 100, replace=False)
    shift = rng.normal(size=(100, 3))
    poses[planted, :3, 3] += 5.0 * shift / np.linalg.norm(shift, axis=1, keepdims=True)
    series = series_of(poses)
    found = pivot_calibration(series, "ransac", 1.0)
    result = {
        "poses": 1000,
        "lsq_ms": _median_ms(lambda: pivot_calibration(series), repeats),
        "ransac_ms": _median_ms(lambda: pivot_calibration(series, "ransac", 1.0), repeats),
        "ransac_outliers_found": len(found.outliers),
        "ransac_outliers_right": sorted(o["index"] for o in found.outliers) == sorted(planted),
    }
    with tempfile.TemporaryDirectory() as tmp:
        folder = write_matrix_folder(Path(tmp) / "m", poses)
        csv = write_ndi_csv(Path(tmp) / "p.csv", poses)
        mha = write_plus(Path(tmp) / "p.mha", poses)
        for key, path in (
            ("read_matrix_folder_ms", folder),
            ("read_csv_ms", csv),
            ("read_mha_ms", mha),
        ):
            result[key] = _median_ms(lambda p=path: read_poses([p]), max(1, repeats // 4))
    return result


def agreement() -> dict:
    from rcmcal.calibration.measure import GeometricMeasurement
    from rcmcal.calibration.tracked import TrackerMeasurement
    from rcmcal.cli.commands.robot_args import robot_setup
    from rcmcal.sim.drivers import SimRobotDriver
    from rcmcal.sim.tracker import SimTracker

    setup = robot_setup("eye5dof")
    rows = {}
    for perturb in PERTURBATIONS:
        robot = SimRobotDriver(setup, perturb)
        tracked = TrackerMeasurement(
            robot, SimTracker(setup, robot, noise_mm=0.0, noise_deg=0.0, oversample=1)
        )
        camera = GeometricMeasurement(setup, robot.physical)
        for spec in setup.plane_specs:
            m = setup.controller().maneuver(spec.name, np.array(spec.normal))
            t, c = tracked.measure(spec.name, m), camera.measure(spec.name, m)
            rows[f"{perturb} {spec.name}"] = {
                "camera_mm": c.rcm_to_tip_mm,
                "camera_deg": c.deviation_deg,
                "diff_mm": abs(t.rcm_to_tip_mm - c.rcm_to_tip_mm),
                "diff_deg": abs(t.deviation_deg - c.deviation_deg),
            }
    return {
        "cases": rows,
        "max_diff_mm": max(r["diff_mm"] for r in rows.values()),
        "max_diff_deg": max(r["diff_deg"] for r in rows.values()),
    }


def loop(seeds: int) -> dict:
    from rcmcal.analysis.analyzer import analyse
    from rcmcal.analysis.protocol import build_protocol
    from rcmcal.calibration import CalibrationLoop, LoopSettings
    from rcmcal.calibration.tracked import TrackerMeasurement
    from rcmcal.cli.commands.robot_args import robot_setup
    from rcmcal.sim.drivers import SimRobotDriver
    from rcmcal.sim.tracker import SimTracker
    from rcmcal.sim.world import simulation_truth

    out = {}
    for robot_name, perturb in (("eye5dof", PERTURBATIONS[1]), ("vs060", None)):
        setup = robot_setup(robot_name)
        protocol = build_protocol(analyse(setup))
        for noise_mm, noise_deg in ((0.1, 0.05), (0.3, 0.15)):
            runs = []
            for seed in range(seeds):
                robot = SimRobotDriver(setup, perturb, seed=seed)
                tracker = SimTracker(
                    setup, robot, noise_mm, noise_deg, drop_fraction=0.02, seed=seed
                )
                result = CalibrationLoop(
                    setup, protocol, TrackerMeasurement(robot, tracker), LoopSettings()
                ).run()
                truth = simulation_truth(setup, protocol, robot.physical, result.software)
                runs.append(
                    {
                        "converged": result.converged,
                        "maneuvers": result.maneuvers,
                        "true_mm": max(
                            abs(e["position_error_mm"]) for e in truth["true_final"].values()
                        ),
                        "true_deg": max(
                            abs(e["deviation_deg"]) for e in truth["true_final"].values()
                        ),
                    }
                )
            out[f"{robot_name} {noise_mm} mm"] = {
                "converged": sum(r["converged"] for r in runs),
                "runs": len(runs),
                "max_maneuvers_per_plane": max(max(r["maneuvers"].values()) for r in runs),
                "true_mm_median": statistics.median(r["true_mm"] for r in runs),
                "true_mm_max": max(r["true_mm"] for r in runs),
                "within_0.05_mm": sum(r["true_mm"] < 0.05 for r in runs),
                "true_deg_max": max(r["true_deg"] for r in runs),
            }
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--repeats", type=int, default=20)
    parser.add_argument("--seeds", type=int, default=10)
    args = parser.parse_args()
    doc = {"pivot": pivot_timings(args.repeats), "agreement": agreement()}
    if not args.quick:
        doc["loop"] = loop(args.seeds)
    print(json.dumps(doc, indent=2))


if __name__ == "__main__":
    main()
