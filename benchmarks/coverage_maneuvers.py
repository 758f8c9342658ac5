"""One batch of ``benchmarks/uncertainty_coverage.py``: a robot, a software state, a run of
seeds, one camera calibration per plane made afresh for the batch.

For each seed (a random instrument assembly, the camera's noise and lighting) and plane, the
commanded maneuver is rendered through the simulated camera and segmented once; the same
observations are then measured three ways:

- ``file``: through the batch's camera file (:class:`~rcmcal.vision.plane_map.PlaneMetric`:
  the plane mapping, ``intrinsics_std`` into the budget's ``camera_intrinsics``);
- ``hand``: with a pixel size typed by hand (:class:`~rcmcal.vision.plane_map.PixelScale`)
  at its default relative sigma :data:`~rcmcal.uncertainty.budget.DEFAULT_PIXEL_SIZE_REL_STD`
  (0.5 %): the simulator's true pixel size read off as a lab would read a ruler, off by a
  normal draw of that sigma per batch and plane (seeded), so this case checks that the
  budget carries a stated pixel-size sigma through to the RCM distance;
- ``true_camera`` (diagnostic, no budget): through the simulator's exact camera file, so
  ``file - true_camera`` is the error the camera calibration alone adds.

The truth is the estimator on the exact geometry of the physical robot's maneuver
(:class:`~rcmcal.calibration.GeometricMeasurement`). Lengths mm, angles degrees.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
from coverage_cameras import calibrated_camera_file

from rcmcal.analysis.analyzer import AnalysisSettings, analyse
from rcmcal.analysis.protocol import build_protocol
from rcmcal.calibration import GeometricMeasurement
from rcmcal.calibration.loop import CalibrationLoop
from rcmcal.drivers.rig_session import RigMeasurement
from rcmcal.plugin.manager import default_registry
from rcmcal.robot.resolve import resolve_robot
from rcmcal.sim.looks import LOOKS
from rcmcal.sim.render import NeedleRenderer
from rcmcal.sim.scene import CameraSettings
from rcmcal.sim.world import SimulatedSession, random_assembly
from rcmcal.uncertainty.budget import DEFAULT_PIXEL_SIZE_REL_STD
from rcmcal.uncertainty.predict import predict_camera
from rcmcal.vision.evaluate import FrameEvaluator, evaluate_observations
from rcmcal.vision.plane_map import PixelScale, PlaneMetric

_CACHE: dict = {}


def _robot(robot: str, samples: int):
    """The robot's setup, protocol and segmenter (once per process)."""
    key = (robot, samples)
    if key not in _CACHE:
        registry = default_registry()
        setup = resolve_robot(robot, registry.robots)
        protocol = build_protocol(analyse(setup, AnalysisSettings(samples_per_cycle=samples)))
        _CACHE[key] = (setup, protocol, registry.segmenter("opencv").factory())
    return _CACHE[key]


def batch_rows(task: dict) -> list[dict]:
    """The rows of one batch: ``task`` = ``{robot, state, seeds, batch, camera, samples,
    views, look}`` (``camera``: the :class:`CameraSettings` fields; ``look``: a name of
    :data:`rcmcal.sim.looks.LOOKS`, the batch's lighting and needle, as a lab's)."""
    setup, protocol, segmenter = _robot(task["robot"], task["samples"])
    camera = CameraSettings(**task["camera"])
    length = setup.needle_length_m * 1e3
    rows = []
    with tempfile.TemporaryDirectory(prefix="rcmcal-coverage-") as tmp:
        files = {}
        for seed in task["seeds"]:
            deltas = random_assembly(setup, seed)
            physical = setup.model.with_deltas(deltas)
            session = SimulatedSession(
                setup, deltas, CameraSettings(**{**camera.__dict__, "look_seed": seed})
            )
            source = RigMeasurement.of_session(session, length, segmenter)
            loop = CalibrationLoop(setup, protocol, source, progress=lambda _: None)
            if task["state"] == "calibrated":  # the software knows the physical robot
                loop.software = physical
            truth = GeometricMeasurement(setup, physical)
            for index, plane in enumerate(loop.plane_order):
                if plane not in files:  # the batch's camera file: the same camera, any seed
                    files[plane] = _calibrate(session, setup, plane, task, index, Path(tmp))
                model, summary = files[plane]
                maneuver = loop._maneuver(plane)
                true = truth.measure(plane, maneuver)
                renderer = NeedleRenderer(
                    session.scene.camera(plane),
                    session.scene.world_plane(plane),
                    look=LOOKS[task["look"]],
                    seed=seed * 1000 + list(session.planes).index(plane),  # the scene's own
                )
                frames = session.scene.render_with(renderer, plane, np.asarray(maneuver.q))
                row = _measure(session, plane, frames, model, summary, segmenter, length)
                row.update(robot=task["robot"], state=task["state"], seed=seed, plane=plane)
                row["look"] = task["look"]
                row["batch"] = task["batch"]
                row["camera_file"] = summary
                for way in ("file", "hand"):
                    _score(row[way], true.rcm_to_tip_mm, true.deviation_deg)
                _prediction(row, protocol.maneuver.amplitude_deg)
                rows.append(row)
    return rows


def _calibrate(session, setup, plane: str, task: dict, index: int, folder: Path):
    """The plane camera calibrated from newly rendered boards (seeded by batch and plane)."""
    centre = (setup.rcm_distance_m - 0.5 * setup.needle_length_m, 0.0)  # the camera's aim
    seed = 1000 * task["batch"] + index
    path = folder / f"batch{task['batch']}_{plane}.yaml"
    model, summary = calibrated_camera_file(
        session.scene.camera(plane), session.scene.world_plane(plane), centre, seed, path,
        task["views"],
    )  # fmt: skip
    draw = np.random.default_rng(seed).standard_normal()
    true_px = session.scene.settings.pixel_size_mm
    summary["hand_pixel_size_mm"] = true_px * (1.0 + DEFAULT_PIXEL_SIZE_REL_STD * draw)
    return model, summary


def _measure(session, plane, frames, model, summary, segmenter, length) -> dict:
    """The maneuver's frames segmented once, measured through the file, a hand-given pixel
    size and the exact camera."""
    evaluator = FrameEvaluator(camera=model, needle_length_mm=length, segmenter=segmenter)
    for image in frames:
        evaluator.add(image)
    by_file = evaluator.result()
    observations = evaluator.observations()
    by_hand = evaluate_observations(
        observations,
        needle_length_mm=length,
        plane_map=PixelScale(summary["hand_pixel_size_mm"]),
        scale_sigmas=(DEFAULT_PIXEL_SIZE_REL_STD, None),
    )
    exact = evaluate_observations(
        observations,
        needle_length_mm=length,
        plane_map=PlaneMetric(session.scene.camera_model(plane)),
        bootstrap_samples=20,
    )
    return {
        "file": _reading(by_file),
        "hand": _reading(by_hand),
        "camera_error_mm": by_file["rcm_to_tip_mm"] - exact["rcm_to_tip_mm"],
        "camera_error_deg": by_file["deviation_deg"] - exact["deviation_deg"],
    }


def _reading(ev: dict) -> dict:
    u = ev["uncertainty"]
    return {
        "rcm_to_tip_mm": ev["rcm_to_tip_mm"],
        "deviation_deg": ev["deviation_deg"],
        "frames_used": ev["frames_used"],
        "shoulder_to_rcm_mm": ev["shoulder_to_rcm_mm"],
        "pixel_size_mm": ev["pixel_size_mm"],
        "noise_px": ev["line_residual_rms_mm"] / ev["pixel_size_mm"],
        "u_mm": u["u_mm"],
        "U_mm": u["U_mm"],
        "u_deg": u["u_deg"],
        "U_deg": u["U_deg"],
        "components": {k: [c["mm"], c["deg"]] for k, c in u["components"].items()},
    }


def _score(reading: dict, true_mm: float, true_deg: float) -> None:
    reading["error_mm"] = reading["rcm_to_tip_mm"] - true_mm
    reading["error_deg"] = reading["deviation_deg"] - true_deg
    reading["covered_mm"] = abs(reading["error_mm"]) <= reading["U_mm"]
    reading["covered_deg"] = abs(reading["error_deg"]) <= reading["U_deg"]


def _prediction(row: dict, amplitude_deg: float) -> None:
    """The prediction before moving (:func:`~rcmcal.uncertainty.predict.predict_camera`) from
    the rig's line noise (this maneuver's), frames and amplitude, beside the measured u."""
    for way in ("file", "hand"):
        r = row[way]
        predicted = predict_camera(
            r["pixel_size_mm"],
            r["frames_used"],
            amplitude_deg,
            r["shoulder_to_rcm_mm"],
            r["noise_px"],
        )
        r["predicted_u_mm"] = predicted.u_mm
