"""Camera files made afresh from rendered boards, for ``benchmarks/uncertainty_coverage.py``.

A lab calibrates its camera from a handful of board views, the first one (the *plane image*)
with the board in the needle's plane; the intrinsics' error then differs from lab to lab.
:func:`calibrated_camera_file` does the same through a simulated plane camera: it renders
``views`` checkerboard images (9 x 7 inner corners of 2 mm, the board of
``tests/vision/test_camera_model.py``; noise and blur of :func:`rcmcal.sim.checkerboard.
render_checkerboard`), the first in the plane the camera looks at, centred on the needle,
the others tilted by up to +-35 deg, turned by up to +-40 deg, shifted by up to +-12 x 9 mm
and 0.9-1.1 times as far; fits them with :func:`rcmcal.vision.calibrate_camera.
calibrate_camera` (lens model chosen by evidence, as ``rcmcal camera-calibrate`` does) and
writes the camera file, read back as a lab's would be. Lengths: metres inside, mm in files.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rcmcal.sim.checkerboard import board_center, look_at_board, render_checkerboard
from rcmcal.vision.calibrate_camera import calibrate_camera, calibration_yaml_extra
from rcmcal.vision.camera_files import load_camera_model, save_camera_model
from rcmcal.vision.camera_model import CameraModel

PATTERN = (9, 7)  #: inner corners
SQUARE_M = 2e-3  #: square side, m
VIEWS = 10  #: board views per calibration (the plane image and nine tilted)


def board_poses(
    camera, plane, centre_m: tuple[float, float], seed: int, views: int = VIEWS
) -> list[tuple[np.ndarray, np.ndarray]]:
    """Board poses (R, t: board -> camera, m): the plane image first (the board in ``plane``,
    its centre at the plane point ``centre_m``, x along e1, y along -e2, z away from the
    camera), then ``views - 1`` random tilted ones, seeded."""
    rng = np.random.default_rng(seed)
    R_world = np.stack([plane.e1, -plane.e2, -plane.normal], axis=1)  # board axes, world
    centre = plane.to_world(np.array([centre_m]))[0]
    origin = centre - R_world @ board_center(PATTERN, SQUARE_M)
    poses = [(camera.R @ R_world, camera.R @ origin + camera.t)]
    z = float(poses[0][1][2])  # the plane board's distance, m
    for _ in range(views - 1):
        tilt = (rng.uniform(-35, 35), rng.uniform(-35, 35), rng.uniform(-40, 40))
        off = (rng.uniform(-0.012, 0.012), rng.uniform(-0.009, 0.009))
        poses.append(look_at_board(z * rng.uniform(0.9, 1.1), tilt, off, PATTERN, SQUARE_M))
    return poses


def calibrated_camera_file(
    camera, plane, centre_m: tuple[float, float], seed: int, path: Path, views: int = VIEWS
) -> tuple[CameraModel, dict]:
    """Render the boards, calibrate, write the camera file at ``path`` and read it back:
    ``(model, summary)``, the summary holding the fit's rms (px), lens model, the pixel size
    at the plane board (mm) and the intrinsics' sigmas (px)."""
    poses = board_poses(camera, plane, centre_m, seed, views)
    images = [
        render_checkerboard(camera, R, t, PATTERN, SQUARE_M, seed=seed * 100 + i)
        for i, (R, t) in enumerate(poses)
    ]
    cal = calibrate_camera(images, pattern=PATTERN, square_mm=SQUARE_M * 1e3)
    from rcmcal.vision.boards import BoardSpec

    board = BoardSpec("chessboard", PATTERN[0], PATTERN[1], SQUARE_M * 1e3)
    save_camera_model(path, cal.model, calibration_yaml_extra(cal, board))
    model = load_camera_model(path)
    summary = {
        "rms_px": cal.rms_px,
        "lens_model": cal.distortion_model,
        "pixel_size_mm": cal.pixel_size_mm,
        "intrinsics_std": dict(cal.intrinsics_std),
        "focal_error_rel": float(model.K[0, 0] / camera.K[0, 0] - 1.0),
        "images_used": cal.images_used,
    }
    return model, summary
