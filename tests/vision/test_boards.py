"""Calibration boards and a calibration that states its uncertainty (issue 22): ChArUco from
partial views, OpenCV's public ChArUco photos against their published camera, rejection
reasons, intrinsics_std against the truth, bad boards as one line and exit 2."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from rcmcal.sim.checkerboard import look_at_board, render_checkerboard
from rcmcal.vision.boards import BoardError, detect, parse_board
from rcmcal.vision.calibrate_camera import calibrate_camera
from rcmcal.vision.calibration_quality import outlier_views
from rcmcal.vision.camera import Camera
from rcmcal.vision.camera_files import load_camera_model, save_camera_model

DATA = Path(__file__).resolve().parents[1] / "data" / "charuco_opencv"
W, H = 1006, 759
F = 2343.75  # 150 mm away at 0.064 mm per pixel: a narrow lens
Z = 0.15
CHARUCO = "charuco:7x5:6:4:DICT_4X4_50"


def _camera(k1: float = 0.0) -> Camera:
    K = np.array([[F, 0, 0.5 * W + 3.2], [0, F, 0.5 * H - 2.1], [0, 0, 1]])
    return Camera(W, H, K, np.array([k1, 0, 0, 0, 0.0]))


def _poses(n: int, seed: int, spread_m: float, square_m: float, pattern: tuple[int, int]):
    rng = np.random.default_rng(seed)
    poses = [look_at_board(Z, (0.0, 0.0, 0.0), (0.0, 0.0), pattern, square_m)]
    for _ in range(n - 1):
        tilt = (rng.uniform(-40, 40), rng.uniform(-40, 40), rng.uniform(-30, 30))
        off = (rng.uniform(-spread_m, spread_m), rng.uniform(-0.75 * spread_m, 0.75 * spread_m))
        poses.append(look_at_board(Z * rng.uniform(0.9, 1.1), tilt, off, pattern, square_m))
    return poses


def render_charuco(cam: Camera, R: np.ndarray, t: np.ndarray, board_text: str, seed: int):
    """A grey 8-bit view of a ChArUco board at pose (R, t) board -> camera (m) through a
    pinhole (each pixel traced back to the board), blurred and noisy."""
    board = parse_board(board_text)
    ppm = 40_000.0  # texture pixels per metre (0.025 mm): finer than the image
    cb = cv2.aruco.CharucoBoard(
        (board.cols, board.rows),
        board.square_mm * 1e-3,
        board.marker_mm * 1e-3,
        cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, board.dictionary)),
    )
    tw, th = (
        int(board.cols * board.square_mm * 1e-3 * ppm),
        int(board.rows * board.square_mm * 1e-3 * ppm),
    )
    texture = cv2.GaussianBlur(cb.generateImage((tw, th), marginSize=0), (0, 0), 1.2)
    uu, vv = np.meshgrid(np.arange(W, dtype=np.float64), np.arange(H, dtype=np.float64))
    assert not np.any(cam.dist), "a pinhole: each pixel's ray is K^-1 (u, v, 1)"
    xy = np.stack([(uu.ravel() - cam.K[0, 2]) / F, (vv.ravel() - cam.K[1, 2]) / F], 1)
    Hm = np.column_stack([R[:, 0], R[:, 1], t])  # normalized ray ~ H (a, b, 1)
    ab = np.linalg.solve(Hm, np.column_stack([xy, np.ones(len(xy))]).T)
    a, b = ab[0] / ab[2], ab[1] / ab[2]
    # board y runs down the texture (OpenCV's board image): texture row = b * ppm
    map_x = (a * ppm - 0.5).reshape(H, W).astype(np.float32)
    map_y = (b * ppm - 0.5).reshape(H, W).astype(np.float32)
    img = cv2.remap(texture, map_x, map_y, cv2.INTER_LINEAR, borderValue=200).astype(np.float32)
    img = cv2.GaussianBlur(img, (0, 0), 0.8)
    img = 40 + 0.75 * img + np.random.default_rng(seed).normal(0, 1.5, img.shape)
    return np.clip(img, 0, 255).astype(np.uint8)


def test_parse_board():
    b = parse_board("charuco:5x7:40:20:DICT_6X6_250")
    assert (b.kind, b.cols, b.rows, b.square_mm, b.marker_mm) == ("charuco", 5, 7, 40, 20)
    assert parse_board(b.text()) == b
    assert parse_board("chessboard:9x7:1").text() == "chessboard:9x7:1"
    for bad in ("charuco:5x7:40:50:DICT_6X6_250", "charuco:5x7:40:20:DICT_NOPE", "grid:9x7:1"):
        with pytest.raises(BoardError):
            parse_board(bad)


@pytest.mark.slow
def test_charuco_partial_views_recover_the_known_camera():
    cam = _camera()
    board = parse_board(CHARUCO)
    poses = _poses(10, seed=3, spread_m=0.028, square_m=6e-3, pattern=(8, 6))
    views = [render_charuco(cam, R, t, CHARUCO, i) for i, (R, t) in enumerate(poses)]
    partial = 0
    for v in views[1:]:
        found = detect(board, v)
        if not isinstance(found, str) and len(found.image_points) < 24:
            partial += 1
    assert partial >= 2  # views with part of the board out of the frame are used
    cal = calibrate_camera(views, board=board)
    assert cal.images_used >= 8
    fx, fy = cal.model.K[0, 0], cal.model.K[1, 1]
    assert abs(fx / F - 1) < 0.002 and abs(fy / F - 1) < 0.002, (fx, fy)
    sd = cal.intrinsics_std
    assert abs(cal.model.K[0, 2] - cam.K[0, 2]) < 3 * sd["cx"] + 0.05
    assert abs(cal.model.K[1, 2] - cam.K[1, 2]) < 3 * sd["cy"] + 0.05


@pytest.mark.slow
@pytest.mark.parametrize("k1", [0.0, -0.14])  # a pinhole, and the known lens (k1 = -0.14)
def test_chessboard_truth_within_three_sigma(tmp_path, k1):
    cam = _camera(k1)
    poses = _poses(14, seed=7, spread_m=0.02, square_m=2e-3, pattern=(9, 7))
    views = [render_checkerboard(cam, R, t, (9, 7), 2e-3, seed=i) for i, (R, t) in enumerate(poses)]
    cal = calibrate_camera(views, pattern=(9, 7), square_mm=2.0)
    K, sd = cal.model.K, cal.intrinsics_std
    assert set(sd) >= {"fx", "fy", "cx", "cy", "k1"} and all(v >= 0 for v in sd.values())
    assert abs(K[0, 0] / F - 1) < 0.002 and abs(K[1, 1] / F - 1) < 0.002
    assert abs(K[0, 2] - cam.K[0, 2]) < 3 * sd["cx"], (K[0, 2], sd["cx"])
    assert abs(K[1, 2] - cam.K[1, 2]) < 3 * sd["cy"], (K[1, 2], sd["cy"])
    # the distortion at the true K: undistorted with estimated vs true coefficients
    u, v = np.meshgrid(np.linspace(0.1 * W, 0.9 * W, 15), np.linspace(0.1 * H, 0.9 * H, 15))
    pts = np.stack([u.ravel(), v.ravel()], 1).reshape(-1, 1, 2)
    a = cv2.undistortPoints(pts, cam.K, cal.model.dist, P=cam.K)
    b = cv2.undistortPoints(pts, cam.K, cam.dist, P=cam.K)
    assert np.abs(a - b).max() < 0.5
    assert len(cal.per_view_rms_px) == cal.images_used
    save_camera_model(tmp_path / "cam.yaml", cal.model)
    assert load_camera_model(tmp_path / "cam.yaml").intrinsics_std == pytest.approx(sd)


@pytest.mark.slow
def test_public_charuco_photos_match_the_published_calibration(cli):
    """OpenCV's own sample (Apache-2.0, tests/data/charuco_opencv): its published focal length
    and principal point lie within 3 reported sigma of rcmcal's; RMS at most 0.25 px."""
    fs = cv2.FileStorage(str(DATA / "tutorial_camera_charuco.yml"), cv2.FILE_STORAGE_READ)
    published = fs.getNode("camera_matrix").mat()
    images = sorted(DATA.glob("img_0*.jpg"))
    r = cli("camera-calibrate", *images, "--board", "charuco:5x7:40:20:DICT_6X6_250", "--json")
    assert r.code == 0, r.err
    doc = json.loads(r.out)
    K, sd = np.array(doc["camera_matrix"]), doc["intrinsics_std"]
    assert doc["rms_px"] <= 0.25
    for name, (i, j) in {"fx": (0, 0), "fy": (1, 1), "cx": (0, 2), "cy": (1, 2)}.items():
        assert abs(K[i, j] - published[i, j]) <= 3 * sd[name], name
    assert len(doc["per_view_rms_px"]) == 4
    assert any("weakly determined" in w for w in doc["warnings"])  # four near-parallel views


@pytest.mark.slow
def test_wrong_dictionary_is_one_line(cli):
    images = sorted(DATA.glob("img_0*.jpg"))
    r = cli("camera-calibrate", *images, "--board", "charuco:5x7:40:20:DICT_4X4_50")
    assert r.code == 2 and len(r.err_lines) == 1, r.err
    assert "DICT_6X6_250" in r.err and "DICT_4X4_50" in r.err


@pytest.mark.slow
def test_board_cut_by_the_edge_says_so():
    cam = _camera()
    board = parse_board("chessboard:9x7:2")
    R, t = look_at_board(Z, (0.0, 0.0, 0.0), (0.029, 0.0), (9, 7), 2e-3)
    reason = detect(board, render_checkerboard(cam, R, t, (9, 7), 2e-3))
    assert isinstance(reason, str) and "cut by the frame's edge" in reason


def test_bad_boards_are_one_line(cli, tmp_path):
    cam = _camera()
    blank = tmp_path / "blank.png"
    cv2.imwrite(str(blank), np.full((H, W), 128, np.uint8))
    r = cli("camera-calibrate", blank, blank, blank, "--board", "chessboard:9x7:2")
    assert r.code == 2 and len(r.err_lines) == 1 and "no 9x7 board found" in r.err
    R, t = look_at_board(Z, (20.0, 0.0, 0.0), (0.0, 0.0), (9, 7), 2e-3)
    one = tmp_path / "one.png"
    cv2.imwrite(str(one), render_checkerboard(cam, R, t, (9, 7), 2e-3))
    r = cli("camera-calibrate", one, blank, blank, "--board", "chessboard:9x7:2")
    assert r.code == 2 and len(r.err_lines) == 1 and "only 1 image" in r.err
    r = cli("camera-calibrate", one, "--board", "chessboard:9x7:2", "--pattern", "9x7")
    assert r.code == 2 and len(r.err_lines) == 1 and "not both" in r.err


def test_far_views_are_flagged():
    assert outlier_views([0.1, 0.11, 0.09, 0.12, 0.6]) == [4]
    assert outlier_views([0.1, 0.11, 0.09, 0.12]) == []
