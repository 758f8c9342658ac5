"""The shared rig frame from stereo views (rcmcal.vision.stereo_rig, camera-calibrate --stereo):
camera files from it measure the needle's depth through the other camera as the true ones do."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

from rcmcal.sim.checkerboard import board_center, render_checkerboard
from rcmcal.sim.pbr.rig import RigScene
from rcmcal.vision.boards import BoardSpec
from rcmcal.vision.stereo_rig import StereoError, stereo_rig

PATTERN, SQUARE_M = (9, 7), 1.2e-3


def _rig() -> RigScene:
    return RigScene(needle_length_mm=12.0, rcm_to_tip_mm=7.0, frames=12, depth_mm=2.0)


def _views(rig: RigScene, count: int = 6) -> tuple[list, list]:
    """Stereo views: one board turned 45 deg to both cameras (its printed face towards both),
    a little rotated and shifted per view, rendered through each camera's true lens."""
    rng = np.random.default_rng(3)
    xc = float(np.mean(rig.extent_world()[:, 0]))
    views_a, views_b = [], []
    for _ in range(count):
        tilt = rng.uniform(-8, 8, 3)
        base = cv2.Rodrigues(np.array([np.deg2rad(135.0 + tilt[0]), 0.0, 0.0]))[0]
        spin = cv2.Rodrigues(np.deg2rad(np.array([0.0, tilt[1], tilt[2]])))[0]
        Rw = base @ spin
        centre = np.array([xc + rng.uniform(-2, 2) * 1e-3, rng.uniform(-0.5, 0.5) * 1e-3, 0.0])
        tw = centre - Rw @ board_center(PATTERN, SQUARE_M)
        for name, out in (("A", views_a), ("B", views_b)):
            cam = rig.camera(name)
            out.append(
                render_checkerboard(
                    cam, cam.R @ Rw, cam.R @ tw + cam.t, PATTERN, SQUARE_M, seed=len(out)
                )
            )
    return views_a, views_b


@pytest.fixture(scope="module")
def views() -> tuple[list, list]:
    return _views(_rig(), 4)


def _own(rig: RigScene, name: str):
    """Camera ``name``'s own calibration: its true file without a rig pose."""
    return rig.camera_model(name, rig=False)


def test_the_stereo_rig_frame_gives_the_true_depth_through_the_other_camera(views):
    from rcmcal.vision.needle_offset import needle_offset
    from rcmcal.vision.observation import FrameObservation

    rig = _rig()
    a, b = views
    board = BoardSpec("chessboard", PATTERN[0], PATTERN[1], SQUARE_M * 1e3)
    made = stereo_rig(_own(rig, "A"), _own(rig, "B"), a, b, board)
    assert made.views_used == len(a) and made.rms_px < 0.2  # the paper's 9 x 7 board
    # camera B in camera A's frame, against the truth
    ca, cb = rig.camera("A"), rig.camera("B")
    R_true = cb.R @ ca.R.T
    T_true = cb.t - R_true @ ca.t
    assert np.degrees(np.linalg.norm(cv2.Rodrigues(made.R @ R_true.T)[0])) < 0.02
    assert np.linalg.norm(made.T - T_true) * 1e3 < 0.05
    # exact observations of the maneuver through both cameras: the depth through the made
    # files matches the truth (2 mm) as the true files do
    obs = {}
    for name in "AB":
        cam, seen = rig.camera(name), []
        for i in range(rig.frames):
            s, d = rig.needle(i)
            uv = cam.project(np.stack([s, s + 5e-3 * d]), distort=False)
            seen.append(
                FrameObservation(
                    ok=True,
                    shoulder_px=uv[0],
                    direction_px=(uv[1] - uv[0]) / np.linalg.norm(uv[1] - uv[0]),
                    axis_px=uv[0],
                )
            )
        obs[name] = seen
    true = needle_offset(obs["A"], rig.camera_model("A"), obs["B"], rig.camera_model("B"))
    made_depth = needle_offset(obs["A"], made.camera_a, obs["B"], made.camera_b)
    assert true.depth_mm == pytest.approx(2.0, abs=1e-6)
    assert made_depth.depth_mm == pytest.approx(2.0, abs=0.02)


def test_stereo_refuses_unequal_views_and_missing_boards(views):
    rig = _rig()
    a, b = views[0][:3], views[1][:3]
    board = BoardSpec("chessboard", PATTERN[0], PATTERN[1], SQUARE_M * 1e3)
    with pytest.raises(StereoError, match="by order"):
        stereo_rig(_own(rig, "A"), _own(rig, "B"), a, b[:2], board)
    blank = [np.full_like(img, 200) for img in b]
    with pytest.raises(StereoError, match="needs 3 views"):
        stereo_rig(_own(rig, "A"), _own(rig, "B"), a, blank, board)


def test_camera_calibrate_stereo_writes_both_files(tmp_path, capsys, views):
    from rcmcal.cli.main import main
    from rcmcal.vision.camera_files import load_camera_model, save_camera_model

    rig = _rig()
    a, b = views
    names = {"A": [], "B": []}
    for name, views in (("A", a), ("B", b)):
        save_camera_model(tmp_path / f"{name}.yaml", _own(rig, name))
        for i, img in enumerate(views):
            path = tmp_path / f"{name}_{i}.png"
            cv2.imwrite(str(path), img)
            names[name].append(str(path))
    out_a, out_b = tmp_path / "A_rig.yaml", tmp_path / "B_rig.yaml"
    common = ["camera-calibrate", *names["A"], "--board", "chessboard:9x7:1.2"]
    rc = main(
        [
            *common,
            "--stereo",
            *names["B"],
            "--cameras",
            str(tmp_path / "A.yaml"),
            str(tmp_path / "B.yaml"),
            "-o",
            str(out_a),
            "--side-output",
            str(out_b),
            "--json",
        ]
    )
    assert rc == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["views_used"] == 4
    ma, mb = load_camera_model(out_a), load_camera_model(out_b)
    assert ma.has_rig_pose and mb.has_rig_pose
    own = _own(rig, "A")
    assert np.allclose(ma.K, own.K) and np.allclose(ma.plane_tvec, own.plane_tvec)
    # the rig frame is camera A's: its board's rig pose is its plane pose
    assert np.allclose(ma.rig_tvec, own.plane_tvec) and np.allclose(ma.rig_rvec, own.plane_rvec)
    # a missing --side-output is one line, exit 2, nothing written
    out_c = tmp_path / "C.yaml"
    rc = main(
        [
            *common,
            "--stereo",
            *names["B"],
            "--cameras",
            str(tmp_path / "A.yaml"),
            str(tmp_path / "B.yaml"),
            "-o",
            str(out_c),
        ]
    )
    assert rc == 2 and not out_c.exists()
    assert len(capsys.readouterr().err.strip().splitlines()) == 1
