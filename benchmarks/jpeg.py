"""JPEG benchmark: ms per 12-MP JPEG frame, decoding and ``evaluate``, one core. JSON.

    python benchmarks/jpeg.py [--frames 20] [--runs 3] [--quality 95 90 80]

One pivot maneuver (+-6 deg, 4024 x 3036 uint8 grey, the ``default`` look) is rendered once
and written as JPEG files by OpenCV at each quality. Per quality, with ``cv2.setNumThreads(1)``
and one worker, wall clock (``perf_counter``) and CPU time (``process_time``) per frame:

- ``decode_full``: ``cv2.imdecode`` of the file's bytes at full resolution;
- ``decode_eighth``: the same at 1/8 scale (``IMREAD_REDUCED_GRAYSCALE_8``: libjpeg-turbo's
  DCT scaling, which skips most of the inverse DCT but must still entropy-decode the whole
  scan; the least any decoder of a baseline JPEG without restart markers can do, crop or not);
- ``read_frame``: rcmcal's guarded decode (header check, then full decode);
- ``evaluate_followed`` / ``evaluate_per_frame``: ``evaluate_folder`` with ``follow`` on (the
  default) and off, divided by the number of frames (listing, decoding, measuring, the
  estimator and its 200 bootstrap resamples), after one untimed warm-up call.

Reported: the best run's mean, and the median per frame (decodes) or per run (evaluate) over all
runs; the file size; and the RCM difference between the followed and per-frame results.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np
from rcmcal_plugins.opencv_segmenter import OpenCVSegmenter

from rcmcal.sim.maneuver import render_plane_maneuver, stage_maneuver
from rcmcal.vision.evaluate import evaluate_folder
from rcmcal.vision.frames import read_frame

#: What ``--segmenter opencv`` resolves to.
SEGMENTER = OpenCVSegmenter()

W, H, PX = 4024, 3036, 0.016e-3


def _per_item(fn, items, runs: int) -> dict:  # noqa: ANN001
    """Best run's mean and overall median of ``fn(item)``, wall and CPU, ms."""
    wall, cpu = [], []
    for _ in range(runs):
        w, c = [], []
        for it in items:
            t, p = time.perf_counter(), time.process_time()
            fn(it)
            c.append(time.process_time() - p)
            w.append(time.perf_counter() - t)
        wall.append(w)
        cpu.append(c)
    return _summary(np.array(wall), np.array(cpu))


def _summary(wall: np.ndarray, cpu: np.ndarray) -> dict:
    return {
        "wall_best_run_mean": round(float(wall.mean(axis=1).min()) * 1e3, 2),
        "wall_median": round(float(np.median(wall)) * 1e3, 2),
        "cpu_best_run_mean": round(float(cpu.mean(axis=1).min()) * 1e3, 2),
        "cpu_median": round(float(np.median(cpu)) * 1e3, 2),
    }


def _evaluate(folder: Path, n: int, runs: int, follow: bool) -> tuple[dict, dict]:
    wall, cpu, res = [], [], None
    for _ in range(runs):
        t, p = time.perf_counter(), time.process_time()
        res = evaluate_folder(
            folder,
            pixel_size_mm=PX * 1e3,
            needle_length_mm=35.0,
            segmenter=SEGMENTER,
            workers=1,
            follow=follow,
        )
        cpu.append([(time.process_time() - p) / n])
        wall.append([(time.perf_counter() - t) / n])
    return _summary(np.array(wall), np.array(cpu)), res


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=20)
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--quality", type=int, nargs="+", default=[95, 90, 80])
    args = ap.parse_args(argv)
    cv2.setNumThreads(1)
    m = stage_maneuver(needle_angle=np.pi, lateral_offset=0.7e-3, cycles=1, frames=args.frames)
    frames, _, _ = render_plane_maneuver(m, PX, W, H, seed=2)
    doc: dict = {
        "image": {"width": W, "height": H, "dtype": "uint8", "channels": 1},
        "frames": args.frames,
        "runs": args.runs,
        "one_core": True,
        "quality": {},
    }
    with tempfile.TemporaryDirectory() as tmp:
        for q in args.quality:
            folder = Path(tmp) / f"q{q}"
            folder.mkdir()
            blobs = []
            for i, f in enumerate(frames):
                ok, buf = cv2.imencode(".jpg", f, [cv2.IMWRITE_JPEG_QUALITY, q])
                assert ok
                (folder / f"frame_{i:04d}.jpg").write_bytes(buf.tobytes())
                blobs.append(buf)
            paths = sorted(folder.iterdir())
            _evaluate(folder, len(paths), 1, follow=True)  # warm-up: imports, plugin registry
            followed, res_t = _evaluate(folder, len(paths), args.runs, follow=True)
            per_frame, res_f = _evaluate(folder, len(paths), args.runs, follow=False)
            doc["quality"][str(q)] = {
                "mean_file_bytes": int(np.mean([b.size for b in blobs])),
                "decode_full_ms": _per_item(
                    lambda b: cv2.imdecode(b, cv2.IMREAD_UNCHANGED), blobs, args.runs
                ),
                "decode_eighth_ms": _per_item(
                    lambda b: cv2.imdecode(b, cv2.IMREAD_REDUCED_GRAYSCALE_8), blobs, args.runs
                ),
                "read_frame_ms": _per_item(read_frame, paths, args.runs),
                "evaluate_followed_ms_per_frame": followed,
                "evaluate_per_frame_ms_per_frame": per_frame,
                "frames_used": res_t["frames_used"],
                "followed_minus_per_frame_rcm_to_tip_mm": res_t["rcm_to_tip_mm"]
                - res_f["rcm_to_tip_mm"],
                "followed_minus_per_frame_deviation_deg": res_t["deviation_deg"]
                - res_f["deviation_deg"],
            }
    print(json.dumps(doc, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
