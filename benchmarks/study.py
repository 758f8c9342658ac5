"""``rcmcal study`` figures. Prints one JSON document.

- ``--speed``: fast-model calibrations per second on one core (in process, after warm-up),
  one vs two embedded workers on the same study (wall time), and the client's peak memory
  (tracemalloc) for a small and a larger study.
- ``--agreement``: fast vs render success rate on the same assemblies. Fits the fast model for
  a camera from rendered frames (``rcmcal study-fit-model``), runs the same N seeds with
  ``--model render`` and ``--model fast``, and compares the success rates (two-proportion z,
  and the per-seed agreement).

Run: ``python benchmarks/study.py --speed`` and ``python benchmarks/study.py --agreement
--samples 50 --width 503 --height 380 --pixel-size-mm 0.128`` (a low-resolution camera with
the same field of view as the paper's: 64 mm x 49 mm).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

import numpy as np


def _rcmcal(*argv: str) -> dict:
    done = subprocess.run(
        [sys.executable, "-m", "rcmcal", *argv, "--json"], capture_output=True, text=True
    )
    if done.returncode not in (0, 1):
        raise SystemExit(f"rcmcal {' '.join(argv)} failed: {done.stderr.strip()[-400:]}")
    return json.loads(done.stdout)


def speed(samples: int, robot: str, memory_samples: list[int]) -> dict:
    from rcmcal.study.fast_model import load_fast_model
    from rcmcal.study.runner import StudyConfig, build_protocol, run_sample
    from rcmcal.study.tolerances import default_tolerances, to_document

    protocol, setup = build_protocol(robot, None, 0.5, 1.0)
    config = StudyConfig(
        robot, protocol, to_document(default_tolerances(setup)), "fast",
        load_fast_model().to_document(),
    )  # fmt: skip
    run_sample(config, 10**6)  # warm-up: context and the nominal maneuvers
    start = time.perf_counter()
    for seed in range(samples):
        run_sample(config, seed)
    per_core = samples / (time.perf_counter() - start)

    walls = {}
    with tempfile.TemporaryDirectory() as tmp:
        for workers in (1, 2):
            out = Path(tmp) / f"w{workers}"
            start = time.perf_counter()
            _rcmcal("study", robot, "--samples", str(samples * 2), "-o", str(out),
                    "--workers", str(workers))  # fmt: skip
            walls[workers] = time.perf_counter() - start
    memory = {}
    from rcmcal.cli import main

    for n in memory_samples:
        with tempfile.TemporaryDirectory() as tmp:
            tracemalloc.start()
            sys.stdout = open(os.devnull, "w")  # noqa: SIM115
            try:
                main(["study", robot, "--samples", str(n), "-o", tmp, "--json"])
            finally:
                sys.stdout = sys.__stdout__
            memory[n] = tracemalloc.get_traced_memory()[1] / 2**20
            tracemalloc.stop()
    return {
        "fast_calibrations_per_s_per_core": per_core,
        "study_wall_s": {"1_worker": walls[1], "2_workers": walls[2]},
        "speedup_2_vs_1": walls[1] / walls[2],
        "client_peak_mib": {str(n): m for n, m in memory.items()},
        "cores": os.cpu_count(),
    }


def agreement(args: argparse.Namespace) -> dict:
    camera = ["--width", str(args.width), "--height", str(args.height),
              "--pixel-size-mm", str(args.pixel_size_mm)]  # fmt: skip
    workers = ["--workers", str(args.workers)]
    loop = ["--tolerance-mm", str(args.tolerance_mm), "--tolerance-deg", str(args.tolerance_deg)]
    with tempfile.TemporaryDirectory() as tmp:
        model = Path(args.fast_model or Path(tmp) / "model.yaml")
        start = time.perf_counter()
        if args.fast_model:
            import yaml

            fitted = yaml.safe_load(model.read_text())
        else:
            fitted = _rcmcal("study-fit-model", args.robot, "--samples", str(args.fit_samples),
                             "--seed", "100000", "-o", str(model), *camera, *workers)  # fmt: skip
        fit_s = time.perf_counter() - start
        start = time.perf_counter()
        if args.render_from:  # a finished render study of the same seeds and settings
            shutil.copytree(args.render_from, Path(tmp) / "render")
            render = json.loads((Path(tmp) / "render" / "summary.json").read_text())
        else:
            render = _rcmcal("study", args.robot, "--samples", str(args.samples), "-o",
                             str(Path(tmp) / "render"), "--model", "render", *camera, *workers, *loop)  # fmt: skip
        render_s = time.perf_counter() - start
        fast = _rcmcal("study", args.robot, "--samples", str(args.samples), "-o",
                       str(Path(tmp) / "fast"), "--model", "fast", "--fast-model", str(model),
                       *camera, *loop)  # fmt: skip
        from rcmcal.study.store import ResultStore

        rows = {
            name: {r["seed"]: r for r in ResultStore(Path(tmp) / name).iter_rows()}
            for name in ("render", "fast")
        }
        if args.keep:
            shutil.copytree(tmp, args.keep, dirs_exist_ok=True)
    by_seed = {name: {s: r["success"] for s, r in rs.items()} for name, rs in rows.items()}
    planes = [
        k[len("maneuvers_") :]
        for k in next(iter(rows["render"].values()))
        if k.startswith("maneuvers_")
    ]
    residual_difference = {
        f"{q}_{p}": float(
            np.mean(
                [
                    abs(r[f"true_{q}_{p}"] - rows["fast"][s][f"true_{q}_{p}"])
                    for s, r in rows["render"].items()
                ]
            )
        )
        for p in planes
        for q in ("position_mm", "deviation_deg")
    }
    same_maneuvers = np.mean(
        [
            all(r[f"maneuvers_{p}"] == rows["fast"][s][f"maneuvers_{p}"] for p in planes)
            for s, r in rows["render"].items()
        ]
    )
    n = args.samples
    p1, p2 = render["success_rate"], fast["success_rate"]
    pooled = (p1 + p2) / 2
    se = math.sqrt(max(pooled * (1 - pooled) * 2 / n, 1e-12))
    same = sum(by_seed["render"][s] == by_seed["fast"].get(s) for s in by_seed["render"])
    return {
        "camera": {"width": args.width, "height": args.height, "pixel_size_mm": args.pixel_size_mm},
        "samples": n,
        "fit": {"samples": args.fit_samples, "planes": fitted["planes"], "wall_s": fit_s},
        "render": {k: render[k] for k in ("success_rate", "success_ci", "maneuvers", "failures")},
        "fast": {k: fast[k] for k in ("success_rate", "success_ci", "maneuvers", "failures")},
        "difference": p1 - p2,
        "z": (p1 - p2) / se,
        "within_monte_carlo_error": abs(p1 - p2) <= 1.96 * se,
        "per_seed_agreement": same / n,
        "per_seed_same_maneuvers": float(same_maneuvers),
        "mean_abs_true_residual_difference": residual_difference,
        "tolerance": {"position_mm": args.tolerance_mm, "deviation_deg": args.tolerance_deg},
        "render_wall_s": render_s,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="eye5dof")
    parser.add_argument("--speed", action="store_true")
    parser.add_argument("--agreement", action="store_true")
    parser.add_argument("--samples", type=int, default=50)
    parser.add_argument("--fit-samples", type=int, default=15)
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--width", type=int, default=503)
    parser.add_argument("--height", type=int, default=380)
    parser.add_argument("--pixel-size-mm", type=float, default=0.128)
    parser.add_argument("--tolerance-mm", type=float, default=0.5)
    parser.add_argument("--tolerance-deg", type=float, default=1.0)
    parser.add_argument("--fast-model", help="fitted constants (default: fit them now)")
    parser.add_argument("--memory-samples", default="200,1000", help="study sizes (comma)")
    parser.add_argument("--render-from", help="reuse this render study directory")
    parser.add_argument("--keep", help="copy the studies' directories here")
    args = parser.parse_args()
    doc: dict = {
        "machine": platform.processor() or platform.machine(),
        "python": sys.version.split()[0],
    }
    if args.speed or not args.agreement:
        sizes = [int(v) for v in args.memory_samples.split(",")]
        doc["speed"] = speed(args.samples, args.robot, sizes)
    if args.agreement:
        doc["agreement"] = agreement(args)
    print(json.dumps(doc, indent=2))


if __name__ == "__main__":
    main()
