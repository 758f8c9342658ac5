"""A physically based maneuver written as files: each camera's frames, camera files, truth.

``write_set(rig, folder)`` writes ``folder/A/frame_0000.png ...`` (camera A, the plane camera),
``folder/B/...`` (camera B, side-on), ``folder/A.yaml`` and ``folder/B.yaml`` (the true camera
files, sharing the rig frame), ``folder/linear/{A,B}_0000.npy`` (optional: the noise-free linear
renders, so that other noise seeds need no new render) and ``folder/truth.json`` (the scene,
the geometric truth, the render times). Units as in :mod:`rcmcal.sim.pbr.rig`.
"""

from __future__ import annotations

import dataclasses
import json
import os
import time
from pathlib import Path

import numpy as np

from rcmcal.sim.pbr.rig import RigScene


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
        seed = None if noise_seed is None else noise_seed * 100003 + i * 2 + (name == "B")
        frames.append(expose(lin, seed or 0, noise=noise_seed is not None))
    return frames, linear, times


def write_set(
    rig: RigScene,
    folder: str | os.PathLike,
    spp: int = 16,
    noise_seed: int | None = 0,
    keep_linear: bool = False,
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
        if keep_linear:
            (root / "linear").mkdir(exist_ok=True)
            for i, lin in enumerate(linear):
                np.save(root / "linear" / f"{name}_{i:04d}.npy", lin.astype(np.float16))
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
    }
    (root / "truth.json").write_text(json.dumps(truth, indent=1))
    return truth
