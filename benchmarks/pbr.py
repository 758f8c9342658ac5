"""The measurement on physically based renders (rcmcal.sim.pbr), against the geometric truth.

    python benchmarks/pbr.py [--sets DIR ...] [--seeds 10] [--single-only]
        [--render OUT --scale 1|2 --planes AB]

Each set is a noise-free two-camera maneuver (``tests/data/pbr/*`` by default; ``--render``
renders the full-size sets first: the 35 mm needle pivoting 20 mm from its tip, 24 frames,
windows of 2012 x 1518 px at 0.032 mm/px (``--scale 2``) or of 4024 x 3036 at 0.016
(``--scale 1``), needle +-2 mm off camera A's board and in it, polished and matte; and with the
stage turned to camera B's plane, the needle in B's board plane, polished and matte). Per noise
seed the frames are exposed (read and shot noise) and measured three ways: the plane's camera
(A, or B for a set in B's plane: ``truth.json``'s ``maneuver_plane``) alone through its camera
file and the hub model; with the other camera (``evaluate --side``, offline); and as the
calibration loop measures them (``evaluate_with_depth``; ``--single-only``: the first way
only). Prints one JSON document: per set, the errors against the truth (mm, deg), the single
camera's depth (status, value, sigma; or its range, and whether the ranges hold the truth), and
whether any warning stated a depth more than 3 sigma off the truth. Progress (seconds per
seed) goes to stderr.
"""

from __future__ import annotations

import argparse
import glob
import json
import re
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def _frames(folder: Path) -> list:
    import cv2

    return [cv2.imread(str(p), cv2.IMREAD_UNCHANGED) for p in sorted(folder.glob("frame_*.png"))]


def measure(
    set_dir: Path,
    seed: int,
    hub_mm: float,
    length_mm: float,
    plane: str = "A",
    single_only: bool = False,
) -> dict:
    from rcmcal.drivers.feed import evaluate_with_depth
    from rcmcal.plugin.manager import default_registry
    from rcmcal.sim.pbr.sets import expose_set
    from rcmcal.vision.camera_files import load_camera_model
    from rcmcal.vision.evaluate import FrameEvaluator, evaluate_folder
    from rcmcal.vision.side_camera import evaluate_folders

    seg = default_registry().segmenter("opencv").factory()
    with tempfile.TemporaryDirectory() as tmp:
        d = expose_set(set_dir, Path(tmp) / "set", seed)
        pa, pb = ("A", "B") if plane == "A" else ("B", "A")  # the plane's camera, the side's
        a, b = load_camera_model(d / f"{pa}.yaml"), load_camera_model(d / f"{pb}.yaml")
        t0 = time.perf_counter()
        single = evaluate_folder(
            d / pa, camera=a, needle_length_mm=length_mm, segmenter=seg, hub_diameter_mm=hub_mm
        )
        t1 = time.perf_counter()
        if single_only:
            return {"single": single, "both": None, "loop": None, "seconds": [t1 - t0, None]}
        both = evaluate_folders(
            d / pa,
            d / pb,
            segmenter=seg,
            camera=a,
            side_camera=b,
            needle_length_mm=length_mm,
            hub_diameter_mm=hub_mm,
        )
        t2 = time.perf_counter()
        ev = {}
        for name, model in ((pa, a), (pb, b)):
            ev[name] = FrameEvaluator(None, length_mm, seg, model, hub_diameter_mm=hub_mm)
            for f in _frames(d / name):
                ev[name].add(f)
        loop = evaluate_with_depth(ev[pa], a, (pb, ev[pb], b))
    return {"single": single, "both": both, "loop": loop, "seconds": [t1 - t0, t2 - t1]}


_STATED = re.compile(r"it lies ([+-][0-9.]+) \+- ([0-9.]+) mm off")


def summarise(set_dir: Path, seeds: int, single_only: bool = False) -> dict:
    truth_doc = json.loads((set_dir / "truth.json").read_text())
    truth, scene = truth_doc["truth"], truth_doc["scene"]
    plane = scene.get("maneuver_plane", "A")
    depth_key = "needle_depth_mm" if plane == "A" else "side_depth_mm"
    rows = []
    for seed in range(seeds):
        r = measure(
            set_dir, seed, scene["hub_diameter_mm"], scene["needle_length_mm"], plane, single_only
        )
        print(f"{set_dir.name} seed {seed}: {r['seconds']} s", file=sys.stderr, flush=True)
        s, b, loop = r["single"], r["both"], r["loop"]
        stated = [_STATED.search(w) for w in s["warnings"]]
        bad = [
            m.group(0)
            for m in stated
            if m and abs(float(m.group(1)) - truth[depth_key]) > 3 * float(m.group(2))
        ]
        row = {
            "seed": seed,
            "single_rcm_err_mm": s["rcm_to_tip_mm"] - truth["rcm_to_tip_mm"],
            "single_dev_err_deg": s["deviation_deg"] - truth["deviation_deg"],
            "single_depth": s["needle_depth"],
            "single_rcm_std_mm": s["rcm_to_tip_std_mm"],
            "single_dev_std_deg": s["deviation_std_deg"],
            "warnings_beyond_3_sigma": bad,
            "seconds_single_both": r["seconds"],
        }
        if b is not None:
            row.update(
                both_rcm_std_mm=b["rcm_to_tip_std_mm"],
                both_rcm_err_mm=b["rcm_to_tip_mm"] - truth["rcm_to_tip_mm"],
                both_dev_err_deg=b["deviation_deg"] - truth["deviation_deg"],
                both_depth_mm=b["depth_correction"]["depth_mm"],
                loop_equals_offline=loop["rcm_to_tip_mm"] == b["rcm_to_tip_mm"]
                and loop["deviation_deg"] == b["deviation_deg"],
            )
        rows.append(row)

    def worst(key: str) -> float | None:
        values = [abs(row[key]) for row in rows if key in row]
        return float(max(values)) if values else None

    depths = [row["single_depth"] for row in rows]
    measured = [d["depth_mm"] for d in depths if d["status"] == "measured"]
    return {
        "set": set_dir.name,
        "plane_camera": plane,
        "truth": truth,
        "render": truth_doc["render"],
        "seeds": seeds,
        "max_abs": {
            k: worst(k)
            for k in (
                "single_rcm_err_mm",
                "single_dev_err_deg",
                "both_rcm_err_mm",
                "both_dev_err_deg",
            )
        },
        "both_depth_err_mm_max": None
        if single_only
        else float(max(abs(row["both_depth_mm"] - truth[depth_key]) for row in rows)),
        "single_depth_status": sorted({d["status"] for d in depths}),
        "single_depth_mm_median": float(np.median(measured)) if measured else None,
        "single_depth_std_mm_median": float(
            np.median([d["std_mm"] for d in depths if d["status"] == "measured"])
        )
        if measured
        else None,
        "single_depth_range_mm": next(
            (d["range_mm"] for d in depths if d["status"] == "unknown"), None
        ),
        "single_depth_ranges_hold_truth": all(
            d["range_mm"][0] <= truth[depth_key] <= d["range_mm"][1]
            for d in depths
            if d["status"] == "unknown"
        ),
        "single_depth_stripe_median": float(
            np.median([d["stripe"] for d in depths if d.get("stripe") is not None] or [np.nan])
        ),
        "loop_equals_offline": None
        if single_only
        else all(row["loop_equals_offline"] for row in rows),
        "single_rcm_std_mm_median": float(np.median([r["single_rcm_std_mm"] for r in rows])),
        "single_dev_std_deg_median": float(np.median([r["single_dev_std_deg"] for r in rows])),
        "single_within_0p01_or_2_sigma": all(
            (abs(r["single_rcm_err_mm"]) <= max(0.01, 2 * r["single_rcm_std_mm"]))
            and (abs(r["single_dev_err_deg"]) <= max(0.01, 2 * r["single_dev_std_deg"]))
            for r in rows
        ),
        "warnings_beyond_3_sigma": sum(len(row["warnings_beyond_3_sigma"]) for row in rows),
        "rows": rows,
    }


def render_full(out: Path, scale: int, planes: tuple[str, ...] = ("A", "B")) -> list[Path]:
    """Render a polished and a matte set with the needle 2 mm in front of camera A's board;
    the sets with the needle 2 mm behind it and in its plane are the same frames (the needle is
    where it was, the board moved) with camera A's file and the truth of that board. With
    ``"B"`` in ``planes``, also a polished and a matte set with the stage in camera B's plane,
    the needle in B's board plane (``*_planeB_0_s*``)."""
    import dataclasses
    import shutil

    from rcmcal.sim.pbr.rig import RigScene
    from rcmcal.sim.pbr.sets import scene_settings, write_set
    from rcmcal.vision.camera_files import save_camera_model

    px = 0.016 * scale
    sensor = (4024 // scale, 3036 // scale)
    made = []
    for polished in (True, False) if "B" in planes else ():
        kind = "polished" if polished else "matte"
        rig = RigScene(pixel_size_mm=px, sensor=sensor, polished=polished, maneuver_plane="B")
        t0 = time.perf_counter()
        write_set(rig, out / f"{kind}_planeB_0_s{scale}", spp=16, noise_seed=None)
        print(f"rendered {kind}, plane B, in {time.perf_counter() - t0:.0f} s", file=sys.stderr)
        made.append(out / f"{kind}_planeB_0_s{scale}")
    for polished in (True, False) if "A" in planes else ():
        kind = "polished" if polished else "matte"
        rig = RigScene(pixel_size_mm=px, sensor=sensor, depth_mm=2.0, polished=polished)
        t0 = time.perf_counter()
        truth = write_set(rig, out / f"{kind}_p2_s{scale}", spp=16, noise_seed=None)
        print(f"rendered {kind} in {time.perf_counter() - t0:.0f} s", file=sys.stderr)
        made.append(out / f"{kind}_p2_s{scale}")
        for depth, tag in ((-2.0, "m2"), (0.0, "0")):
            other = dataclasses.replace(rig, depth_mm=depth, _cache={})
            target = out / f"{kind}_{tag}_s{scale}"
            shutil.copytree(out / f"{kind}_p2_s{scale}", target, dirs_exist_ok=True)
            save_camera_model(target / "A.yaml", other.camera_model("A"))
            truth.update(scene=scene_settings(other), truth=other.truth())
            (target / "truth.json").write_text(json.dumps(truth, indent=1))
            made.append(target)
    return made


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sets", nargs="*", type=Path)
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--render", type=Path, help="render the full-size sets into this folder")
    ap.add_argument("--scale", type=int, default=2, choices=(1, 2))
    ap.add_argument("--planes", default="AB", help="with --render: the stage's planes (A, B)")
    ap.add_argument(
        "--single-only", action="store_true", help="measure the plane's camera alone (faster)"
    )
    args = ap.parse_args()
    sets = args.sets or [
        Path(p).parent for p in sorted(glob.glob(str(ROOT / "tests/data/pbr/*/truth.json")))
    ]
    if args.render:
        sets = render_full(args.render, args.scale, tuple(args.planes))
    out = [summarise(s, args.seeds, args.single_only) for s in sets]
    for doc in out:
        doc.pop("rows") if len(out) > 1 and args.seeds > 3 else None
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
