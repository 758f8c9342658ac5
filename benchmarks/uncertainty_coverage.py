"""Coverage of the uncertainty budget in simulation with known truth (issue 32). Prints JSON.

    python benchmarks/uncertainty_coverage.py [--seeds 100] [--batch 10] [--workers 2]
        [--robots eye5dof vs060] [--states calibrated nominal] [--width 1006 --height 759
        --pixel-size-mm 0.064] [--samples-per-cycle 24] [--views 10] [--rows]

For every robot, state and seed, and each plane: the physical robot is a random instrument
assembly (``random_assembly(setup, seed)``, every instrument parameter within +-3 mm or deg),
the simulated camera's noise and lighting are seeded by the seed, and the software commands
one pivot maneuver (``calibrated``: the software holds the physical values, a true pivot, as
the verifying maneuver of a converged loop; ``nominal``: the nominal software, the needle does
not pivot about one point). The seeds go in batches of ``--batch`` (10 seeds, both planes: 20
maneuvers); for every batch each plane's camera is **calibrated afresh** from newly rendered
boards (:mod:`coverage_cameras`) and the batch is measured through that camera file, and
again with the calibration's pixel size typed by hand (:mod:`coverage_maneuvers`). The truth
is the exact geometry of the same maneuver. A maneuver is covered when
``|measured - true| <= U`` (k = 2), for the RCM distance and the deviation each.

The prediction before moving (:mod:`rcmcal.uncertainty.predict`, from the maneuver's own
line noise, frames and amplitude) is set against the measured ``u_mm``: the median ratio and
the share within 30 %. Batches run in ``--workers`` processes (2 at most).
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from coverage_maneuvers import batch_rows  # noqa: E402
from coverage_summary import summary  # noqa: E402

from rcmcal.sim.looks import LOOKS  # noqa: E402

MAX_WORKERS = 2


def tasks(args: argparse.Namespace) -> list[dict]:
    """One task per robot, state and batch of seeds."""
    camera = {"width": args.width, "height": args.height, "pixel_size_mm": args.pixel_size_mm}
    seeds = list(range(args.first_seed, args.first_seed + args.seeds))
    out = []
    for b in range(0, len(seeds), args.batch):  # interleaved: any run of batches is balanced
        for state in args.states:
            for robot in args.robots:
                out.append(
                    {
                        "robot": robot,
                        "state": state,
                        "seeds": seeds[b : b + args.batch],
                        "batch": len(out) + 1,
                        "camera": camera,
                        "samples": args.samples_per_cycle,
                        "views": args.views,
                        "look": args.looks[len(out) % len(args.looks)],
                    }
                )
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10, help="seeds per robot and state")
    parser.add_argument("--first-seed", type=int, default=1)
    parser.add_argument("--batch", type=int, default=10, help="seeds per camera calibration")
    parser.add_argument("--workers", type=int, default=MAX_WORKERS)
    parser.add_argument("--width", type=int, default=1006)
    parser.add_argument("--height", type=int, default=759)
    parser.add_argument("--pixel-size-mm", type=float, default=0.064)
    parser.add_argument("--samples-per-cycle", type=int, default=24)
    parser.add_argument("--views", type=int, default=10, help="board views per calibration")
    parser.add_argument("--robots", nargs="+", default=["eye5dof", "vs060"])
    parser.add_argument(
        "--states", nargs="+", default=["calibrated", "nominal"], choices=["nominal", "calibrated"]
    )
    parser.add_argument(
        "--looks",
        nargs="+",
        default=["default"],
        choices=sorted(LOOKS),
        help="the batches' looks, in turn (a lab's lighting)",
    )
    parser.add_argument("--partial", help="write each batch's rows to this file as it ends")
    parser.add_argument("--summarise", metavar="PARTIAL", help="only the figures of a --partial")
    parser.add_argument("--rows", action="store_true", help="print every maneuver's row too")
    args = parser.parse_args()
    if args.summarise:  # the figures of a --partial file (a run cut short, or to re-read)
        with open(args.summarise) as f:
            rows = [r for line in f if line.strip() for r in json.loads(line)]
        print(json.dumps({"from": args.summarise, "k": 2, **summary(rows)}, indent=1))
        return
    if not 1 <= args.workers <= MAX_WORKERS or args.batch < 1 or args.seeds < 1:
        parser.error(f"--workers 1..{MAX_WORKERS}, --batch and --seeds at least 1")
    start = time.perf_counter()
    work = tasks(args)
    partial = open(args.partial, "w") if args.partial else None  # noqa: SIM115
    parts = []
    with multiprocessing.Pool(args.workers) as pool:
        for part in pool.imap_unordered(batch_rows, work, chunksize=1):
            parts.append(part)
            if partial is not None:  # each batch's rows as it ends, one JSON line each
                partial.write(json.dumps(part) + "\n")
                partial.flush()
    if partial is not None:
        partial.close()
    rows = sorted((r for part in parts for r in part), key=lambda r: (r["batch"], r["seed"]))
    doc = {
        "command": " ".join(["python", "benchmarks/uncertainty_coverage.py", *sys.argv[1:]]),
        "robots": args.robots,
        "states": args.states,
        "seeds": [args.first_seed, args.first_seed + args.seeds - 1],
        "batches": len(work),
        "looks": args.looks,
        "camera": {
            "width": args.width,
            "height": args.height,
            "pixel_size_mm": args.pixel_size_mm,
            "views_per_calibration": args.views,
        },
        "k": 2,
        **summary(rows),
        "wall_s": time.perf_counter() - start,
        "workers": args.workers,
    }
    if args.rows:
        doc["rows"] = rows
    print(json.dumps(doc, indent=1))


if __name__ == "__main__":
    main()
