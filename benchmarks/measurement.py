"""Measurement at its floor (issue 22): decode floor, ``evaluate`` on 1 and 2 cores, study
workers. Prints one JSON document.

    python benchmarks/measurement.py [--frames 48] [--short 12] [--runs 3] [--quality 92]
        [--study-samples 100 1100] [--study-runs 1] [--no-study | --only-study]

One pivot maneuver (+-6 deg, 4024 x 3036) is rendered once, tinted to colour (the backlight's
B, G, R = 0.86, 0.96, 1.0) and written as JPEG files (OpenCV, ``--quality``): a folder of
``--frames`` frames and one of ``--short`` (every k-th frame of the same maneuver). Every timed
command runs in a fresh process through ``taskset``, wall clock (``perf_counter`` around the
subprocess), runs alternating:

- ``decode_floor_ms``: per frame, reading the file and ``cv2.imdecode(..., IMREAD_GRAYSCALE)``
  (luma alone) on one core (``taskset -c 0``), in a loop over the long folder's files, best
  run (``decode_floor_cpu_ms``: its CPU time); ``decode_colour_ms``: ``IMREAD_COLOR``.
- ``evaluate_1core_ms`` / ``evaluate_2core_ms``: ``rcmcal evaluate DIR --workers 1`` under
  ``taskset -c 0``, and ``--workers 2`` under ``taskset -c 0,1``: per frame beyond start-up,
  (t(long) - t(short)) / (frames - short), the median over runs of each folder's time.
  ``ratio_1core_to_floor`` and ``speedup_2_over_1`` follow; ``evaluate_1core_cpu_ms`` and
  ``ratio_1core_to_floor_cpu``: the same from CPU time (user + system), which a loaded
  machine disturbs less than the wall clock.
- ``study``: ``rcmcal study eye5dof --samples N --workers W`` under ``taskset -c 0,1`` for
  the two ``--study-samples`` sizes: the marginal rate (calibrations per second between them)
  at workers 1 and 2, and their ratio (from the median run of each size, and from the
  fastest: a run that another program slowed is not the study's);
  ``cpu_ms_per_sample_workers_W``: the marginal CPU time (user + system of the command and
  its reaped worker processes) per sample, which the load disturbs less. ``--only-study``
  runs this part alone.

The machine may be shared: the load average (``os.getloadavg``) before and after is reported,
and so are the spread of the runs (``*_runs_s``).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
W, H, PX_M = 4024, 3036, 0.016e-3
TINT_BGR = (0.86, 0.96, 1.0)
DECODE = (
    "import sys, time, cv2, numpy as np, pathlib\n"
    "cv2.setNumThreads(1)\n"
    "files = sorted(pathlib.Path(sys.argv[1]).iterdir()); flag = int(sys.argv[2])\n"
    "best, cpu = 1e9, 1e9\n"
    "for _ in range(int(sys.argv[3])):\n"
    "    t, c = time.perf_counter(), time.process_time()\n"
    "    for f in files: cv2.imdecode(np.fromfile(str(f), np.uint8), flag)\n"
    "    best = min(best, (time.perf_counter() - t) / len(files))\n"
    "    cpu = min(cpu, (time.process_time() - c) / len(files))\n"
    "print(best * 1e3, cpu * 1e3)\n"
)


def _env() -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    return env


def _timed(cmd: list[str], cores: str) -> tuple[float, float]:
    """Wall seconds of ``cmd`` run under ``taskset -c cores``, and its CPU seconds (user +
    system of the reaped child processes: the worker processes' share only where reaped)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    subprocess.run(["taskset", "-c", cores, *cmd], check=True, env=_env(), capture_output=True)
    wall = time.perf_counter() - t
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def _write_frames(folder: Path, frames: list[np.ndarray], quality: int) -> None:
    folder.mkdir()
    tint = np.array(TINT_BGR, np.float32)
    for i, f in enumerate(frames):
        colour = np.clip(f[:, :, None].astype(np.float32) * tint, 0, 255).astype(np.uint8)
        ok, buf = cv2.imencode(".jpg", colour, [cv2.IMWRITE_JPEG_QUALITY, quality])
        assert ok
        (folder / f"frame_{i:04d}.jpg").write_bytes(buf.tobytes())


def _decode(folder: Path, flag: int, runs: int) -> tuple[float, float]:
    """Per-frame wall and CPU ms of reading and decoding the folder's files (best run)."""
    out = subprocess.run(
        ["taskset", "-c", "0", sys.executable, "-c", DECODE, str(folder), str(flag), str(runs)],
        check=True,
        env=_env(),
        capture_output=True,
        text=True,
    )
    wall, cpu = (float(v) for v in out.stdout.split())
    return round(wall, 2), round(cpu, 2)


def _evaluate(folders: dict[str, Path], counts: dict[str, int], runs: int) -> dict:
    """Per-frame evaluate time beyond start-up, ms, for 1 worker on 1 core and 2 on 2."""
    setups = {"1core": ("0", "1"), "2core": ("0,1", "2")}
    times: dict[str, dict[str, list[float]]] = {k: {"long": [], "short": []} for k in setups}
    cpu: dict[str, list[float]] = {"long": [], "short": []}
    for _ in range(runs):
        for name, (cores, workers) in setups.items():
            for which in ("short", "long"):
                cmd = [sys.executable, "-m", "rcmcal", "evaluate", str(folders[which])]
                cmd += ["--pixel-size-mm", str(PX_M * 1e3), "--needle-length-mm", "35"]
                cmd += ["--workers", workers, "--json"]
                wall, used = _timed(cmd, cores)
                times[name][which].append(wall)
                if name == "1core":
                    cpu[which].append(used)
    extra = counts["long"] - counts["short"]
    doc = {}
    for name, t in times.items():
        per = (statistics.median(t["long"]) - statistics.median(t["short"])) / extra
        doc[f"evaluate_{name}_ms"] = round(per * 1e3, 2)
        doc[f"evaluate_{name}_runs_s"] = {k: [round(v, 2) for v in vs] for k, vs in t.items()}
    per_cpu = (statistics.median(cpu["long"]) - statistics.median(cpu["short"])) / extra
    doc["evaluate_1core_cpu_ms"] = round(per_cpu * 1e3, 2)
    return doc


def _study(sizes: list[int], runs: int) -> dict:
    """Marginal calibrations per second between two study sizes, workers 1 and 2, and the
    marginal CPU ms per sample (the command and its workers together)."""
    doc: dict = {}
    rates, best = {}, {}
    raw: dict[str, list[float]] = {}
    for workers in (1, 2):
        walls: dict[int, list[float]] = {n: [] for n in sizes}
        cpus: dict[int, list[float]] = {n: [] for n in sizes}
        for _ in range(runs):
            for n in sizes:
                with tempfile.TemporaryDirectory() as tmp:
                    cmd = [sys.executable, "-m", "rcmcal", "study", "eye5dof"]
                    cmd += ["--samples", str(n), "-o", str(Path(tmp) / "s")]
                    cmd += ["--workers", str(workers), "--json"]
                    wall, cpu = _timed(cmd, "0,1")
                    walls[n].append(wall)
                    cpus[n].append(cpu)
        lo, hi = sizes
        dt = statistics.median(walls[hi]) - statistics.median(walls[lo])
        rates[workers] = (hi - lo) / dt
        best[workers] = (hi - lo) / (min(walls[hi]) - min(walls[lo]))
        cpu_s = statistics.median(cpus[hi]) - statistics.median(cpus[lo])
        doc[f"cpu_ms_per_sample_workers_{workers}"] = round(1e3 * cpu_s / (hi - lo), 2)
        raw[f"workers_{workers}"] = [round(v, 2) for n in sizes for v in walls[n]]
    return {
        "marginal_per_s_workers_1": round(rates[1], 1),
        "marginal_per_s_workers_2": round(rates[2], 1),
        "speedup_2_over_1": round(rates[2] / rates[1], 3),
        "speedup_2_over_1_best_runs": round(best[2] / best[1], 3),
        **doc,
        "sizes": sizes,
        "runs_s": raw,
    }


def _only_study(args: argparse.Namespace) -> int:
    load_before = os.getloadavg()
    doc = {"study": _study(args.study_samples, args.study_runs)}
    doc["load_average_before_after"] = [round(load_before[0], 2), round(os.getloadavg()[0], 2)]
    print(json.dumps(doc, indent=2))
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=48)
    ap.add_argument("--short", type=int, default=12)
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--quality", type=int, default=92)
    ap.add_argument("--study-samples", type=int, nargs=2, default=[100, 1100])
    ap.add_argument("--study-runs", type=int, default=1)
    which = ap.add_mutually_exclusive_group()
    which.add_argument("--no-study", action="store_true")
    which.add_argument("--only-study", action="store_true")
    args = ap.parse_args(argv)
    if args.only_study:
        return _only_study(args)
    from rcmcal.sim.maneuver import render_plane_maneuver, stage_maneuver

    load_before = os.getloadavg()
    m = stage_maneuver(needle_angle=np.pi, lateral_offset=0.7e-3, cycles=1, frames=args.frames)
    frames, _, _ = render_plane_maneuver(m, PX_M, W, H, seed=2)
    step = max(1, args.frames // args.short)
    doc: dict = {"image": f"{W}x{H} colour JPEG q{args.quality}", "frames": args.frames}
    with tempfile.TemporaryDirectory() as tmp:
        folders = {"long": Path(tmp) / "long", "short": Path(tmp) / "short"}
        _write_frames(folders["long"], list(frames), args.quality)
        _write_frames(folders["short"], list(frames[::step]), args.quality)
        counts = {"long": len(frames), "short": len(frames[::step])}
        del frames
        floor, floor_cpu = _decode(folders["long"], cv2.IMREAD_GRAYSCALE, args.runs)
        doc["decode_floor_ms"], doc["decode_floor_cpu_ms"] = floor, floor_cpu
        doc["decode_colour_ms"] = _decode(folders["long"], cv2.IMREAD_COLOR, args.runs)[0]
        doc.update(_evaluate(folders, counts, args.runs))
    doc["ratio_1core_to_floor"] = round(doc["evaluate_1core_ms"] / floor, 3)
    doc["ratio_1core_to_floor_cpu"] = round(doc["evaluate_1core_cpu_ms"] / floor_cpu, 3)
    doc["speedup_2_over_1"] = round(doc["evaluate_1core_ms"] / doc["evaluate_2core_ms"], 3)
    if not args.no_study:
        doc["study"] = _study(args.study_samples, args.study_runs)
    doc["load_average_before_after"] = [round(load_before[0], 2), round(os.getloadavg()[0], 2)]
    print(json.dumps(doc, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
