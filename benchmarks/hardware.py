"""Hardware-path timings: the PyBullet dry run, recording through OpenCV and pylon's emulation.

    python benchmarks/hardware.py [--frames 40] [--repeat 3] [--calibration]

Prints one JSON document. Frames are a simulated eye5dof maneuver (1600 x 1200 px, 0.04 mm/px).
Basler figures need the basler extra; pylon's emulation is started with PYLON_CAMEMU=1 in a
child process.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np


def _best(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def _frames(folder: Path, count: int) -> None:
    from rcmcal.cli.main import main

    argv = ["simulate", "eye5dof", "--plane", "xz", "--frames", str(count), "--width", "1600"]
    assert main([*argv, "--height", "1200", "--pixel-size-mm", "0.04", "-o", str(folder)]) == 0


def dry_run(repeat: int) -> dict:
    from rcmcal_plugins.pybullet_driver import PyBulletRobot

    from rcmcal.plugin.manager import default_registry
    from rcmcal.robot.resolve import resolve_robot

    out = {}
    for name in ("eye5dof", "vs060"):
        setup = resolve_robot(name, default_registry().robots)
        spec = setup.plane_specs[0]
        maneuver = setup.controller().maneuver(spec.name, np.asarray(spec.normal, float))
        robot = PyBulletRobot(setup, seed=1)
        start = time.perf_counter()
        robot.execute(maneuver.joint_names, maneuver.times_s, maneuver.q)  # includes loading
        first = time.perf_counter() - start
        again = _best(
            lambda: robot.execute(maneuver.joint_names, maneuver.times_s, maneuver.q), repeat
        )
        out[name] = {
            "samples": len(maneuver.q),
            "maneuver_duration_s": float(maneuver.times_s[-1]),
            "first_execute_s": first,
            "execute_s": again,
            "max_lag": float(np.abs(robot.reached - maneuver.q).max()),
        }
        robot.close()
    return out


def record_opencv(folder: Path, work: Path, frames: int, repeat: int) -> dict:
    from rcmcal.cli.main import main

    video = work / "maneuver.mkv"
    files = sorted(folder.glob("frame_*.png"))
    first = cv2.imread(str(files[0]))
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"FFV1"), 15.0, first.shape[1::-1])
    for name in files:
        writer.write(cv2.imread(str(name)))
    writer.release()
    counter = iter(range(10**6))

    def once() -> None:
        out = work / f"cv{next(counter)}"
        argv = ["record", "--camera-driver", "opencv", "--camera-option", f"source={video}"]
        assert main([*argv, "--frames", str(frames), "-o", str(out)]) == 0

    seconds = _best(once, repeat)
    return {"frames": frames, "wall_s": seconds, "frames_per_s": frames / seconds}


def record_basler(folder: Path, work: Path, frames: int) -> dict | None:
    try:
        import pypylon  # noqa: F401
    except ImportError:
        return None
    import shutil

    images = work / "replay-images"  # pylon's emulation reads every file there as an image
    images.mkdir()
    for frame in folder.glob("frame_*.png"):
        shutil.copy(frame, images / frame.name)
    folder = images
    pfs = work / "replay.pfs"
    pfs.write_text(
        "# {05D8C294-F295-4dfb-9D01-096BD04049F4}\n# GenApi persistence file (version 3.5.0)\n"
        f"Width\t1600\nHeight\t1200\nPixelFormat\tMono8\nTestImageSelector\tOff\n"
        f"ImageFileMode\tOn\nImageFilename\t{folder}\n"
    )
    out = work / "basler"
    env = {**os.environ, "PYLON_CAMEMU": "1"}
    argv = [sys.executable, "-m", "rcmcal", "record", "--camera-driver", "basler"]
    argv += ["--camera-option", f"pfs={pfs}", "--camera-option", "trigger=software"]
    start = time.perf_counter()
    subprocess.run([*argv, "--frames", str(frames), "-o", str(out)], check=True, env=env)
    seconds = time.perf_counter() - start
    return {"frames": frames, "wall_s_with_startup": seconds, "frames_per_s": frames / seconds}


def _evaluate(folder: Path) -> dict:
    """``rcmcal evaluate``'s RCM of a folder (mm, deg)."""
    done = subprocess.run(
        [sys.executable, "-m", "rcmcal", "evaluate", str(folder), "--pixel-size-mm", "0.04",
         "--needle-length-mm", "35", "--json"],
        capture_output=True, text=True, check=True,
    )  # fmt: skip
    doc = json.loads(done.stdout)
    return {k: doc[k] for k in ("rcm_to_tip_mm", "deviation_deg", "frames_used")}


def dry_run_calibration() -> dict:
    """``calibrate`` of the same drawn eye5dof assembly (seed 3) by the sim robot and by the
    PyBullet dry run, 2000 x 1500 px sim cameras: maneuvers, the hidden robot's errors after
    calibration, the physics' largest joint tracking error (rad or m), and the wall time."""
    from rcmcal.analysis.analyzer import PlaneAnalyzer, analyse
    from rcmcal.analysis.protocol import build_protocol
    from rcmcal.calibration import LoopSettings, run_calibration
    from rcmcal.drivers.rig import CameraChoice, RobotChoice
    from rcmcal.plugin.manager import default_registry
    from rcmcal.plugin.resolve import build_rig_measurement, make_segmenter
    from rcmcal.robot.resolve import resolve_robot

    setup = resolve_robot("eye5dof", default_registry().robots)
    protocol = build_protocol(analyse(setup))
    small = {"width": 2000, "height": 1500, "pixel_size_mm": 0.032}
    cameras = {p.name: CameraChoice("sim", dict(small)) for p in setup.plane_specs}
    out = {}
    for robot in ("sim", "pybullet"):
        start = time.perf_counter()
        registry = default_registry()
        segmenter = make_segmenter("opencv", registry)
        source = build_rig_measurement(
            setup, registry, RobotChoice(robot, {"seed": 3}), cameras, segmenter
        )
        with source:
            result = run_calibration(setup, protocol, source, LoopSettings())
            truth = source.truth()
        true = PlaneAnalyzer(setup, protocol.maneuver, software=result.software).measure(truth)
        lags = [m.evaluation.get("tracking_error_max_deg", 0.0) for m in result.measurements]
        out[robot] = {
            "converged": result.converged,
            "maneuvers": result.maneuvers,
            "true_residual": {
                p: {"position_mm": t.position_mm, "deviation_deg": t.deviation_deg}
                for p, t in true.items()
            },
            "max_tracking_error_rad_or_m": float(max(lags)),  # largest joint lag
            "wall_s": time.perf_counter() - start,
        }
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=40)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument(
        "--calibration", action="store_true", help="also calibrate by sim and by the dry run"
    )
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        folder = work / "frames"
        _frames(folder, args.frames)
        result = {
            "pybullet_dry_run": dry_run(args.repeat),
            "record_opencv_ffv1": record_opencv(folder, work, args.frames, args.repeat),
            "record_basler_emulation": record_basler(folder, work, args.frames),
        }
        result["rcm_folder"] = _evaluate(folder)
        for name, sub in (("rcm_opencv_recorded", "cv0"), ("rcm_basler_emulated", "basler")):
            if (work / sub).is_dir():
                result[name] = _evaluate(work / sub)
        if args.calibration:
            result["dry_run_calibration"] = dry_run_calibration()
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
