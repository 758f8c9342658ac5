"""The history's costs: what recording a run adds to ``calibrate``, and how long ``verify``
takes against a ``calibrate`` of the same simulated robot. Prints one JSON document.

Run: ``python benchmarks/history.py [--repeats 3] [--full-size]``.

- ``recording_s``: in a fresh process that has already loaded what a ``calibrate`` run has
  (numpy, Pinocchio, OpenCV, matplotlib, the loop), the wall time of recording one run
  (importing SQLAlchemy, opening the store, checking its schema revision, one transaction),
  wall and CPU: into an existing SQLite store, and into a new one (created and stamped). Its
  floor, measured in the same process: the same record written with the standard library's
  ``sqlite3`` (no SQLAlchemy).
- ``verify_vs_calibrate``: wall and CPU time of ``rcmcal calibrate eye5dof`` and of ``rcmcal
  verify eye5dof --urdf CALIBRATED.urdf`` on the same seeds, alternated, each a fresh process;
  the minimum over the repeats (the machine may be shared) and their ratio.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SMALL = ["--width", "640", "--height", "480", "--pixel-size-mm", "0.1"]

RECORDING = r"""
import json, sqlite3, sys, time
import numpy, pinocchio, cv2, matplotlib, yaml
import rcmcal.calibration.loop, rcmcal.cli.commands.calibrate
from rcmcal.cli.commands.history_args import record_run
from rcmcal.history.location import resolve_location
from rcmcal.history.provenance import provenance
from rcmcal.history.record import RunRecord, rcm_result

prov = provenance(["calibrate", "eye5dof"], "simulation")
results = {p: rcm_result(0.01, 0.02, {"rcm_to_tip_std_mm": 0.001, "deviation_std_deg": 0.03},
                         0.5, 1.0) for p in ("xz", "xy")}
record = RunRecord("calibrate", prov, "eye5dof", None, None, "within", results)
start, cpu = time.perf_counter(), time.process_time()
assert record_run(resolve_location(sys.argv[1]), record) is not None
took, took_cpu = time.perf_counter() - start, time.process_time() - cpu
start = time.perf_counter()
with sqlite3.connect(sys.argv[2]) as db:
    db.execute("CREATE TABLE IF NOT EXISTS runs (id INTEGER PRIMARY KEY, doc TEXT)")
    db.execute("INSERT INTO runs (doc) VALUES (?)", (json.dumps(record.run_row()),))
floor = time.perf_counter() - start
print(json.dumps({"recording_s": took, "recording_cpu_s": took_cpu, "floor_s": floor}))
"""


def _recording(folder: Path, repeats: int) -> dict:
    existing, new, floor, cpu = [], [], [], {"existing": [], "new": []}
    store = folder / "existing.sqlite"
    for index in range(repeats + 1):
        done = subprocess.run(
            [sys.executable, "-c", RECORDING, str(store), str(folder / "floor.sqlite")],
            capture_output=True, text=True, check=True,
        )  # fmt: skip
        found = json.loads(done.stdout)
        (new if index == 0 else existing).append(found["recording_s"])
        cpu["new" if index == 0 else "existing"].append(found["recording_cpu_s"])
        floor.append(found["floor_s"])
    for index in range(repeats):
        fresh = folder / f"new{index}.sqlite"
        done = subprocess.run(
            [sys.executable, "-c", RECORDING, str(fresh), str(folder / "floor.sqlite")],
            capture_output=True, text=True, check=True,
        )  # fmt: skip
        new.append(json.loads(done.stdout)["recording_s"])
        cpu["new"].append(json.loads(done.stdout)["recording_cpu_s"])
    return {
        "existing_store_s": {"min": min(existing), "median": statistics.median(existing)},
        "new_store_s": {"min": min(new), "median": statistics.median(new)},
        "existing_store_cpu_s": min(cpu["existing"]),
        "new_store_cpu_s": min(cpu["new"]),
        "floor_stdlib_sqlite3_s": min(floor),
    }


def _timed(argv: list[str]) -> tuple[float, float, dict]:
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    done = subprocess.run(
        [sys.executable, "-m", "rcmcal", *argv, "--no-history", "--json"],
        capture_output=True, text=True,
    )  # fmt: skip
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    if done.returncode not in (0, 1):
        raise SystemExit(done.stderr)
    return wall, cpu, json.loads(done.stdout)


def _verify_vs_calibrate(folder: Path, repeats: int, size: list[str]) -> dict:
    seeds = ["--assembly-seed", "0", "--noise-seed", "0"]
    urdf = folder / "calibrated.urdf"
    cal, ver = [], []
    maneuvers = {}
    for _ in range(repeats):
        wall, cpu, doc = _timed(["calibrate", "eye5dof", *seeds, *size, "-o", str(urdf)])
        cal.append((wall, cpu))
        maneuvers["calibrate"] = doc["maneuvers"]
        wall, cpu, doc = _timed(["verify", "eye5dof", "--urdf", str(urdf), *seeds, *size])
        ver.append((wall, cpu))
        maneuvers["verify"], maneuvers["verify_verdict"] = doc["maneuvers"], doc["verdict"]
    best = {
        name: {"wall_s": min(w for w, _ in runs), "cpu_s": min(c for _, c in runs)}
        for name, runs in (("calibrate", cal), ("verify", ver))
    }
    return {
        **best,
        "ratio_wall": best["verify"]["wall_s"] / best["calibrate"]["wall_s"],
        "ratio_cpu": best["verify"]["cpu_s"] / best["calibrate"]["cpu_s"],
        "maneuvers": maneuvers,
        "image_size": "4024 x 3036 (default)" if not size else " ".join(size),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--full-size", action="store_true", help="the default camera size")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        os.environ["RCMCAL_HISTORY"] = str(folder / "unused.sqlite")
        print(
            json.dumps(
                {
                    "python": platform.python_version(),
                    "cpus": os.cpu_count(),
                    "recording": _recording(folder, args.repeats),
                    "verify_vs_calibrate": _verify_vs_calibrate(
                        folder, args.repeats, [] if args.full_size else SMALL
                    ),
                },
                indent=2,
            )
        )


if __name__ == "__main__":
    main()
