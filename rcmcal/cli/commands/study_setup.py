"""What ``rcmcal study`` and ``rcmcal study-fit-model`` share: the study's configuration from
the command line, the settings a resumed study must match, the Dask executor, the ``render``
model's segmenter and the workers' warm-up."""

from __future__ import annotations

import argparse
import time
from typing import TYPE_CHECKING, Any

from rcmcal.cli.commands.robot_args import RegisteredRobots

if TYPE_CHECKING:  # the study (Dask, Pinocchio) is imported when a command runs
    from rcmcal.robot.setup import RobotSetup
    from rcmcal.study.executor import Executor
    from rcmcal.study.runner import StudyConfig
    from rcmcal.vision.segment import Segmenter


def study_config(
    args: argparse.Namespace, model: str, fast_model: Any = None
) -> tuple[StudyConfig, RobotSetup]:
    """The study's configuration from the loop arguments (``model``: ``fast`` or ``render``;
    ``fast_model``: the fast model's constants as a document), and the robot it studies."""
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


def resume_settings(config: StudyConfig) -> dict[str, Any]:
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


def study_executor(args: argparse.Namespace) -> Executor:
    """The Dask executor of ``--workers`` or ``--scheduler``."""
    from rcmcal.study.executor import Executor

    return Executor(workers=args.workers, address=args.scheduler)


def render_segmenter(config: StudyConfig) -> Segmenter | None:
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
