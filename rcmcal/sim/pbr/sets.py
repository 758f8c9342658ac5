"""A physically based maneuver written as files: each camera's frames, camera files, truth.

``write_set(rig, folder)`` writes ``folder/A/frame_0000.png ...`` (camera A, the plane camera),
``folder/B/...`` (camera B, side-on), each with ``frames.json`` (``host_time_s``: both cameras
grab at 15 fps, B 4 ms after A, as two cameras on one host), ``folder/A.yaml`` and
``folder/B.yaml`` (the true camera files, sharing the rig frame) and ``folder/truth.json`` (the
scene, the geometric truth, the render times). With ``noise_seed=None`` the frames are the
noise-free renders as 16-bit PNG (:data:`LINEAR_SCALE` per unit of backlight radiance: a
flat backlight compresses to almost nothing), which :func:`exposed` turns into 8-bit frames
with any noise seed. Units as in :mod:`rcmcal.sim.pbr.rig`.
"""

from __future__ import annotations

import dataclasses
import json
import os
import time
from pathlib import Path

import numpy as np

from rcmcal.sim.pbr.rig import RigScene

#: 16-bit value of the backlight's radiance in noise-free frames.
LINEAR_SCALE = 60000.0
#: Frame interval (s) and camera B's delay after camera A (s) in ``frames.json``.
FRAME_INTERVAL_S = 1.0 / 15.0
SIDE_DELAY_S = 0.004


def scene_settings(rig: RigScene) -> dict:
    """The scene's settings as JSON values (what ``RigScene(**settings)`` rebuilds)."""
    out = {}
    for f in dataclasses.fields(rig):
        if f.name.startswith("_"):
            continue
        value = getattr(rig, f.name)
        out[f.name] = list(value) if isinstance(value, tuple) else value
    return out


def rig_of(settings: dict) -> RigScene:
    """The :class:`RigScene` of :func:`scene_settings`' output."""
    values = dict(settings)
    values["sensor"] = tuple(values["sensor"])
    return RigScene(**values)


def render_frames(rig: RigScene, name: str, spp: int, noise_seed: int | None = 0):
    """Camera ``name``'s frames: (8-bit frames, linear renders, seconds per frame)."""
    from rcmcal.sim.pbr.mitsuba_render import expose, render_linear

    frames, linear, times = [], [], []
    for i in range(rig.frames):
        t0 = time.perf_counter()
        lin = render_linear(rig, name, i, spp)
        times.append(time.perf_counter() - t0)
        linear.append(lin)
        if noise_seed is None:
            frames.append(np.clip(np.round(lin * LINEAR_SCALE), 0, 65535).astype(np.uint16))
        else:
            frames.append(expose(lin, frame_seed(noise_seed, name, i)))
    return frames, linear, times


def frame_seed(noise_seed: int, name: str, i: int) -> int:
    """The noise seed of camera ``name``'s frame ``i`` in the set of ``noise_seed``."""
    return noise_seed * 100003 + i * 2 + (name == "B")


def exposed(linear16: np.ndarray, noise_seed: int, name: str, i: int) -> np.ndarray:
    """The 8-bit frame (with noise) of a noise-free 16-bit frame of :func:`write_set`."""
    from rcmcal.sim.pbr.mitsuba_render import expose

    return expose(linear16.astype(np.float64) / LINEAR_SCALE, frame_seed(noise_seed, name, i))


def frames_json(name: str, count: int) -> dict:
    """Camera ``name``'s ``frames.json`` document (``rcmcal record``'s rows)."""
    delay = SIDE_DELAY_S if name == "B" else 0.0
    rows = [
        {"index": i, "file": f"frame_{i:04d}.png", "host_time_s": i * FRAME_INTERVAL_S + delay}
        for i in range(count)
    ]
    return {"camera": name, "frames": rows}


def expose_set(source: str | os.PathLike, target: str | os.PathLike, noise_seed: int) -> Path:
    """Copy a noise-free set (``noise_seed=None``) to ``target`` with 8-bit noisy frames."""
    import shutil

    import cv2

    src, dst = Path(source), Path(target)
    dst.mkdir(parents=True, exist_ok=True)
    for name in ("A", "B"):
        if not (src / name).is_dir():
            continue
        (dst / name).mkdir(exist_ok=True)
        for i, path in enumerate(sorted((src / name).glob("frame_*.png"))):
            lin = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
            cv2.imwrite(str(dst / name / path.name), exposed(lin, noise_seed, name, i))
        shutil.copy(src / name / "frames.json", dst / name / "frames.json")
        shutil.copy(src / f"{name}.yaml", dst / f"{name}.yaml")
    shutil.copy(src / "truth.json", dst / "truth.json")
    return dst


def write_set(
    rig: RigScene,
    folder: str | os.PathLike,
    spp: int = 16,
    noise_seed: int | None = 0,
    cameras: tuple[str, ...] = ("A", "B"),
) -> dict:
    """Render and write the set (see the module docstring); returns ``truth.json``'s content."""
    import cv2

    from rcmcal.vision.camera_files import save_camera_model

    root = Path(folder)
    root.mkdir(parents=True, exist_ok=True)
    timing = {}
    for name in cameras:
        frames, linear, times = render_frames(rig, name, spp, noise_seed)
        (root / name).mkdir(exist_ok=True)
        for i, frame in enumerate(frames):
            cv2.imwrite(str(root / name / f"frame_{i:04d}.png"), frame)
        doc = frames_json(name, len(frames))
        (root / name / "frames.json").write_text(json.dumps(doc, indent=1))
        save_camera_model(root / f"{name}.yaml", rig.camera_model(name))
        cam = rig.camera(name)
        timing[name] = {
            "window_px": [cam.width, cam.height],
            "seconds_per_frame_median": float(np.median(times)),
            "spp": spp,
        }
    truth = {
        "scene": scene_settings(rig),
        "truth": rig.truth(),
        "render": timing,
        "noise_seed": noise_seed,
        "linear_scale": LINEAR_SCALE if noise_seed is None else None,
    }
    (root / "truth.json").write_text(json.dumps(truth, indent=1))
    return truth
