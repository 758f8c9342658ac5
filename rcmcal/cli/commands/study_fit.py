"""``rcmcal study-fit-model``: the fast measurement model's per-plane bias and noise, fitted
from the residuals of rendered and measured maneuvers (or of a previous fit's residuals)."""

from __future__ import annotations

import argparse
import functools
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from rcmcal.cli.commands.study_setup import (
    render_segmenter,
    study_config,
    study_executor,
    warm_worker,
)
from rcmcal.cli.progress import Progress

if TYPE_CHECKING:
    from rcmcal.study.runner import StudyConfig


def run_fit_model(args: argparse.Namespace) -> int:
    from rcmcal.cli.output import print_json
    from rcmcal.files import atomic_write_text
    from rcmcal.study.fit import fit_fast_model, read_residuals, write_residuals
    from rcmcal.study.runner import render_residuals

    config, setup = study_config(args, "render")
    if args.from_residuals:
        residuals = read_residuals(Path(args.from_residuals))
    else:
        task = functools.partial(render_residuals, segmenter=render_segmenter(config))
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
        from rcmcal.cli.commands.history_args import offline_provenance

        prov = offline_provenance(args, [], [], mode="simulation")
        print_json({**document, "output": args.output, "provenance": prov})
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
    executor = study_executor(args)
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
