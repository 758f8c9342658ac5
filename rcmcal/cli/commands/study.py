"""``rcmcal study`` (Monte-Carlo tolerance study on Dask) and ``rcmcal study-fit-model``
(fit the fast measurement model's constants from rendered frames): their arguments, and the
study's run. ``--replay`` is :mod:`~rcmcal.cli.commands.study_replay`'s, the fit
:mod:`~rcmcal.cli.commands.study_fit`'s; both share :mod:`~rcmcal.cli.commands.study_setup`."""

from __future__ import annotations

import argparse
import array
import functools
import time
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from rcmcal.cli.commands import argtypes
from rcmcal.cli.commands.common import DEFAULT_SEGMENTER
from rcmcal.cli.commands.study_fit import run_fit_model
from rcmcal.cli.commands.study_replay import run_replay
from rcmcal.cli.commands.study_setup import (
    render_segmenter,
    resume_settings,
    study_config,
    warm_worker,
)
from rcmcal.cli.commands.study_setup import study_executor as _executor
from rcmcal.cli.progress import Progress
from rcmcal.errors import RcmcalError

if TYPE_CHECKING:  # the study (Dask, Pinocchio) is imported when a command runs
    from rcmcal.robot.setup import RobotSetup
    from rcmcal.study.executor import Executor
    from rcmcal.study.runner import StudyConfig
    from rcmcal.study.store import ResultStore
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


def run_study(args: argparse.Namespace) -> int:
    if args.replay is not None:
        return run_replay(args)
    from rcmcal.cli.output import print_json
    from rcmcal.cli.preflight import passed
    from rcmcal.documents import to_json_text
    from rcmcal.files import atomic_write_text
    from rcmcal.study.fast_model import load_fast_model
    from rcmcal.study.report import write_report
    from rcmcal.study.store import ResultStore
    from rcmcal.study.summary import summarise

    store = ResultStore(args.output)
    _check_study_folder(args, store)
    fast = load_fast_model(args.fast_model).to_document() if args.model == "fast" else None
    config, setup = study_config(args, args.model, fast)  # bad tolerances fail here
    segmenter = render_segmenter(config)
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
        from rcmcal.cli.commands.history_args import offline_provenance

        first = {"first_seed": args.seed}
        document["provenance"] = offline_provenance(args, [], [], first, mode="simulation")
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
        "settings": resume_settings(config),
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
    from rcmcal.files import atomic_write_text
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
    causes = doc.get("failure_causes") or {}
    named = [
        f"{source} {c['samples']} ({100 * c['share']:.1f} %"
        + (f", most {next(iter(c['parameters']))}" if c["parameters"] else "")
        + ")"
        for source, c in causes.items()
        if c["samples"]
    ]
    if named:
        share = doc.get("failure_share") or 0.0
        print(f"failure share {100 * share:.1f} %, caused by: {', '.join(named)}")
    if doc["sensitivity"] and any(doc["failures"].values()):  # nothing to attribute otherwise
        top = doc["sensitivity"][0]
        print(f"drives failures most: {top['parameter']} (index {top['failure_index']:.2f})")
    print(f"rows: {doc['samples_csv']}\nreport: {doc['report']}")


def _f(value: float | None) -> str:
    return "-" if value is None else f"{value:.3f}"
