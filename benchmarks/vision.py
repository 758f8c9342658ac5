"""Vision benchmark: speed and accuracy of rcmcal's frame pipeline. Prints one JSON document.

    python benchmarks/vision.py            # paper resolution (4024 x 3036), ~1-2 minutes
    python benchmarks/vision.py --quick    # fewer frames

Measured (all on one core, ``cv2.setNumThreads(1)``, unless a key says otherwise):

- ``render_ms``: one 12-MP synthetic frame (mono and colour looks).
- ``segment_observe_ms``: segmentation + per-frame observation of a decoded 12-MP frame.
- ``evaluate``: a whole ``evaluate_folder`` of PNG frames (decoding included) against the naive
  way (Otsu threshold, full-resolution morphology, a Huber line fit over every needle pixel).
- ``accuracy``: errors against the exact geometry (the shared estimator on the true 2-D
  needle geometry) over seeds, looks, orientations and perturbations.
- ``validation_stage``: the paper's Fig. 12 setup, a perfect rotation stage turning the needle
  +-14 degrees three times about a known point: detection error of the RCM position and of the
  deviation (the paper: 0.144 mm and 0.29 degree).

    python benchmarks/vision.py --camera-models [--scale 2]   # only the camera-model table

- ``camera_models``: one maneuver per effect (lens, tilt, hub off the optical axis with the
  needle and hub as cylinders in perspective, needle depth) through a pinhole at Z = 150 mm
  (every effect but the first rendered with the needle and hub as cylinders in perspective),
  at 1 / scale of the paper's resolution; the same frames evaluated through the pixel size,
  the camera model, and the camera model with the thick-part model: error against the truth;
  and the needle's depth from its diameter (``needle_depth_mm``, ``needle_depth_std_mm``)
  against the true one.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np
from rcmcal_plugins.opencv_segmenter import OpenCVSegmenter

from rcmcal.sim.frame_files import write_frames
from rcmcal.sim.looks import LOOKS
from rcmcal.sim.maneuver import render_plane_maneuver, stage_maneuver, truth_of
from rcmcal.vision.evaluate import evaluate_folder, evaluate_frames
from rcmcal.vision.frames import list_frames, read_frame
from rcmcal.vision.observe import observe_frame

#: What ``--segmenter opencv`` resolves to.
SEGMENTER = OpenCVSegmenter()

W, H, PX = 4024, 3036, 0.016e-3


def _ms(samples: list[float]) -> dict:
    a = np.asarray(samples) * 1e3
    return {"median": round(float(np.median(a)), 2), "min": round(float(a.min()), 2), "n": len(a)}


# ---- the naive baseline ----------------------------------------------------------------------


def naive_observe(image: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """Threshold, then a Huber line fit over every needle pixel (the way to beat)."""
    from scipy.optimize import least_squares

    gray = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY) if image.ndim == 3 else image
    # everything clearly darker than the (smooth) backlight: needle and hub
    small = cv2.resize(gray, None, fx=1 / 16, fy=1 / 16, interpolation=cv2.INTER_AREA)
    bg = cv2.resize(cv2.medianBlur(small, 31), (gray.shape[1], gray.shape[0]))
    mask = (gray.astype(np.float32) < 0.85 * bg.astype(np.float32)).astype(np.uint8)
    n, labels, stats, _ = cv2.connectedComponentsWithStats(mask)
    if n <= 1:
        return None
    obj = (labels == 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))).astype(np.uint8)
    dist = cv2.distanceTransform(obj, cv2.DIST_L2, 5)
    ridge = dist[(dist >= cv2.dilate(dist, np.ones((3, 3)))) & (dist >= 1)]
    r = float(np.argmax(np.bincount(np.round(ridge).astype(int))))  # the needle's half-width
    k = 2 * int(1.8 * r) + 1
    hub = cv2.morphologyEx(
        obj, cv2.MORPH_OPEN, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k))
    )
    needle = obj & (1 - hub)
    ys, xs = np.nonzero(needle)
    pts = np.stack([xs, ys], 1).astype(float)
    c = pts.mean(axis=0)
    evals, evecs = np.linalg.eigh(np.cov((pts - c).T))
    e = evecs[:, 1]
    theta0 = np.arctan2(e[1], e[0])

    def resid(p: np.ndarray) -> np.ndarray:
        n_ = np.array([-np.sin(p[0]), np.cos(p[0])])
        return (pts - c) @ n_ - p[1]

    sol = least_squares(resid, [theta0, 0.0], loss="huber", f_scale=1.0)
    d = np.array([np.cos(sol.x[0]), np.sin(sol.x[0])])
    p0 = c + sol.x[1] * np.array([-d[1], d[0]])
    hy, hx = np.nonzero(hub)
    hub_pts = np.stack([hx, hy], 1).astype(float)
    if (hub_pts.mean(axis=0) - p0) @ d > 0:
        d = -d
    # shoulder: where the center line enters the hub mask (its front-most pixel on the line)
    n_ = np.array([-d[1], d[0]])
    on_line = np.abs((hub_pts - p0) @ n_) < 0.5 * r
    t = (hub_pts[on_line] - p0) @ d
    return p0 + t.max() * d, d


def naive_evaluate(folder: Path, pixel_size_mm: float, needle_length_mm: float) -> dict:
    from rcmcal.geometry.estimate import estimate_rcm

    shoulders, dirs = [], []
    for p in list_frames(folder):
        img = read_frame(p)
        out = naive_observe(img)
        if out is None:
            continue
        s, d = out
        shoulders.append([s[0] * pixel_size_mm, -s[1] * pixel_size_mm])
        dirs.append([d[0], -d[1]])
    est = estimate_rcm(np.array(shoulders), np.array(dirs), needle_length_mm)
    return {"rcm_to_tip_mm": est.rcm_to_tip, "deviation_deg": float(np.rad2deg(est.deviation_rad))}


# ---- benchmark parts --------------------------------------------------------------------------


def bench_render(repeats: int) -> dict:
    out = {}
    for name in ("default", "color-orange-hub"):
        m = stage_maneuver(needle_angle=np.pi, frames=repeats)
        from rcmcal.geometry.plane import Plane
        from rcmcal.sim.render import NeedleRenderer
        from rcmcal.vision.camera import plane_camera

        plane = Plane(np.zeros(3), np.array([1.0, 0, 0]), np.array([0, 1.0, 0]))
        cam = plane_camera(plane, PX, W, H, center=(-0.0075, 0.0))
        t0 = time.perf_counter()
        r = NeedleRenderer(cam, plane, LOOKS[name], seed=0)
        init = time.perf_counter() - t0
        times = []
        for s, d in zip(m.shoulders, m.directions):
            t = time.perf_counter()
            r.render(s, d, m.needle_length)
            times.append(time.perf_counter() - t)
        out[name] = {"frame_ms": _ms(times), "renderer_setup_ms": round(init * 1e3, 1)}
    return out


def bench_segment_observe(repeats: int) -> dict:
    seg = OpenCVSegmenter()
    out = {}
    for name in ("default", "color-orange-hub"):
        m = stage_maneuver(needle_angle=np.deg2rad(170), frames=repeats)
        frames, _, _ = render_plane_maneuver(m, PX, W, H, look=LOOKS[name], seed=1)
        ts, to = [], []
        for f in frames:
            t = time.perf_counter()
            s = seg.segment(f)
            t1 = time.perf_counter()
            o = observe_frame(f, s)
            t2 = time.perf_counter()
            assert o.ok, o.reason
            ts.append(t1 - t)
            to.append(t2 - t1)
        total = [a + b for a, b in zip(ts, to)]
        out[name] = {"segment_ms": _ms(ts), "observe_ms": _ms(to), "total_ms": _ms(total)}
    return out


def bench_evaluate(n_frames: int, workdir: Path) -> dict:
    m = stage_maneuver(needle_angle=np.pi, lateral_offset=0.7e-3, frames=n_frames)
    frames, _, _ = render_plane_maneuver(m, PX, W, H, look=LOOKS["default"], seed=2)
    folder = workdir / "evaluate"
    write_frames(folder, frames)
    del frames
    truth = truth_of(m)
    t = time.perf_counter()
    for p in list_frames(folder):
        read_frame(p)
    decode = (time.perf_counter() - t) / n_frames
    t = time.perf_counter()
    ours = evaluate_folder(
        folder, pixel_size_mm=PX * 1e3, needle_length_mm=35.0, segmenter=SEGMENTER, workers=1
    )
    ours_s = time.perf_counter() - t
    cv2.setNumThreads(0)
    t = time.perf_counter()
    evaluate_folder(folder, pixel_size_mm=PX * 1e3, needle_length_mm=35.0, segmenter=SEGMENTER)
    ours_par = time.perf_counter() - t
    cv2.setNumThreads(1)
    t = time.perf_counter()
    naive = naive_evaluate(folder, PX * 1e3, 35.0)
    naive_s = time.perf_counter() - t
    return {
        "frames": n_frames,
        "decode_ms_per_frame": round(decode * 1e3, 1),
        "rcmcal_s_per_frame_one_core": round(ours_s / n_frames, 4),
        "rcmcal_s_per_frame_threads": round(ours_par / n_frames, 4),
        "naive_s_per_frame": round(naive_s / n_frames, 4),
        "speedup_one_core": round(naive_s / ours_s, 2),
        "rcmcal_error": {
            "rcm_to_tip_mm": round(ours["rcm_to_tip_mm"] - truth["rcm_to_tip_mm"], 5),
            "deviation_deg": round(ours["deviation_deg"] - truth["deviation_deg"], 5),
        },
        "naive_error": {
            "rcm_to_tip_mm": round(naive["rcm_to_tip_mm"] - truth["rcm_to_tip_mm"], 5),
            "deviation_deg": round(naive["deviation_deg"] - truth["deviation_deg"], 5),
        },
    }


def bench_accuracy(frames: int, cases: int) -> dict:
    rng = np.random.default_rng(42)
    looks = [
        "default",
        "color-orange-hub",
        "color-blue-hub",
        "dim-noisy",
        "bright-blurry",
        "dark-hub",
        "thin-27g",
    ]
    rows = []
    for i in range(cases):
        angle = float(rng.choice([180.0, 0.0, 90.0, 270.0]) + rng.uniform(-20, 20))
        offset = float(rng.uniform(-2.0, 2.0))
        rcm = float(rng.uniform(16.0, 24.0))
        look = looks[i % len(looks)]
        m = stage_maneuver(
            needle_angle=np.deg2rad(angle),
            rcm_to_tip=rcm * 1e-3,
            lateral_offset=offset * 1e-3,
            frames=frames,
        )
        truth = truth_of(m)
        fr, _, _ = render_plane_maneuver(m, PX, W, H, look=LOOKS[look], seed=100 + i)
        res = evaluate_frames(
            fr, pixel_size_mm=PX * 1e3, needle_length_mm=35.0, segmenter=SEGMENTER
        )
        rows.append(
            {
                "look": look,
                "angle_deg": round(angle, 1),
                "offset_mm": round(offset, 3),
                "truth_rcm_to_tip_mm": round(truth["rcm_to_tip_mm"], 4),
                "truth_deviation_deg": round(truth["deviation_deg"], 4),
                "error_mm": round(res["rcm_to_tip_mm"] - truth["rcm_to_tip_mm"], 5),
                "error_deg": round(res["deviation_deg"] - truth["deviation_deg"], 5),
                "std_mm": round(res["rcm_to_tip_std_mm"], 5),
                "std_deg": round(res["deviation_std_deg"], 5),
            }
        )
    return {
        "frames_per_maneuver": frames,
        "max_abs_error_mm": max(abs(r["error_mm"]) for r in rows),
        "max_abs_error_deg": max(abs(r["error_deg"]) for r in rows),
        "target": {"mm": 0.02, "deg": 0.05},
        "cases": rows,
    }


def bench_validation_stage(frames: int) -> dict:
    """Perfect rotation stage, +-14 deg, three times, about a known point (offset 0)."""
    pivot = np.array([0.0, 0.0])
    m = stage_maneuver(
        pivot=pivot,
        needle_angle=np.pi,
        amplitude=np.deg2rad(14.0),
        cycles=3,
        frames=frames,
        rcm_to_tip=0.020,
    )
    fr, cam, plane = render_plane_maneuver(m, PX, W, H, look=LOOKS["default"], seed=9)
    res = evaluate_frames(fr, pixel_size_mm=PX * 1e3, needle_length_mm=35.0, segmenter=SEGMENTER)
    pivot_px = cam.project(plane.to_world(pivot[None, :]))[0]
    pos_err = float(np.linalg.norm(np.array(res["rcm_px"]) - pivot_px)) * PX * 1e3
    return {
        "frames": frames,
        "rcm_point_error_mm": round(pos_err, 5),
        "rcm_to_tip_error_mm": round(res["rcm_to_tip_mm"] - 20.0, 5),
        "deviation_error_deg": round(res["deviation_deg"], 5),
        "paper_detection_error": {"mm": 0.144, "deg": 0.29},
    }


CAMERA_EFFECTS = [  # name, tilt (deg), corner shift, hub off axis (mm), depth (mm), solids
    ("flat silhouettes, fronto-parallel, no lens", (0.0, 0.0), 0.0, None, 0.0, False),
    ("thick parts only (hub 17.5 mm off axis)", (0.0, 0.0), 0.0, None, 0.0, True),
    ("lens k1: image corner -1 %", (0.0, 0.0), -0.01, None, 0.0, True),
    ("lens k1: image corner +1 %", (0.0, 0.0), 0.01, None, 0.0, True),
    ("camera tilted 10 deg", (10.0, 0.0), 0.0, None, 0.0, True),
    ("tilted 10 + 5 deg and lens -1 %", (10.0, 5.0), -0.01, None, 0.0, True),
    ("hub 5 mm off axis", (0.0, 0.0), 0.0, 5.0, 0.0, True),
    ("hub 10 mm off axis", (0.0, 0.0), 0.0, 10.0, 0.0, True),
    ("hub 15 mm off axis", (0.0, 0.0), 0.0, 15.0, 0.0, True),
    ("needle 2 mm towards the camera", (0.0, 0.0), 0.0, None, 2.0, True),
    ("needle 2 mm away from the camera", (0.0, 0.0), 0.0, None, -2.0, True),
]


def bench_camera_models(scale: int, frames: int) -> list[dict]:
    from rcmcal.geometry.plane import Plane
    from rcmcal.sim.render import NeedleRenderer
    from rcmcal.vision.camera import plane_camera, radial_k1_for_corner_shift
    from rcmcal.vision.camera_model import CameraModel

    w, h, px = W // scale, H // scale, PX * scale
    plane = Plane(np.zeros(3), np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]))
    m = stage_maneuver(needle_angle=np.pi, lateral_offset=0.8e-3, frames=frames)
    truth = truth_of(m)
    look = LOOKS["default"].with_(blur_sigma_px=1.2 / scale)
    mid = np.mean(m.shoulders + 0.5 * m.needle_length * m.directions, axis=0)
    shoulder = np.mean(m.shoulders, axis=0)
    rows = []
    for name, tilt, corner, hub_off, depth, solids in CAMERA_EFFECTS:
        centre = tuple(mid if hub_off is None else shoulder - [hub_off * 1e-3, 0.0])
        k1 = radial_k1_for_corner_shift(plane_camera(plane, px, w, h, 0.15, centre), corner)
        cam = plane_camera(plane, px, w, h, 0.15, centre, tilt, [k1, 0, 0, 0, 0])
        needle_plane = Plane(np.array([0.0, 0.0, depth * 1e-3]), plane.e1, plane.e2)
        renderer = NeedleRenderer(cam, needle_plane, look, seed=1, solids=solids)
        fr = [renderer.render(s, d, m.needle_length) for s, d in zip(m.shoulders, m.directions)]
        model = CameraModel.from_camera(cam)
        runs = {
            "pixel_size": evaluate_frames(
                fr,
                pixel_size_mm=model.nominal_pixel_size_mm(),
                needle_length_mm=35.0,
                segmenter=SEGMENTER,
            ),
            "camera": evaluate_frames(
                fr, needle_length_mm=35.0, camera_model=model, segmenter=SEGMENTER
            ),
        }
        if solids:  # the thick-part model describes cylinders, not the flat renderer
            runs["camera_thick"] = evaluate_frames(
                fr,
                needle_length_mm=35.0,
                segmenter=SEGMENTER,
                camera_model=model,
                hub_diameter_mm=2e3 * look.hub_front_radius_m,
            )
        row = {"effect": name, "k1": round(k1, 4)}
        for key, r in runs.items():
            row[key] = {
                "rcm_to_tip_error_mm": round(r["rcm_to_tip_mm"] - truth["rcm_to_tip_mm"], 4),
                "deviation_error_deg": round(r["deviation_deg"] - truth["deviation_deg"], 4),
            }
        row["camera"]["needle_depth_mm"] = round(runs["camera"]["needle_depth_mm"], 2)
        row["camera"]["needle_depth_std_mm"] = round(runs["camera"]["needle_depth_std_mm"], 2)
        row["true_needle_depth_mm"] = depth
        row["rcm_to_tip_std_mm"] = round(runs["camera"]["rcm_to_tip_std_mm"], 4)
        row["deviation_std_deg"] = round(runs["camera"]["deviation_std_deg"], 4)
        rows.append(row)
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer frames and cases")
    ap.add_argument("--camera-models", action="store_true", help="only the camera-model table")
    ap.add_argument("--scale", type=int, default=2, help="resolution 1/scale (--camera-models)")
    ap.add_argument("--frames", type=int, default=24, help="frames per maneuver (--camera-models)")
    args = ap.parse_args(argv)
    cv2.setNumThreads(1)
    if args.camera_models:
        rows = bench_camera_models(args.scale, args.frames)
        print(json.dumps({"camera_models": rows, "scale": args.scale}, indent=2))
        return 0
    q = args.quick
    with tempfile.TemporaryDirectory() as tmp:
        doc = {
            "machine": {
                "python": sys.version.split()[0],
                "opencv": cv2.__version__,
                "cpu": platform.processor() or platform.machine(),
            },
            "image": {"width": W, "height": H, "pixel_size_mm": PX * 1e3},
            "render_ms": bench_render(6 if q else 12),
            "segment_observe_ms": bench_segment_observe(6 if q else 12),
            "evaluate": bench_evaluate(6 if q else 12, Path(tmp)),
            "accuracy": bench_accuracy(30 if q else 60, 3 if q else 7),
            "validation_stage": bench_validation_stage(45 if q else 90),
        }
    print(json.dumps(doc, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
