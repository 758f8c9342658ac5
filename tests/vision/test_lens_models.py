"""Lens model choice on a public webcam recording (scikit-surgerybard, BSD-3; tests/data/webcam_bard).

ROS ``camera_calibration`` (1.17) calibrated these 12 views to fx 629.64, fy 626.75, cx 317.33,
cy 233.53 with 5 coefficients (issue 30): one of rcmcal's candidates, ``opencv5``.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from rcmcal.vision.calibrate_camera import CalibrationError, LensOptions, calibrate_camera
from rcmcal.vision.camera_files import load_camera_model, weak_camera_warning
from rcmcal.vision.camera_model import CameraModel
from rcmcal.vision.lens import MODEL_NAMES, canonical_order, choose_lens_model

DATA = Path(__file__).resolve().parents[1] / "data" / "webcam_bard"
BOARD = "chessboard:14x10:6"
#: ROS camera_calibration's answer on these views (issue 30).
ROS = {"fx": 629.64, "fy": 626.75, "cx": 317.33, "cy": 233.53}
NUMERIC = [DATA / f"calib.images.{i}.png" for i in range(12)]
GLOB = sorted(NUMERIC, key=lambda p: p.name)  # 0, 1, 10, 11, 2, ...
ENTRIES = {"fx": (0, 0), "fy": (1, 1), "cx": (0, 2), "cy": (1, 2)}


def _board():
    from rcmcal.vision.boards import parse_board

    return parse_board(BOARD)


@pytest.fixture(scope="module")
def numeric():
    return calibrate_camera(NUMERIC, board=_board())


def test_image_order_does_not_change_the_model_or_K(numeric):
    assert GLOB != NUMERIC
    glob = calibrate_camera(GLOB, board=_board())
    assert glob.distortion_model == numeric.distortion_model
    np.testing.assert_allclose(glob.camera.K, numeric.camera.K, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(glob.camera.dist, numeric.camera.dist, atol=1e-12)
    assert glob.intrinsics_std == pytest.approx(numeric.intrinsics_std, rel=1e-6)
    assert glob.views == [str(p) for p in GLOB]  # reported in the order given


def test_every_candidate_is_listed_and_sigma_covers_the_plausible_ones(numeric):
    doc = numeric.to_json()
    names = [c["model"] for c in doc["model_candidates"]]
    assert names == list(MODEL_NAMES)
    assert doc["lens_model"] in doc["plausible_models"]
    K, sd = numeric.camera.K, numeric.intrinsics_std
    best = min(c["cv_rms_px"] for c in doc["model_candidates"] if not c["refused"])
    for cand in doc["model_candidates"]:
        assert "cx" in cand and "cx_std" in cand and cand["cv_rms_px"] is not None
        if cand["model"] in doc["plausible_models"]:
            assert not cand["refused"]
            assert cand["cv_rms_px"] >= best
            for key in ("cx", "cy", "fx", "fy"):
                i, j = ENTRIES[key]
                assert abs(cand[key] - K[i, j]) <= 3 * sd[key] + 1e-9, (cand["model"], key)
    # the fit's own sigma alone does not cover them: the model choice is in the reported one
    assert any(sd[k] > numeric.intrinsics_std_fit[k] * 1.5 for k in ("cx", "cy"))


def test_ros_answer_is_the_plausible_opencv5_candidate(numeric):
    """ROS's 5-coefficient answer is rcmcal's opencv5 candidate (within 1.5 px: another corner
    refinement), which is plausible, so covered by the reported 3 sigma (test above)."""
    doc = numeric.to_json()
    opencv5 = next(c for c in doc["model_candidates"] if c["model"] == "opencv5")
    assert "opencv5" in doc["plausible_models"]
    assert len(opencv5["dist_coeffs"]) == 5
    for key, value in ROS.items():
        assert abs(opencv5[key] - value) < 1.5, key


def test_forced_model_and_the_camera_file(cli, tmp_path):
    out = tmp_path / "cam.yaml"
    r = cli("camera-calibrate", *NUMERIC, "--board", BOARD, "--model", "opencv5",
            "--plane-image", NUMERIC[3], "-o", out, "--json")  # fmt: skip
    assert r.code == 0, r.err
    doc = json.loads(r.out)
    assert doc["lens_model"] == "opencv5" and doc["lens_model_chosen_by"] == "--model"
    assert doc["plane_image"] == str(NUMERIC[3]) and doc["plane_image_chosen_by"] == "--plane-image"
    assert len(doc["dist_coeffs"]) == 5 and abs(doc["dist_coeffs"][0]) > 0
    text = out.read_text()
    assert 'lens_model: "opencv5"' in text and "model_candidates:" in text and "k1k2p:" in text
    model = load_camera_model(out)
    assert model.quality == "good" and model.lens_model == "opencv5"
    assert weak_camera_warning(model) is None


def test_plane_image_sets_the_plane_pose(numeric):
    other = calibrate_camera(NUMERIC, board=_board(), plane_image=str(NUMERIC[5]))
    np.testing.assert_allclose(other.camera.K, numeric.camera.K, rtol=1e-12)
    assert not np.allclose(other.model.plane_tvec, numeric.model.plane_tvec)
    assert numeric.plane_image_chosen_by == "the first image"
    with pytest.raises(CalibrationError, match="not one of the images"):
        calibrate_camera(NUMERIC[:4], board=_board(), plane_image=str(NUMERIC[6]))


def test_unusable_forced_model_is_one_line(cli):
    r = cli("camera-calibrate", *NUMERIC, "--board", BOARD, "--model", "rational")
    assert r.code == 2 and len(r.err_lines) == 1, r.err
    assert "--model rational is unusable" in r.err and "camera file the" not in r.err
    r = cli("camera-calibrate", *NUMERIC[:3], "--board", BOARD, "--subpix-window", "10")
    assert r.code == 2 and len(r.err_lines) == 1 and "odd" in r.err


def test_choice_falls_back_to_the_best_valid_model():
    """A model refused by the check (here: every fit without distortion, as if it folded) is
    never chosen, and says why."""
    from rcmcal.vision.boards import detect
    from rcmcal.vision.frames import read_frame

    board = _board()
    found = [detect(board, read_frame(p)) for p in NUMERIC[:8]]
    img = [v.image_points.astype(np.float32).reshape(-1, 1, 2) for v in found]
    obj = [v.object_points.astype(np.float32) for v in found]
    order = canonical_order([v.image_points for v in found])
    obj, img = [obj[i] for i in order], [img[i] for i in order]

    def check(fit):
        return "folds inside the frame" if not np.any(np.asarray(fit[2]) != 0) else ""

    choice = choose_lens_model(obj, img, (640, 480), check=check)
    assert choice.name != "pinhole"
    assert choice.candidates["pinhole"].refused == "folds inside the frame"
    assert not choice.chosen.refused
    with pytest.raises(ValueError, match="--model pinhole is unusable: folds"):
        choose_lens_model(obj, img, (640, 480), check=check, forced="pinhole")


def test_weak_camera_file_warns():
    K = [[600.0, 0, 320], [0, 600.0, 240], [0, 0, 1]]
    weak = CameraModel(640, 480, K, source="cam.yaml", quality="weak")
    assert "cam.yaml" in weak_camera_warning(weak) and "weak" in weak_camera_warning(weak)
    assert weak_camera_warning(CameraModel(640, 480, K)) is None


def test_lens_options_are_checked():
    with pytest.raises(CalibrationError, match="not one of"):
        LensOptions(model="fisheye")


def test_opencv_settings_fix_the_aspect_ratio_and_the_window(numeric):
    """``--fix-aspect-ratio --subpix-window 11`` as OpenCV's calibration sample: fx = fy, and
    the corners (so K) move by less than a pixel from the default window's."""
    cal = calibrate_camera(NUMERIC, board=_board(), lens=LensOptions("opencv5", True, 5))
    K = cal.camera.K
    assert K[0, 0] == K[1, 1] and cal.distortion_model == "opencv5"
    opencv5 = next(c for c in numeric.to_json()["model_candidates"] if c["model"] == "opencv5")
    assert 0 < abs(K[0, 2] - opencv5["cx"]) < 5 and abs(K[0, 0] - opencv5["fx"]) / K[0, 0] < 0.02


def test_calibrate_warns_of_a_weak_camera_file(cli, tmp_path):
    """``calibrate`` names the weak file as it loads it (here before refusing the other plane's
    camera file, made for another resolution)."""
    import cv2

    from rcmcal.geometry.plane import Plane
    from rcmcal.vision.camera import plane_camera
    from rcmcal.vision.camera_files import save_camera_model

    for i in range(2):
        cv2.imwrite(str(tmp_path / f"frame_{i:04d}.png"), np.zeros((48, 64), np.uint8))
    plane = Plane(np.zeros(3), np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]))
    for name, (w, h), extra in (("weak", (64, 48), {"quality": "weak"}), ("big", (640, 480), {})):
        model = CameraModel.from_camera(plane_camera(plane, 1e-4, w, h, 0.15))
        save_camera_model(tmp_path / f"{name}.yaml", model, extra)
    r = cli("calibrate", "eye5dof", "-o", tmp_path / "arm.urdf", "--camera-driver", "opencv",
            "--camera-option", f"source={tmp_path}/frame_%04d.png",
            "--camera", f"xz={tmp_path}/weak.yaml", "--camera", f"xy={tmp_path}/big.yaml")  # fmt: skip
    assert r.code == 2 and not (tmp_path / "arm.urdf").exists()
    assert "plane xz: camera file" in r.err and "quality: weak" in r.err
