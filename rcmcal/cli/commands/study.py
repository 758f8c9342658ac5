"""``rcmcal study`` (Monte-Carlo tolerance study on Dask) and ``rcmcal study-fit-model``
(fit the fast measurement model's constants from rendered frames)."""

from __future__ import annotations

import argparse
import array
import functools
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from rcmcal.cli.commands import argtypes
from rcmcal.cli.commands.common import DEFAULT_SEGMENTER
from rcmcal.cli.commands.robot_args import RegisteredRobots
from rcmcal.cli.progress import Progress
from rcmcal.errors import RcmcalError

if TYPE_CHECKING:  # the study (Dask, Pinocchio) is imported when a command runs
    from rcmcal.robot.setup import RobotSetup
    from rcmcal.study.executor import Executor
    from rcmcal.study.runner import StudyConfig
    from rcmcal.study.store import ResultStore
    from rcmcal.study.tolerances import ParameterTolerance
    from rcmcal.vision.segment import Segmenter

MODEL_CHOICES = ("fast", "render")


def _loop_arguments(parser: argparse.ArgumentParser) -> None:
    from rcmcal.calibration.safety import MAX_STEP_DEG, MAX_STEP_MM
    from rcmcal.calibration.update import METHODS

    parser.add_argument("robot", metavar="ROBOT", help="registered robot name or URDF path")
    parser.add_argument("--protocol", metavar="FILE", help="protocol file (default: analyse now)")
    parser.add_argument(
        "--tolerances",
        metavar="TOL.yaml",
        help="per-parameter error distributions, mm or deg (default: instrument uniform +-2, "
        "named arm parameters normal sigma 0.05; docs/study.md)",
    )
    parser.add_argument("--method", choices=METHODS, default="gauss-newton", help="update method")
    parser.add_argument(
        "--tolerance-mm", type=argtypes.tolerance_mm, default=0.5, help="position tolerance (0.5)"
    )
    parser.add_argument(
        "--tolerance-deg",
        type=argtypes.tolerance_deg,
        default=1.0,
        help="deviation tolerance (1.0)",
    )
    parser.add_argument(
        "--max-iterations", type=argtypes.count, default=6, help="updates per plane at most (6)"
    )
    parser.add_argument(
        "--max-step-mm", type=argtypes.positive, default=MAX_STEP_MM, help="update bound (mm)"
    )
    parser.add_argument(
        "--max-step-deg", type=argtypes.positive, default=MAX_STEP_DEG, help="update bound (deg)"
    )
    parser.add_argument("--width", type=argtypes.count, default=4024, help="render: px (4024)")
    parser.add_argument("--height", type=argtypes.count, default=3036, help="render: px (3036)")
    parser.add_argument(
        "--pixel-size-mm", type=argtypes.positive, default=0.016, help="render: mm/px (0.016)"
    )
    parser.add_argument(
        "--segmenter",
        default=DEFAULT_SEGMENTER,
        type=argtypes.plugin_name,
        help=f"render: segmenter ({DEFAULT_SEGMENTER})",
    )
    parser.add_argument("--seed", type=argtypes.seed, default=0, help="first sample's seed (0)")
    where = parser.add_mutually_exclusive_group()
    where.add_argument(
        "--workers", type=argtypes.workers, default=1, help="embedded LocalCluster processes (1)"
    )
    where.add_argument("--scheduler", metavar="ADDRESS", help="existing Dask scheduler")


def register(sub: argparse._SubParsersAction) -> None:
    sub.add_parser(
        "study",
        help="Monte-Carlo tolerance study of the calibration (Dask)",
        description="Calibrate N simulated assemblies drawn from per-parameter tolerances; one "
        "CSV row per sample in -o DIR, a summary (JSON) and an HTML report.",
        configure=_study_arguments,
    )
    sub.add_parser(
        "study-fit-model",
        help="fit the study's fast measurement model from rendered frames",
        description="Render the nominal maneuvers of N seeded assemblies with the given camera, "
        "measure them with the image pipeline and fit per-plane bias and noise.",
        configure=_fit_arguments,
    )


def _study_arguments(st: argparse.ArgumentParser) -> None:
    _loop_arguments(st)
    st.add_argument("--samples", type=argtypes.count, metavar="N", help="assemblies (N >= 1)")
    st.add_argument("-o", "--output", required=True, metavar="STUDY_DIR", help="study directory")
    st.add_argument("--model", choices=MODEL_CHOICES, default="fast", help="measurement (fast)")
    st.add_argument(
        "--fast-model", metavar="MODEL.yaml", help="fast-model constants (default: shipped)"
    )
    st.add_argument("--resume", action="store_true", help="continue the study in STUDY_DIR")
    st.add_argument(
        "--replay",
        type=argtypes.seed,
        metavar="SEED",
        help="re-run one sample as `rcmcal calibrate` (rendered frames) with its report",
    )
    st.add_argument("--json", action="store_true", help="print one JSON document")
    st.set_defaults(func=run_study)


def _fit_arguments(fit: argparse.ArgumentParser) -> None:
    _loop_arguments(fit)
    fit.add_argument("--samples", type=argtypes.count, default=20, metavar="N", help="(20)")
    fit.add_argument("-o", "--output", required=True, metavar="MODEL.yaml", help="output file")
    fit.add_argument(
        "--from-residuals",
        metavar="FILE.csv",
        help="refit from the residuals a previous fit wrote (MODEL.residuals.csv), no rendering",
    )
    fit.add_argument("--json", action="store_true", help="print one JSON document")
    fit.set_defaults(func=run_fit_model)


# -- shared --------------------------------------------------------------------------------


def _config(
    args: argparse.Namespace, model: str, fast_model: Any = None
) -> tuple[StudyConfig, RobotSetup]:
    from rcmcal.study.runner import StudyConfig, build_protocol
    from rcmcal.study.tolerances import default_tolerances, load_tolerances, to_document

    protocol, setup = build_protocol(
        args.robot, args.protocol, args.tolerance_mm, args.tolerance_deg, RegisteredRobots()
    )
    tolerances = (
        load_tolerances(setup, args.tolerances) if args.tolerances else default_tolerances(setup)
    )
    config = StudyConfig(
        robot=args.robot,
        urdf=setup.spec.urdf,
        protocol=protocol,
        tolerances=to_document(tolerances),
        model=model,
        fast_model=fast_model,
        method=args.method,
        tolerance_mm=args.tolerance_mm,
        tolerance_deg=args.tolerance_deg,
        max_iterations=args.max_iterations,
        max_step_mm=args.max_step_mm,
        max_step_deg=args.max_step_deg,
        width=args.width,
        height=args.height,
        pixel_size_mm=args.pixel_size_mm,
        segmenter=args.segmenter,
    )
    return config, setup


def _settings(config: StudyConfig) -> dict[str, Any]:
    """What a resumed study must share (besides robot and protocol)."""
    return {
        "model": config.model,
        "method": config.method,
        "tolerance": {"position_mm": config.tolerance_mm, "deviation_deg": config.tolerance_deg},
        "max_iterations": config.max_iterations,
        "max_step": {"mm": config.max_step_mm, "deg": config.max_step_deg},
        "camera": {
            "width": config.width,
            "height": config.height,
            "pixel_size_mm": config.pixel_size_mm,
            "segmenter": config.segmenter,
        },
        "fast_model": config.fast_model,
        "tolerances": config.tolerances,
    }


def _executor(args: argparse.Namespace) -> Executor:
    from rcmcal.study.executor import Executor

    return Executor(workers=args.workers, address=args.scheduler)


# -- study ---------------------------------------------------------------------------------


def run_study(args: argparse.Namespace) -> int:
    if args.replay is not None:
        return run_replay(args)
    from rcmcal.cli.preflight import passed
    from rcmcal.io import atomic_write_text, print_json, to_json_text
    from rcmcal.study.fast_model import load_fast_model
    from rcmcal.study.report import write_report
    from rcmcal.study.store import ResultStore
    from rcmcal.study.summary import summarise

    store = ResultStore(args.output)
    _check_study_folder(args, store)
    fast = load_fast_model(args.fast_model).to_document() if args.model == "fast" else None
    config, setup = _config(args, args.model, fast)  # bad tolerances fail here
    segmenter = _segmenter(config)
    meta, done = _check_store(args, store, config, setup)  # a foreign folder: before the cluster
    executor = _executor(args)  # an unreachable scheduler fails here, before any sample
    passed()  # held warnings print now, later ones at once
    try:
        seeds = _start_store(args, store, config, meta, done)
        wall_s = _run_samples(args, store, executor, config, seeds, segmenter)
    finally:
        executor.close()
    columns = store.read_columns(range(args.seed, args.seed + args.samples))  # seed order
    planes = [s["plane"] for s in config.protocol["steps"]]
    summary = summarise(columns, planes, args.tolerance_mm, args.tolerance_deg)
    out = Path(args.output)
    document = {
        "robot": setup.name,
        "model": args.model,
        **summary,
        "run": {
            "samples": len(seeds),
            "wall_s": wall_s,
            "samples_per_s": len(seeds) / max(wall_s, 1e-9),
        },
        "samples_csv": str(store.samples_path),
        "report": str(out / "report.html"),
        "summary_json": str(out / "summary.json"),
    }
    atomic_write_text(out / "summary.json", to_json_text(document))
    write_report(out / "report.html", meta, summary, columns)
    if args.json:
        print_json(document)
    else:
        print_summary(document)
    return 0


def _check_study_folder(args: argparse.Namespace, store: ResultStore) -> None:
    """Refuse, before anything runs: no sample count, a file as the folder, a study there
    without --resume, --resume without a study, an unreachable scheduler (in seconds)."""
    if args.samples is None:
        raise RcmcalError("--samples N is required (N >= 1 assemblies)")
    if Path(args.output).exists() and not Path(args.output).is_dir():
        raise RcmcalError(f"-o {args.output} is a file; give a study directory")
    if store.exists() and not args.resume:
        raise RcmcalError(
            f"{args.output} already holds a study; add --resume to continue it or give a new -o"
        )
    if not store.exists() and store.samples_path.exists():
        raise RcmcalError(
            f"{args.output} holds a {store.samples_path.name} but no {store.meta_path.name}: "
            "not a study of rcmcal; give a new -o directory"
        )
    if args.resume and not store.exists():
        raise RcmcalError(f"--resume: {args.output} holds no study (no {store.meta_path.name})")
    from rcmcal.cli.preflight import check_writable

    check_writable([("-o", args.output)])
    if args.scheduler:
        from rcmcal.study.executor import probe_scheduler

        probe_scheduler(args.scheduler)


def _check_store(
    args: argparse.Namespace, store: ResultStore, config: StudyConfig, setup: RobotSetup
) -> tuple[dict, set[int]]:
    """The study's metadata, and (resuming) the seeds already done, once the folder is found to
    hold this study (robot, protocol, settings, the table's header): nothing is written."""
    from rcmcal.study.runner import protocol_digest, sample_columns

    meta = {
        "robot": setup.name,
        "robot_argument": args.robot,
        "urdf_checksum": setup.model.checksum,
        "protocol_digest": protocol_digest(config.protocol),
        "first_seed": args.seed,
        "settings": _settings(config),
        "tolerances": config.tolerances,
    }
    done: set[int] = set()
    columns = sample_columns(config)
    if args.resume:
        store.check_resume(meta, columns)
        done = store.done_seeds()
    store.check_header(columns)
    return meta, done


def _start_store(
    args: argparse.Namespace, store: ResultStore, config: StudyConfig, meta: dict, done: set[int]
) -> Sequence[int]:
    """Write the study's metadata and protocol; the seeds still to run."""
    from rcmcal.io import atomic_write_text
    from rcmcal.study.runner import dump_protocol

    meta["samples"] = args.samples
    store.write_meta(meta)
    atomic_write_text(Path(args.output) / "protocol.yaml", dump_protocol(config.protocol))
    todo = array.array(
        "q", (s for s in range(args.seed, args.seed + args.samples) if s not in done)
    )
    return todo  # 8 bytes a seed


def _run_samples(
    args: argparse.Namespace,
    store: ResultStore,
    executor: Executor,
    config: StudyConfig,
    seeds: Sequence[int],
    segmenter: Segmenter | None,
) -> float:
    """Run ``seeds`` on the executor, each row on disk as it finishes; the wall time, s."""
    from rcmcal.study.runner import run_chunk

    task = functools.partial(run_chunk, segmenter=segmenter)
    progress = Progress.of(args)
    tick = progress.counter("study", "sample")
    done = args.samples - len(seeds)
    started = time.monotonic()
    try:
        if len(seeds):
            executor.warm_up(warm_worker, config, int(seeds[0]))
        for rows in executor.map_chunks(task, config, seeds):
            store.append(rows)
            done += len(rows)
            tick(done, args.samples)
    finally:
        store.close()
        progress.close()
    return time.monotonic() - started


def _segmenter(config: StudyConfig) -> Segmenter | None:
    """The ``render`` model's segmenter, resolved here once (an unknown or unavailable backend
    fails before the cluster starts); the ``fast`` model measures no frames."""
    from rcmcal.plugin.resolve import make_segmenter

    return make_segmenter(config.segmenter) if config.model == "render" else None


def warm_worker(config: StudyConfig, seed: int | None = None) -> dict[str, Any]:
    """A worker's fixed costs, paid once before its first chunk (all workers at once): one
    thread for OpenCV (the render model's pipeline; BLAS and OpenMP are at one thread from the
    nanny's environment), the study's context, and, with ``seed``, one fast sample thrown
    away, which solves the nominal maneuvers every sample starts with. Seconds of each, and
    the thread settings found."""
    import os

    from rcmcal.study.runner import load_context, run_sample

    found = {k: os.environ.get(k) for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS")}
    if config.model == "render":
        import cv2

        cv2.setNumThreads(1)
        found["cv2_threads"] = cv2.getNumThreads()
    started = time.perf_counter()
    load_context(config)
    context_s = time.perf_counter() - started
    if seed is not None and config.model == "fast":
        run_sample(config, seed)  # its row is dropped; seed runs again, to the same row
    return {
        "context_s": context_s,
        "first_sample_s": time.perf_counter() - started - context_s,
        "pid": os.getpid(),
        **found,
    }


def print_summary(doc: dict[str, Any]) -> None:
    from rcmcal.cli.commands.common import print_table

    low, high = doc["success_ci"]
    print(
        f"{doc['robot']}: {doc['successes']}/{doc['samples']} calibrated within tolerance "
        f"({100 * doc['success_rate']:.1f} %, 95 % CI {100 * low:.1f}-{100 * high:.1f} %)"
    )
    rows = [
        [
            p,
            f"{m['mean']:.2f}" if m["mean"] is not None else "-",
            m["max"] if m["max"] is not None else "-",
            _f(doc["residual"][p]["position_mm_p95"]),
            _f(doc["residual"][p]["deviation_deg_p95"]),
        ]
        for p, m in doc["maneuvers"].items()
    ]
    print()
    print_table(["plane", "maneuvers mean", "max", "|pos| p95 mm", "|dev| p95 deg"], rows)
    failures = ", ".join(f"{c} {n}" for c, n in doc["failures"].items() if n) or "none"
    print(f"\nfailures: {failures}")
    if doc["sensitivity"] and any(doc["failures"].values()):  # nothing to attribute otherwise
        top = doc["sensitivity"][0]
        print(f"drives failures most: {top['parameter']} (index {top['failure_index']:.2f})")
    print(f"rows: {doc['samples_csv']}\nreport: {doc['report']}")


def _f(value: float | None) -> str:
    return "-" if value is None else f"{value:.3f}"


def run_replay(args: argparse.Namespace) -> int:
    """``--replay SEED``: the sample as a normal ``rcmcal calibrate`` run, with its report."""
    from rcmcal.cli.main import main
    from rcmcal.study.store import ResultStore
    from rcmcal.study.tolerances import draw_assembly

    store = ResultStore(args.output)
    out = Path(args.output)
    protocol_file = out / "protocol.yaml"
    if store.exists() and protocol_file.is_file():
        tolerances, loop = _replay_settings_of_study(args, store, protocol_file)
        protocol = ["--protocol", str(protocol_file)]
    else:
        tolerances, loop = _replay_settings_of_args(args)
        protocol = ["--protocol", args.protocol] if args.protocol else []
    assembly = draw_assembly(tolerances, args.replay)
    seed = args.replay
    argv = [
        "calibrate",
        args.robot,
        *protocol,
        "--perturb",
        assembly.perturb_text(),
        "--noise-seed",
        str(seed),
        *loop,
        "-o",
        str(out / f"replay_{seed}.urdf"),
        "--report",
        str(out / f"replay_{seed}.html"),
    ] + (["--json"] if args.json else [])
    if not args.json:
        print(f"replaying sample {seed}: rcmcal {' '.join(argv)}", file=sys.stderr)
    return main(argv)


def _replay_settings_of_study(
    args: argparse.Namespace, store: ResultStore, protocol_file: Path
) -> tuple[list[ParameterTolerance], list[str]]:
    """The tolerances and ``calibrate`` loop flags of the study in ``store``."""
    from rcmcal.study.runner import build_protocol
    from rcmcal.study.tolerances import parse_tolerances

    meta = store.read_meta()
    settings = meta["settings"]
    _, setup = build_protocol(args.robot, str(protocol_file), 0.5, 1.0, RegisteredRobots())
    if setup.model.checksum != meta["urdf_checksum"]:
        raise RcmcalError(f"--replay: {args.output} is a study of robot {meta['robot']}")
    tolerances = parse_tolerances(setup, settings["tolerances"], str(store.meta_path))
    camera, tol = settings["camera"], settings["tolerance"]
    loop = [
        "--method", settings["method"],
        "--tolerance-mm", str(tol["position_mm"]),
        "--tolerance-deg", str(tol["deviation_deg"]),
        "--max-iterations", str(settings["max_iterations"]),
        "--max-step-mm", str(settings["max_step"]["mm"]),
        "--max-step-deg", str(settings["max_step"]["deg"]),
        "--width", str(camera["width"]),
        "--height", str(camera["height"]),
        "--pixel-size-mm", str(camera["pixel_size_mm"]),
        "--segmenter", camera["segmenter"],
    ]  # fmt: skip
    return tolerances, loop


def _replay_settings_of_args(
    args: argparse.Namespace,
) -> tuple[list[ParameterTolerance], list[str]]:
    """The tolerances and ``calibrate`` loop flags of the command line (no study yet)."""
    from rcmcal.study.runner import build_protocol
    from rcmcal.study.tolerances import default_tolerances, load_tolerances

    _, setup = build_protocol(
        args.robot, args.protocol, args.tolerance_mm, args.tolerance_deg, RegisteredRobots()
    )
    tolerances = (
        load_tolerances(setup, args.tolerances) if args.tolerances else default_tolerances(setup)
    )
    loop = [
        "--method", args.method,
        "--tolerance-mm", str(args.tolerance_mm),
        "--tolerance-deg", str(args.tolerance_deg),
        "--max-iterations", str(args.max_iterations),
        "--max-step-mm", str(args.max_step_mm),
        "--max-step-deg", str(args.max_step_deg),
        "--width", str(args.width),
        "--height", str(args.height),
        "--pixel-size-mm", str(args.pixel_size_mm),
        "--segmenter", args.segmenter,
    ]  # fmt: skip
    return tolerances, loop


# -- fit-model -----------------------------------------------------------------------------


def run_fit_model(args: argparse.Namespace) -> int:
    from rcmcal.io import atomic_write_text, print_json
    from rcmcal.study.fit import fit_fast_model, read_residuals, write_residuals
    from rcmcal.study.runner import render_residuals

    config, setup = _config(args, "render")
    if args.from_residuals:
        residuals = read_residuals(Path(args.from_residuals))
    else:
        task = functools.partial(render_residuals, segmenter=_segmenter(config))
        residuals = _render_residuals(args, config, task)
    camera = {"width": args.width, "height": args.height, "pixel_size_mm": args.pixel_size_mm}
    seeds = sorted({int(r["seed"]) for r in residuals if "seed" in r})
    fit = {
        "robot": setup.name,
        "samples": len(seeds) if args.from_residuals else args.samples,
        "first_seed": seeds[0] if args.from_residuals and seeds else args.seed,
        "segmenter": args.segmenter,
        "command": "rcmcal study-fit-model " + " ".join(sys.argv[2:]) if sys.argv[1:2] else "",
    }
    model = fit_fast_model(residuals, camera, fit, setup.rcm_distance_m * 1e3)
    if not args.from_residuals:
        write_residuals(Path(args.output).with_suffix(".residuals.csv"), residuals)
    import yaml

    document = model.to_document()
    atomic_write_text(args.output, yaml.safe_dump(document, sort_keys=False))
    if args.json:
        print_json({**document, "output": args.output})
    else:
        for plane, n in document["planes"].items():
            print(
                f"plane {plane}: position bias {n['position_bias_mm']:+.4f} mm, sigma "
                f"{n['position_sigma_mm']:.4f} mm; deviation bias {n['deviation_bias_deg']:+.4f} "
                f"deg, sigma {n['deviation_sigma_deg']:.4f} deg"
            )
        print(f"wrote {args.output}")
    return 0


def _render_residuals(
    args: argparse.Namespace,
    config: StudyConfig,
    function: Callable[[StudyConfig, list[int]], list[dict[str, Any]]],
) -> list[dict[str, Any]]:
    executor = _executor(args)
    progress = Progress.of(args)
    try:
        seeds = list(range(args.seed, args.seed + args.samples))
        tick = progress.counter("residuals", "sample")
        executor.warm_up(warm_worker, config)  # one OpenCV thread per worker process
        residuals = []
        for done, rows in enumerate(executor.map_chunks(function, config, seeds, chunk=1), 1):
            residuals.extend(rows)
            tick(done, len(seeds))
    finally:
        progress.close()
        executor.close()
    return residuals
