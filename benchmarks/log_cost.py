"""What ``calibrate --log`` costs: the same simulated calibration without the log, and with
``--log-frames all``, ``every:4`` and ``none``, side by side. Prints one JSON document.

Run: ``python benchmarks/log_cost.py`` (eye5dof, assembly seed 3, 1000 x 750 px at
0.064 mm/px, 3 repeats), ``--repeats N``, ``--workers 1,2`` (``all`` again with that many
encoding threads), ``--codecs`` (the PNG settings' CPU time and size per frame, on the logged
frames and the webcam frames of tests/data).

Each run is a fresh ``rcmcal calibrate`` process. The variants alternate (the order rotates
each repeat, so none is always first after an idle gap); each variant's figure is the median of
its repeats, and its ratio the median of the per-repeat ratios to the run without the log
beside it. Per run: wall time (s), the child's CPU time (user + system, s: what a machine with
no spare core pays), the machine's 1-minute load average before it; per log: its size, the
frames the cameras delivered and logged (from its ``rcm_estimate`` messages), the file's bytes
per logged frame and the PNGs' mean size. The machine may be shared: ``load_1min`` says how
busy it was.
"""

from __future__ import annotations

import argparse
import glob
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
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
VARIANTS = ("no log", "all", "every:4", "none")
#: ``calibrate`` in a child whose encoding threads are set first (``--workers``).
CHILD = (
    "import sys, rcmcal.ros.frame_encoder as f; f.WORKERS = int(sys.argv.pop(1)); "
    "from rcmcal.cli.main import main; raise SystemExit(main(sys.argv[1:]))"
)


def calibrate_args(options: argparse.Namespace) -> list[str]:
    return [
        "calibrate",
        options.robot,
        "--assembly-seed",
        str(options.assembly_seed),
        "--width",
        str(options.width),
        "--height",
        str(options.height),
        "--pixel-size-mm",
        str(options.pixel_size_mm),
        "--no-history",
        "--json",
    ]


def one_run(variant: str, options: argparse.Namespace, folder: Path) -> dict[str, Any]:
    """One calibration in a fresh process: wall and CPU time, the log's figures."""
    name, _, workers = variant.partition("@w")
    argv = calibrate_args(options)
    log = folder / f"{name.replace(':', '')}.mcap"
    if name != "no log":
        log.unlink(missing_ok=True)
        argv += ["--log", str(log), "--log-frames", name]
    command = [sys.executable, "-m", "rcmcal.cli.main", *argv]
    if workers:
        command = [sys.executable, "-c", CHILD, workers, *argv]
    load = os.getloadavg()[0]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    done = subprocess.run(command, cwd=folder, capture_output=True, text=True, check=False)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode not in (0, 1, 3):
        raise SystemExit(f"{variant}: exit {done.returncode}: {done.stderr.strip()[-400:]}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    run: dict[str, Any] = {"wall_s": wall, "cpu_s": cpu, "load_1min": load}
    if name != "no log":
        run["log"] = log
    return run


def log_figures(log: Path) -> dict[str, Any]:
    """The log's size, frames delivered and logged, bytes per logged frame, PNG mean size."""
    from rcmcal.ros.bags import Bag

    delivered = logged = png = 0
    with Bag(log) as bag:
        estimates = [t for t in bag.topics if t.endswith("/rcm_estimate")]
        for message in bag.messages(estimates):
            doc = json.loads(message.msg.data)
            delivered += int(doc.get("frames_delivered") or 0)
            logged += int(doc.get("frames_logged") or 0)
        images = [t for t in bag.topics if t.endswith("/image/compressed")]
        frames = 0
        for message in bag.messages(images):
            png += len(message.msg.data)
            frames += 1
    size = log.stat().st_size
    return {
        "mcap_bytes": size,
        "frames_delivered": delivered,
        "frames_logged": logged,
        "frames_in_log": frames,
        "bytes_per_logged_frame": size / frames if frames else None,
        "png_bytes_per_frame": png / frames if frames else None,
    }


def codecs(log: Path | None) -> dict[str, Any]:
    """CPU time (ms, the least of 3 passes) and bytes per pixel of each PNG setting."""
    import cv2
    import numpy as np

    from rcmcal.ros.bag_evaluate import bag_frames
    from rcmcal.ros.bags import Bag

    sets: dict[str, list[np.ndarray]] = {}
    if log is not None:
        with Bag(log) as bag:
            topic = next(t for t in bag.topics if t.endswith("/image/compressed"))
            frames = bag_frames(bag, topic)
            sets["simulator"] = [next(frames)[1] for _ in range(12)]
    webcam = sorted(glob.glob(str(ROOT / "tests/data/webcam_bard/*.png")))[:6]
    sets["webcam"] = [cv2.imread(p, cv2.IMREAD_UNCHANGED) for p in webcam]
    huffman, sub = cv2.IMWRITE_PNG_STRATEGY_HUFFMAN_ONLY, cv2.IMWRITE_PNG_FILTER_SUB
    settings = {
        "level 3 (OpenCV's default)": [cv2.IMWRITE_PNG_COMPRESSION, 3],
        "level 1": [cv2.IMWRITE_PNG_COMPRESSION, 1],
        "level 1, Huffman only": [cv2.IMWRITE_PNG_COMPRESSION, 1, cv2.IMWRITE_PNG_STRATEGY, huffman],
        "level 1, Sub filter, Huffman only (the log's)": [
            cv2.IMWRITE_PNG_COMPRESSION, 1, cv2.IMWRITE_PNG_STRATEGY, huffman,
            cv2.IMWRITE_PNG_FILTER, sub,
        ],
        "level 0 (stored), no filter": [
            cv2.IMWRITE_PNG_COMPRESSION, 0, cv2.IMWRITE_PNG_FILTER, cv2.IMWRITE_PNG_FILTER_NONE
        ],
    }  # fmt: skip
    out: dict[str, Any] = {}
    for set_name, frames in sets.items():
        shape = list(frames[0].shape)
        rows = {}
        for label, params in settings.items():
            best, size = float("inf"), 0
            for _ in range(3):
                start, size = time.process_time(), 0
                for frame in frames:
                    size += cv2.imencode(".png", frame, params)[1].size
                best = min(best, (time.process_time() - start) / len(frames))
            pixels = frames[0].size
            rows[label] = {
                "cpu_ms_per_frame": round(best * 1e3, 2),
                "kb_per_frame": round(size / len(frames) / 1e3, 1),
                "bits_per_sample": round(size * 8 / len(frames) / pixels, 2),
            }
        out[set_name] = {"frames": len(frames), "shape": shape, "settings": rows}
    from rcmcal.ros.images import png_bytes

    frame = next(iter(sets.values()))[0]
    decoded = cv2.imdecode(png_bytes(frame), cv2.IMREAD_UNCHANGED)
    out["the log's PNG is lossless"] = bool(np.array_equal(decoded, frame))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--robot", default="eye5dof")
    parser.add_argument("--assembly-seed", type=int, default=3)
    parser.add_argument("--width", type=int, default=1000)
    parser.add_argument("--height", type=int, default=750)
    parser.add_argument("--pixel-size-mm", type=float, default=0.064)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--workers", default="", help="e.g. 1,2: also `all` with these")
    parser.add_argument("--codecs", action="store_true")
    options = parser.parse_args()
    variants = list(VARIANTS)
    variants += [f"all@w{n}" for n in options.workers.split(",") if n.strip()]
    runs: dict[str, list[dict[str, Any]]] = {v: [] for v in variants}
    with tempfile.TemporaryDirectory(prefix="rcmcal-log-cost.") as tmp:
        folder = Path(tmp)
        figures: dict[str, Any] = {}
        for repeat in range(options.repeats):
            shift = repeat % len(variants)
            for variant in variants[shift:] + variants[:shift]:
                run = one_run(variant, options, folder)
                log = run.pop("log", None)
                if log is not None and variant not in figures:
                    figures[variant] = log_figures(log)
                    if variant == "all" and options.codecs:
                        figures["codecs"] = codecs(log)
                runs[variant].append(run)
        base = runs["no log"]
        results = {}
        for variant in variants:
            mine = runs[variant]
            results[variant] = {
                "wall_s_median": statistics.median(r["wall_s"] for r in mine),
                "cpu_s_median": statistics.median(r["cpu_s"] for r in mine),
                "wall_ratio": statistics.median(
                    r["wall_s"] / b["wall_s"] for r, b in zip(mine, base)
                ),
                "cpu_ratio": statistics.median(r["cpu_s"] / b["cpu_s"] for r, b in zip(mine, base)),
                "runs": [{k: round(v, 3) for k, v in r.items()} for r in mine],
                **figures.get(variant, {}),
            }
    import cv2

    from rcmcal.ros import frame_encoder

    document = {
        "benchmark": "log_cost",
        "calibration": " ".join(calibrate_args(options)),
        "repeats": options.repeats,
        "encoding_threads": frame_encoder.WORKERS,
        "max_pending_frames": frame_encoder.MAX_PENDING,
        "machine": {
            "cpus": os.cpu_count(),
            "platform": platform.platform(),
            "python": platform.python_version(),
            "opencv": cv2.__version__,
            "load_1min_at_end": os.getloadavg()[0],
        },
        "variants": results,
    }
    if "codecs" in figures:
        document["codecs"] = figures["codecs"]
    print(json.dumps(document, indent=2))


if __name__ == "__main__":
    main()
