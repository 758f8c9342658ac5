"""``rcmcal simulate``: the camera frames of one maneuver of a perturbed physical robot.

The nominal software model commands a symmetric pivot (the paper's: +-6 degrees, two times);
the physical robot (nominal plus ``--perturb``) executes it; the plane's simulated camera
(:func:`rcmcal.vision.camera.plane_camera`) renders each sample. ``truth.json`` comes from the
geometry of the rendered samples (the shared estimator on the exact 2-D needle geometry), never
from the images.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

import numpy as np

from rcmcal.errors import RcmcalError

#: The paper's maneuver repeats the pivot twice.
REPETITIONS = 2
MIN_FRAMES = 9


def simulate_maneuver(
    setup: Any,
    plane_name: str,
    output: str | Path,
    perturb: str | None = None,
    seed: int = 0,
    frames: int = 60,
    width: int = 4024,
    height: int = 3036,
    pixel_size_mm: float = 0.016,
    amplitude_deg: float = 6.0,
    look: Any = None,
) -> dict[str, Any]:
    """Render one maneuver to ``output/frame_0000.png ...`` and write ``truth.json``.

    Args:
        setup: a :class:`rcmcal.robot_setup.RobotSetup`.
        plane_name: working plane (one of the setup's two).
        perturb: physical errors ``NAME=VALUE,...`` (mm or deg); none: the nominal robot.
        frames: number of frames over the whole maneuver (two pivot cycles).
    Returns:
        The truth document (also written as ``truth.json``).
    """
    from rcmcal.estimate import estimate_rcm
    from rcmcal.io import atomic_write_text, to_json_text
    from rcmcal.simulation import (
        CameraSettings,
        SimulatedSession,
        parse_perturbation,
        vision_plane,
    )
    from rcmcal.vision.render import NeedleRenderer, write_frames

    if frames < MIN_FRAMES:
        raise RcmcalError(f"--frames must be at least {MIN_FRAMES}, got {frames}")
    if width < 64 or height < 64:
        raise RcmcalError(f"image size too small: {width}x{height}")
    if not (pixel_size_mm > 0 and math.isfinite(pixel_size_mm)):
        raise RcmcalError(f"--pixel-size-mm must be positive, got {pixel_size_mm}")
    if not (0 < amplitude_deg < 60):
        raise RcmcalError(f"--amplitude-deg must be within (0, 60), got {amplitude_deg}")
    names = [s.name for s in setup.plane_specs]
    if plane_name not in names:
        raise RcmcalError(f"unknown plane {plane_name!r} (this robot's planes: {', '.join(names)})")
    deltas = parse_perturbation(setup, perturb) if perturb else {}
    settings = CameraSettings(width=width, height=height, pixel_size_mm=pixel_size_mm)
    session = SimulatedSession(setup, deltas, settings)
    spec = setup.plane_spec(plane_name)
    samples = frames - 1 if frames % 2 == 1 else frames
    per_cycle = samples // REPETITIONS
    maneuver = setup.controller().maneuver(
        plane_name,
        np.asarray(spec.normal, float),
        amplitude_rad=math.radians(amplitude_deg),
        repetitions=REPETITIONS,
        samples_per_cycle=per_cycle,
    )
    q = maneuver.q[:frames]  # an even count drops the closing sample (the same as the first)
    session.robot.execute(maneuver.joint_names, maneuver.times_s[:frames], q)
    cams = session.cameras
    shoulders, directions = cams.observe(plane_name, q)
    est = estimate_rcm(shoulders, directions, setup.needle_length_m)
    camera = cams.camera(plane_name)
    renderer = NeedleRenderer(camera, vision_plane(session.planes[plane_name]), look, seed)
    out = Path(output)
    if out.exists() and not out.is_dir():
        raise RcmcalError(f"{out} exists and is not a folder")
    for old in out.glob("frame_*.png") if out.is_dir() else []:
        old.unlink()
    length = setup.needle_length_m
    write_frames(out, (renderer.render(s, d, length) for s, d in zip(shoulders, directions)))
    shown = {}
    for name, delta in deltas.items():
        from rcmcal.analysis import user_scale

        shown[setup.display(name)] = delta / user_scale(setup.model, name)
    truth = {
        "plane": plane_name,
        "pixel_size_mm": float(pixel_size_mm),
        "needle_length_mm": float(length * 1e3),
        "rcm_to_tip_mm": float(est.rcm_to_tip * 1e3),
        "deviation_deg": float(math.degrees(est.deviation_rad)),
        "perturbation": shown,
        "frames": int(len(q)),
        "width": int(width),
        "height": int(height),
        "amplitude_deg": float(amplitude_deg),
        "seed": int(seed),
        "robot": setup.name,
        "camera": camera.to_dict(),
    }
    atomic_write_text(out / "truth.json", to_json_text(truth))
    return truth


def simulate_from_args(args: argparse.Namespace) -> dict[str, Any]:
    from rcmcal.commands.robot_args import robot_from_args

    setup = robot_from_args(args)
    return simulate_maneuver(
        setup,
        args.plane,
        args.output,
        perturb=args.perturb,
        seed=args.seed,
        frames=args.frames,
        width=args.width,
        height=args.height,
        pixel_size_mm=args.pixel_size_mm,
        amplitude_deg=args.amplitude_deg,
    )
