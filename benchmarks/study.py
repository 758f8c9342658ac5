"""``rcmcal study`` figures. Prints one JSON document.

- ``--speed``: fast-model calibrations per second on one core (in process, after warm-up);
  then one vs two embedded workers on the same study (``--samples`` seeds, ``--repeat``
  times, alternating): the fixed start-up (cluster start, the workers' warm-up: context and
  first nominal maneuvers, in parallel), the sampling wall time and the speedup without and
  with the start-up, CPU seconds per sample in the workers and in the client, and the load
  average (``os.getloadavg``) before and after each run. ``ceiling``: the same ratio for two
  plain Python loops on this machine at that moment (what two workers can reach here at
  best, whatever the study does).
- ``--memory``: the client's peak memory for studies of ``--memory-samples`` sizes, each in
  a fresh process (tracemalloc peak from after the imports, and peak RSS from
  ``resource.getrusage``, the client and its worker processes). ``--memory-mode synthetic``
  (default) runs the whole ``rcmcal study`` command with the calibration swapped for a
  synthetic row (a real row, re-drawn per seed): the client's path as it is (executor,
  store, summary, report) at 20,000 rows in a minute; ``real`` runs real calibrations. Each
  size also gives the summary and report's own peak, columnar (now) and from row dicts (the
  implementation before, ``tests/study_reference.py``).
- ``--agreement``: fast vs render success rate on the same assemblies. Fits the fast model for
  a camera from rendered frames (``rcmcal study-fit-model``), runs the same N seeds with
  ``--model render`` and ``--model fast``, and compares the success rates (two-proportion z,
  and the per-seed agreement).

Run: ``python benchmarks/study.py --speed --samples 800 --repeat 3``, ``python
benchmarks/study.py --memory --memory-samples 1000,5000,20000`` (``--memory-mode real
--memory-samples 1000,2000``), and ``python benchmarks/study.py --agreement --samples 50
--width 503 --height 380 --pixel-size-mm 0.128`` (a low-resolution camera with the same field
of view as the paper's: 64 mm x 49 mm).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from rcmcal.study.runner import StudyConfig

ROOT = Path(__file__).resolve().parents[1]
#: A pure-Python loop for the machine's two-process ceiling: iterations in ``seconds``.
LOOP = (
    "import time, sys\n"
    "end = time.process_time() + float(sys.argv[1]); n = 0\n"
    "start = time.perf_counter()\n"
    "while time.process_time() < end:\n"
    "    sum(i * i for i in range(1000)); n += 1\n"
    "print(n / (time.perf_counter() - start))\n"
)


def _rcmcal(*argv: str) -> dict:
    done = subprocess.run(
        [sys.executable, "-m", "rcmcal", *argv, "--json"], capture_output=True, text=True
    )
    if done.returncode not in (0, 1):
        raise SystemExit(f"rcmcal {' '.join(argv)} failed: {done.stderr.strip()[-400:]}")
    return json.loads(done.stdout)


def _config(robot: str) -> StudyConfig:
    from rcmcal.plugin.manager import default_registry
    from rcmcal.study.fast_model import load_fast_model
    from rcmcal.study.runner import StudyConfig, build_protocol
    from rcmcal.study.tolerances import default_tolerances, to_document

    protocol, setup = build_protocol(robot, None, 0.5, 1.0, default_registry().robots)
    return StudyConfig(
        robot, setup.spec.urdf, protocol, to_document(default_tolerances(setup)), "fast",
        load_fast_model().to_document(),
    )  # fmt: skip


def _load() -> list[float]:
    return [round(v, 2) for v in os.getloadavg()]


def per_core(config, samples: int) -> dict:  # noqa: ANN001
    """Fast calibrations per second in this process (one core), after a warm-up sample."""
    from rcmcal.study.runner import run_sample

    run_sample(config, 10**6)  # warm-up: context and the nominal maneuvers
    cpu, start = time.process_time(), time.perf_counter()
    for seed in range(samples):
        run_sample(config, seed)
    wall, cpu = time.perf_counter() - start, time.process_time() - cpu
    return {"samples": samples, "per_s_wall": samples / wall, "per_s_cpu": samples / cpu}


def ceiling(seconds: float = 3.0) -> dict:
    """Two plain Python processes vs one, now: their summed loop rate over one's."""

    def run(k: int) -> list[float]:
        procs = [
            subprocess.Popen([sys.executable, "-c", LOOP, str(seconds)], stdout=subprocess.PIPE)
            for _ in range(k)
        ]
        return [float(p.communicate()[0]) for p in procs]

    one = run(1)[0]
    two = sum(run(2))
    return {"one_process_loops_per_s": one, "two_processes_over_one": two / one}


def study_run(config, workers: int, samples: int) -> dict:  # noqa: ANN001
    """One embedded study of seeds 0..samples-1 on ``workers`` worker processes, rows to a
    temporary store, as ``rcmcal study`` runs it; its times (s) and CPU (s per sample)."""
    from rcmcal.cli.commands.study_setup import warm_worker
    from rcmcal.study.executor import Executor
    from rcmcal.study.runner import run_chunk
    from rcmcal.study.store import ResultStore

    load_before = _load()
    with tempfile.TemporaryDirectory() as tmp:
        executor = Executor(workers=workers)
        try:
            warm = executor.warm_up(warm_worker, config, 0)
            worker_cpu = executor.client.run(time.process_time)
            client_cpu, start = time.process_time(), time.perf_counter()
            store = ResultStore(tmp)
            for rows in executor.map_chunks(run_chunk, config, list(range(samples))):
                store.append(rows)
            store.close()
            sampling = time.perf_counter() - start
            client_cpu = time.process_time() - client_cpu
            after = executor.client.run(time.process_time)
            worker_cpu = sum(after[k] - worker_cpu[k] for k in after)
        finally:
            executor.close()
        columns = store.read_columns()
        successes = int(np.nansum(columns.column("success")))
        maneuvers = float(np.nansum(columns.column("maneuvers_xz")))
    return {
        "workers": workers,
        "cluster_start_s": executor.startup_s,
        "warm_up_s": executor.warm_up_s,
        "warm_up_per_worker": [
            {
                "context_s": w["context_s"],
                "first_sample_s": w["first_sample_s"],
                "OMP_NUM_THREADS": w["OMP_NUM_THREADS"],
                "OPENBLAS_NUM_THREADS": w["OPENBLAS_NUM_THREADS"],
            }
            for w in warm.values()
        ],  # fmt: skip
        "sampling_wall_s": sampling,
        "samples_per_s": samples / sampling,
        "worker_cpu_ms_per_sample": 1e3 * worker_cpu / samples,
        "cores_busy": worker_cpu / sampling,  # the workers' CPU over the wall: <= workers
        "client_cpu_ms_per_sample": 1e3 * client_cpu / samples,
        "load_before_after": [load_before, _load()],
        "successes": successes,
        "maneuvers_xz_total": maneuvers,
    }


def _stats(values: list[float]) -> dict:
    return {"best": min(values), "median": statistics.median(values), "all": values}


def scaling(config, samples: int, repeat: int) -> dict:  # noqa: ANN001
    """One vs two workers on the same study, ``repeat`` times alternating."""
    runs: dict[int, list[dict]] = {1: [], 2: []}
    for _ in range(repeat):
        for workers in (1, 2):
            runs[workers].append(study_run(config, workers, samples))
    same = {
        (r["successes"], r["maneuvers_xz_total"]) for rs in runs.values() for r in rs
    }  # the same study whatever the workers
    fixed = {w: [r["cluster_start_s"] + r["warm_up_s"] for r in rs] for w, rs in runs.items()}
    wall = {w: [r["sampling_wall_s"] for r in rs] for w, rs in runs.items()}
    total = {w: [f + s for f, s in zip(fixed[w], wall[w])] for w in runs}
    return {
        "samples": samples,
        "same_rows_every_run": len(same) == 1,
        "sampling_wall_s": {f"{w}_worker": _stats(v) for w, v in wall.items()},
        "fixed_start_up_s": {f"{w}_worker": _stats(v) for w, v in fixed.items()},
        "speedup_sampling": {
            "best_vs_best": min(wall[1]) / min(wall[2]),
            "median_of_paired": statistics.median(a / b for a, b in zip(wall[1], wall[2])),
        },
        "speedup_with_start_up": {
            "best_vs_best": min(total[1]) / min(total[2]),
            "median_of_paired": statistics.median(a / b for a, b in zip(total[1], total[2])),
        },
        "worker_cpu_ms_per_sample": {
            f"{w}_worker": _stats([r["worker_cpu_ms_per_sample"] for r in rs])
            for w, rs in runs.items()
        },
        # the speedup the cores the workers got explain (1 on a machine of idle cores)
        "cores_busy": {
            f"{w}_worker": _stats([r["cores_busy"] for r in rs]) for w, rs in runs.items()
        },
        "runs": runs,
    }


def speed(samples: int, repeat: int, robot: str) -> dict:
    load = _load()
    start = time.perf_counter()
    config = _config(robot)
    protocol_s = time.perf_counter() - start  # the client's analysis of the robot
    return {
        "load_at_start": load,
        "cores": os.cpu_count(),
        "ceiling_before": ceiling(),
        "client_protocol_analysis_s": protocol_s,
        "fast_calibrations_per_core": per_core(config, min(samples, 200)),
        "scaling": scaling(config, samples, repeat),
        "ceiling_after": ceiling(),
        "load_at_end": _load(),
    }


# -- memory ------------------------------------------------------------------------------


def synthetic_chunk(config, seeds: list[int], segmenter=None) -> list[dict]:  # noqa: ANN001
    """Rows shaped as real ones (a real row of this worker, kept), re-drawn per seed: every
    numeric cell redrawn, 15 % failures (pickled by value to the workers: this is
    ``__main__``); ``segmenter``, the command's for the render model, goes unused."""
    import numpy as np  # noqa: F811 - runs on a worker

    from rcmcal.study import runner

    template = getattr(runner, "_benchmark_template", None)
    if template is None:
        template = runner.run_sample(config, 10**6)
        runner._benchmark_template = template
    rows = []
    for seed in seeds:
        rng = np.random.default_rng(seed)
        row = dict(template, seed=seed)
        fail = rng.random() < 0.15
        cause = str(rng.choice(["diverged", "iteration_limit", "false_convergence"]))
        row.update(success=int(not fail), converged=int(not fail), cause=cause if fail else "none")
        row["stop_reason"] = f"{template['stop_reason']} ({seed})"
        for k, v in template.items():
            if k.startswith(("true_", "drawn_", "elapsed")):
                row[k] = float(v) * float(rng.normal(1, 0.5)) + float(rng.normal(0, 0.01))
            elif k.startswith("maneuvers_"):
                row[k] = int(rng.integers(1, 5))
        rows.append(row)
    return rows


def memory_child(n: int, mode: str, robot: str) -> dict:
    """One study of ``n`` samples in this fresh process: peak memory of the client."""
    import rcmcal.study.report
    import rcmcal.study.summary
    from rcmcal.cli.main import main
    from rcmcal.study import runner
    from rcmcal.study.store import ResultStore

    if mode == "synthetic":
        runner.run_chunk = synthetic_chunk  # the command imports it when it runs
    sys.path.insert(0, str(ROOT))
    from tests import study_reference as reference

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "s"
        tracemalloc.start()
        start, stdout = time.perf_counter(), sys.stdout
        sys.stdout = open(os.devnull, "w")  # noqa: SIM115
        try:
            code = main(["study", robot, "--samples", str(n), "-o", str(out), "--json"])
        finally:
            sys.stdout.close()
            sys.stdout = stdout
        wall = time.perf_counter() - start
        command_peak = tracemalloc.get_traced_memory()[1]
        rss_self = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
        rss_workers = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss * 1024
        store, meta = ResultStore(out), ResultStore(out).read_meta()
        planes = list(json.loads((out / "summary.json").read_text())["maneuvers"])
        peaks = {}
        for name in ("columnar", "row_dicts"):
            tracemalloc.reset_peak()
            base = tracemalloc.get_traced_memory()[0]
            if name == "columnar":
                rows = store.read_columns(range(n))
                summary = rcmcal.study.summary.summarise(rows, planes, 0.5, 1.0)
                page = rcmcal.study.report.render_report(meta, summary, rows)
            else:
                rows = sorted(store.iter_rows(), key=lambda r: r["seed"])
                summary = reference.summarise(rows, planes, 0.5, 1.0)
                page = reference.render_report(meta, summary, rows)
            peaks[name] = (tracemalloc.get_traced_memory()[1] - base) / 2**20
            del rows, summary, page
        tracemalloc.stop()
        csv_mib = store.samples_path.stat().st_size / 2**20
    return {
        "samples": n,
        "mode": mode,
        "exit": code,
        "wall_s": wall,
        "samples_csv_mib": csv_mib,
        "client_tracemalloc_peak_mib": command_peak / 2**20,
        "client_peak_rss_mib": rss_self / 2**20,
        "worker_peak_rss_mib": rss_workers / 2**20,
        "summary_and_report_peak_mib": peaks,
        "load": _load(),
    }


def memory(sizes: list[int], mode: str, robot: str) -> dict:
    """:func:`memory_child` for each size, each in a fresh process."""
    out = []
    for n in sizes:
        done = subprocess.run(
            [sys.executable, __file__, "--memory-child", str(n), "--memory-mode", mode,
             "--robot", robot],
            capture_output=True, text=True, cwd=ROOT,
        )  # fmt: skip
        if done.returncode:
            raise SystemExit(f"memory child {n} failed: {done.stderr.strip()[-600:]}")
        out.append(json.loads(done.stdout))
    return {"runs": out}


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
    parser.add_argument("--memory", action="store_true")
    parser.add_argument("--agreement", action="store_true")
    parser.add_argument("--samples", type=int, default=50)
    parser.add_argument("--repeat", type=int, default=2, help="--speed: runs of each")
    parser.add_argument("--fit-samples", type=int, default=15)
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--width", type=int, default=503)
    parser.add_argument("--height", type=int, default=380)
    parser.add_argument("--pixel-size-mm", type=float, default=0.128)
    parser.add_argument("--tolerance-mm", type=float, default=0.5)
    parser.add_argument("--tolerance-deg", type=float, default=1.0)
    parser.add_argument("--fast-model", help="fitted constants (default: fit them now)")
    parser.add_argument("--memory-samples", default="1000,5000,20000", help="study sizes")
    parser.add_argument("--memory-mode", choices=("synthetic", "real"), default="synthetic")
    parser.add_argument("--memory-child", type=int, help=argparse.SUPPRESS)
    parser.add_argument("--render-from", help="reuse this render study directory")
    parser.add_argument("--keep", help="copy the studies' directories here")
    args = parser.parse_args()
    if args.memory_child:
        print(json.dumps(memory_child(args.memory_child, args.memory_mode, args.robot)))
        return
    doc: dict = {
        "machine": platform.processor() or platform.machine(),
        "python": sys.version.split()[0],
    }
    if args.speed or not (args.agreement or args.memory):
        doc["speed"] = speed(args.samples, args.repeat, args.robot)
    if args.memory:
        sizes = [int(v) for v in args.memory_samples.split(",")]
        doc["memory"] = memory(sizes, args.memory_mode, args.robot)
    if args.agreement:
        doc["agreement"] = agreement(args)
    print(json.dumps(doc, indent=2))


if __name__ == "__main__":
    main()
