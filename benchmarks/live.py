"""Live-measurement benchmark: ms per 12-MP frame, full-frame path vs followed window. JSON.

    python benchmarks/live.py [--frames 60] [--runs 3]

One pivot maneuver (+-6 deg, 60 samples per cycle, one cycle, 4024 x 3036 uint8 grey, the
``default`` look) is rendered once and held in memory, as grabbed buffers would be. Each run
measures every frame through the full-frame path (``segment_and_observe``) and through one
:class:`~rcmcal.vision.live.NeedleFollower` (the first frame is a full-frame search); one core,
``cv2.setNumThreads(1)``. Reported per path, wall clock (``perf_counter``) and CPU time
(``process_time``, all threads of the process): the best run's mean ms per frame, and the
median per frame over all runs; the follower's counts; the largest per-frame disagreement
between the two paths (shoulder point in px, unit direction).
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import cv2
import numpy as np
from rcmcal_plugins.opencv_segmenter import OpenCVSegmenter

from rcmcal.sim.maneuver import render_plane_maneuver, stage_maneuver
from rcmcal.vision.live import NeedleFollower, segment_and_observe

W, H, PX = 4024, 3036, 0.016e-3


def _timed(fn, frames):  # noqa: ANN001, ANN202
    """Outputs, wall seconds and CPU seconds per frame."""
    out, wall, cpu = [], [], []
    for f in frames:
        t, c = time.perf_counter(), time.process_time()
        out.append(fn(f))
        cpu.append(time.process_time() - c)
        wall.append(time.perf_counter() - t)
    return out, np.array(wall), np.array(cpu)


def _summary(runs: list[tuple[np.ndarray, np.ndarray]]) -> dict:
    """Best run's mean and overall median per frame, wall and CPU, ms."""
    doc = {}
    for i, name in ((0, "wall"), (1, "cpu")):
        doc[f"{name}_best_run_mean"] = round(min(float(r[i].mean()) for r in runs) * 1e3, 2)
        doc[f"{name}_median_frame"] = round(
            float(np.median(np.concatenate([r[i] for r in runs]))) * 1e3, 2
        )
    return doc


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=60)
    ap.add_argument("--runs", type=int, default=3)
    args = ap.parse_args(argv)
    cv2.setNumThreads(1)
    m = stage_maneuver(needle_angle=np.pi, lateral_offset=0.7e-3, cycles=1, frames=args.frames)
    frames, _, _ = render_plane_maneuver(m, PX, W, H, seed=2)
    seg = OpenCVSegmenter()
    full_runs, followed_runs = [], []
    for _ in range(args.runs):
        full, wf, cf = _timed(lambda f: segment_and_observe(f, seg), frames)
        follower = NeedleFollower(seg)
        followed, wt, ct = _timed(follower.observe, frames)
        full_runs.append((wf, cf))
        followed_runs.append((wt, ct))
    ds = max(float(np.abs(a.shoulder_px - b.shoulder_px).max()) for a, b in zip(full, followed))
    dd = max(float(np.abs(a.direction_px - b.direction_px).max()) for a, b in zip(full, followed))
    doc = {
        "image": {"width": W, "height": H, "dtype": "uint8"},
        "frames": args.frames,
        "runs": args.runs,
        "one_core": True,
        "full_frame_ms": _summary(full_runs),
        "followed_ms": _summary(followed_runs),
        "follower": vars(follower.stats),
        "all_ok": all(o.ok for o in followed) and all(o.ok for o in full),
        "max_shoulder_diff_px": ds,
        "max_direction_diff": dd,
    }
    print(json.dumps(doc, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
