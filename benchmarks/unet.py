"""U-Net benchmark: CPU inference time at 4024 x 3036 and RCM accuracy against OpenCV.

    python benchmarks/unet.py               # 4024 x 3036, a few minutes on 2 cores
    python benchmarks/unet.py --quick       # fewer frames
    python benchmarks/unet.py --weights W   # another weights file

Prints one JSON document:

- ``inference_ms``: per frame, a decoded 12-MP frame: ``segment`` (reduction to the working
  resolution, the network, mask clean-up), ``observe`` (the full-resolution measurement) and
  ``total``, median over frames; the same for the OpenCV backend. ``torch_threads``: the CPU
  threads torch used.
- ``held_out_iou``: the weights' IoU per class on freshly drawn synthetic images (a seed no
  training run used).
- ``preset_looks_iou``: IoU on 12-MP frames of the renderer's preset looks (``LOOKS``: a
  randomisation the training did not draw from), through the full inference path.
- ``accuracy``: pivot maneuvers at 4024 x 3036 (rotation stage, known truth), several looks
  and orientations: ``rcmcal evaluate``'s RCM distance and deviation minus the truth, for the
  U-Net and the OpenCV backend on the same frames.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time

import numpy as np
import torch

from rcmcal.sim.looks import LOOKS
from rcmcal.sim.maneuver import render_plane_maneuver, stage_maneuver, truth_of
from rcmcal.unet.data import prepare, synthetic_samples
from rcmcal.unet.inference import UNetSegmenter
from rcmcal.unet.scoring import iou_counts, iou_of, predict
from rcmcal.vision.evaluate import evaluate_frames
from rcmcal.vision.observe import observe_frame

W, H, PX = 4024, 3036, 0.016e-3
BENCH_SEED = 777_777


def _ms(samples: list[float]) -> dict:
    a = np.asarray(samples) * 1e3
    return {"median": round(float(np.median(a)), 1), "min": round(float(a.min()), 1), "n": len(a)}


def bench_inference(unet: UNetSegmenter, frames: list[np.ndarray]) -> dict:
    from rcmcal_plugins.opencv_segmenter import OpenCVSegmenter

    out = {}
    for name, seg in (("unet", unet), ("opencv", OpenCVSegmenter())):
        seg.segment(frames[0])  # warm-up
        t_seg, t_obs, ok = [], [], 0
        for f in frames:
            t0 = time.perf_counter()
            s = seg.segment(f)
            t1 = time.perf_counter()
            obs = observe_frame(f, s)
            t2 = time.perf_counter()
            t_seg.append(t1 - t0)
            t_obs.append(t2 - t1)
            ok += bool(obs.ok)
        out[name] = {
            "segment": _ms(t_seg),
            "observe": _ms(t_obs),
            "total": _ms([a + b for a, b in zip(t_seg, t_obs)]),
            "frames_ok": ok,
        }
    return out


def held_out_iou(unet: UNetSegmenter, n: int) -> dict:
    counts = 0
    for image, labels in synthetic_samples(n, BENCH_SEED):
        small, lab, _ = prepare(image, labels)
        counts = counts + iou_counts(predict(unet.model, small, unet.device), lab)
    return {**{k: round(v, 4) for k, v in iou_of(counts).items()}, "images": n}


def looks_iou(unet: UNetSegmenter) -> dict:
    """IoU on 12-MP frames of the renderer's preset looks (not the training randomisation).

    Labels are computed at full resolution from the geometry and reduced like a lab's
    full-resolution labels (majority per 8 x 8 block); the frame goes through the inference path.
    """
    from rcmcal.unet.data import reduce_labels, scene_labels

    counts = 0
    per_look = {}
    for name, look in LOOKS.items():
        c_look = 0
        for angle in (200.0, 35.0):
            m = stage_maneuver(needle_angle=np.deg2rad(angle), frames=1, amplitude=0.0)
            frames, _, _ = render_plane_maneuver(
                m, pixel_size_m=PX, width=W, height=H, look=look, center=(0.0, 0.0)
            )
            scene = {
                "look": look,
                "pixel_size_mm": PX * 1e3,
                "shoulder_m": m.shoulders[0],
                "direction": m.directions[0],
                "needle_length_m": m.needle_length,
            }
            classes, k, _ = unet.class_map(frames[0])
            lab = reduce_labels(scene_labels(scene, W, H), k)
            c_look = c_look + iou_counts(classes, lab)
        per_look[name] = {k: round(v, 4) for k, v in iou_of(c_look).items()}
        counts = counts + c_look
    return {"all": {k: round(v, 4) for k, v in iou_of(counts).items()}, "per_look": per_look}


def accuracy(unet: UNetSegmenter, frames_per: int, cases: list[tuple]) -> list[dict]:
    rows = []
    for look_name, angle_deg, lateral_mm in cases:
        m = stage_maneuver(
            needle_angle=np.deg2rad(angle_deg),
            lateral_offset=lateral_mm * 1e-3,
            frames=frames_per,
        )
        truth = truth_of(m)
        frames, _, _ = render_plane_maneuver(
            m, pixel_size_m=PX, width=W, height=H, look=LOOKS[look_name], seed=3
        )
        row = {
            "look": look_name,
            "needle_angle_deg": angle_deg,
            "truth": {k: round(truth[k], 4) for k in ("rcm_to_tip_mm", "deviation_deg")},
        }
        for name, seg in (("unet", unet), ("opencv", None)):
            res = evaluate_frames(
                frames, pixel_size_mm=PX * 1e3, needle_length_mm=35.0, segmenter=seg
            )
            row[name] = {
                "rcm_error_mm": round(res["rcm_to_tip_mm"] - truth["rcm_to_tip_mm"], 4),
                "deviation_error_deg": round(res["deviation_deg"] - truth["deviation_deg"], 4),
                "frames_used": res["frames_used"],
            }
        rows.append(row)
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--weights", default=None)
    ap.add_argument("--threads", type=int, default=None)
    args = ap.parse_args()
    if args.threads:
        torch.set_num_threads(args.threads)
    unet = UNetSegmenter(args.weights)
    n_time = 4 if args.quick else 10
    m = stage_maneuver(needle_angle=np.deg2rad(200.0), frames=n_time)
    frames, _, _ = render_plane_maneuver(m, pixel_size_m=PX, width=W, height=H, seed=1)
    cases = [("default", 180.0, 0.0), ("color-orange-hub", 25.0, 0.3), ("dim-noisy", 120.0, 0.0)]
    if not args.quick:
        cases += [("dark-hub", 270.0, -0.2), ("thin-27g", 315.0, 0.0)]
    doc = {
        "machine": {
            "python": sys.version.split()[0],
            "torch": torch.__version__,
            "torch_threads": torch.get_num_threads(),
            "cpu": platform.processor() or platform.machine(),
        },
        "resolution": [W, H],
        "weights": str(unet.weights_path),
        "parameters": sum(p.numel() for p in unet.model.parameters()),
        "inference_ms": bench_inference(unet, frames),
        "held_out_iou": held_out_iou(unet, 40 if args.quick else 200),
        "preset_looks_iou": looks_iou(unet),
        "accuracy": accuracy(unet, 13 if args.quick else 30, cases),
    }
    acc = doc["accuracy"]
    doc["accuracy_max_abs"] = {
        name: {
            "rcm_error_mm": max(abs(r[name]["rcm_error_mm"]) for r in acc),
            "deviation_error_deg": max(abs(r[name]["deviation_error_deg"]) for r in acc),
        }
        for name in ("unet", "opencv")
    }
    print(json.dumps(doc, indent=2))


if __name__ == "__main__":
    main()
