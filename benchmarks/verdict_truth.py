"""Simulated calibrations' final readings against their truth, and whether U covers it. JSON.

    python benchmarks/verdict_truth.py [--robot eye5dof] [--seeds 1-10] [--width 640]
        [--height 480] [--pixel-size-mm 0.1]

Each seed is one ``rcmcal calibrate ROBOT --assembly-seed SEED`` at the given camera (a
child process, ``--json``): per plane, the verified ``final`` reading minus the simulator's
``simulation.true_final`` (position, mm; deviation, deg), and whether the reading's expanded
uncertainty ``U`` covers that error. Prints the rows and, over them, the RMS error, the share
covered and the median U.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


def seeds_of(text: str) -> list[int]:
    """``"1-10"`` or ``"1,4,7"``: the seeds."""
    if "-" in text:
        first, last = (int(x) for x in text.split("-"))
        return list(range(first, last + 1))
    return [int(x) for x in text.split(",")]


def run_seed(args: argparse.Namespace, seed: int, folder: Path) -> list[dict]:
    """The planes' rows of one seed's calibration."""
    argv = [sys.executable, "-m", "rcmcal", "calibrate", args.robot, "--assembly-seed", str(seed),
            "--width", str(args.width), "--height", str(args.height),
            "--pixel-size-mm", str(args.pixel_size_mm), "-o", str(folder / "out.urdf"), "--json"]  # fmt: skip
    done = subprocess.run(argv, capture_output=True, text=True, cwd=folder)
    if not done.stdout.strip():
        raise SystemExit(f"seed {seed}: {done.stderr.strip()}")
    doc = json.loads(done.stdout)
    rows = []
    for plane, final in doc["final"].items():
        true = doc["simulation"]["true_final"][plane]
        u = final["uncertainty"]
        pos = final["position_error_mm"] - true["position_error_mm"]
        dev = final["deviation_deg"] - true["deviation_deg"]
        rows.append({
            "seed": seed, "plane": plane, "position_error_mm": pos, "deviation_error_deg": dev,
            "U_mm": u["U_mm"], "U_deg": u["U_deg"], "verdict": doc["verdict"],
            "position_covered": abs(pos) <= u["U_mm"], "deviation_covered": abs(dev) <= u["U_deg"],
        })  # fmt: skip
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="eye5dof")
    parser.add_argument("--seeds", default="1-10")
    parser.add_argument("--width", type=int, default=640)
    parser.add_argument("--height", type=int, default=480)
    parser.add_argument("--pixel-size-mm", type=float, default=0.1)
    args = parser.parse_args()
    start = time.perf_counter()
    rows: list[dict] = []
    with tempfile.TemporaryDirectory() as tmp:
        for seed in seeds_of(args.seeds):
            rows.extend(run_seed(args, seed, Path(tmp)))
    pos = np.array([r["position_error_mm"] for r in rows])
    dev = np.array([r["deviation_error_deg"] for r in rows])
    summary = {
        "readings": len(rows),
        "position_rms_mm": float(np.sqrt(np.mean(pos**2))),
        "position_covered": float(np.mean([r["position_covered"] for r in rows])),
        "median_U_mm": float(np.median([r["U_mm"] for r in rows])),
        "deviation_rms_deg": float(np.sqrt(np.mean(dev**2))),
        "deviation_covered": float(np.mean([r["deviation_covered"] for r in rows])),
        "median_U_deg": float(np.median([r["U_deg"] for r in rows])),
    }
    out = {"settings": vars(args), "summary": summary, "rows": rows}
    out["wall_s"] = time.perf_counter() - start
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
