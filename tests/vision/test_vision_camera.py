"""Camera model, camera files, the simulated rig, and Zhang calibration on rendered boards."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

from rcmcal.geometry.plane import Plane
from rcmcal.sim.checkerboard import look_at_board, render_checkerboard
from rcmcal.vision.calibrate_camera import (
    CalibrationError,
    calibrate_camera,
    parse_pattern,
    pixel_size_at_board,
)
from rcmcal.vision.camera import Camera, CameraModelError, plane_camera, plane_to_pixels
from rcmcal.vision.camera_files import load_camera, save_camera


def test_rig_conventions():
    """Camera on the +n side looking along -n; u along e1, v along -e2; paper defaults."""
    plane = Plane.from_normal([0.1, 0.2, 0.3], normal=[0.0, -1.0, 0.0], e1_hint=[1.0, 0.0, 0.0])
    assert np.allclose(np.cross(plane.e1, plane.e2), plane.normal)
    cam = plane_camera(plane)
    assert (cam.width, cam.height) == (4024, 3036)
    assert cam.pixel_size_m == pytest.approx(0.016e-3)
    assert cam.pixel_size_at(plane) == pytest.approx(0.016e-3, rel=1e-12)
    assert (cam.center_world - plane.origin) @ plane.normal > 0
    c = np.array([(4024 - 1) / 2, (3036 - 1) / 2])
    px = plane_to_pixels(cam, plane, np.array([[0.0, 0.0], [1e-3, 0.0], [0.0, 1e-3]]))
    assert np.allclose(px[0], c)
    assert np.allclose(px[1] - c, [62.5, 0.0])  # +e1 -> +u
    assert np.allclose(px[2] - c, [0.0, -62.5])  # +e2 -> -v: plane coords ~ (u, -v)
    world = plane.to_world(np.array([[1e-3, 2e-3]]))
    assert np.allclose(cam.project(world), plane_to_pixels(cam, plane, np.array([[1e-3, 2e-3]])))


def test_yaml_round_trip(tmp_path):
    cam = Camera(
        640,
        480,
        K=[[800, 0, 320], [0, 810, 240], [0, 0, 1]],
        dist=[-0.1, 0.01, 0, 0, 0],
        pixel_size_m=0.02e-3,
    )
    save_camera(tmp_path / "c.yaml", cam)
    back = load_camera(tmp_path / "c.yaml")
    assert np.allclose(back.K, cam.K) and np.allclose(back.dist, cam.dist)
    assert back.pixel_size_m == pytest.approx(cam.pixel_size_m)
    pts = np.array([[10.0, 20.0], [600.0, 400.0]])
    und = cam.undistort_pixels(pts)
    # distorting the undistorted points gives the measured ones back
    rays = np.hstack([(und - cam.K[:2, 2]) / np.diag(cam.K)[:2], np.ones((2, 1))])
    assert np.allclose(cam.project(rays), pts, atol=1e-6)


@pytest.mark.parametrize(
    "text, fragment",
    [
        ("[1, 2", "not valid YAML"),
        ("- 1\n- 2\n", "expected a mapping"),
        ("image_width: 10\nimage_height: 10\n", "missing key"),
        ("image_width: 10\nimage_height: 10\ncamera_matrix: [[0,0,5],[0,1,5],[0,0,1]]\n", "focal"),
        (
            "image_width: 10\nimage_height: 10\ncamera_matrix: [[1,0,5],[0,1,5],[0,0,1]]\n"
            "dist_coeffs: [1, 2, 3]\n",
            "dist_coeffs",
        ),
        ("image_width: 10\nimage_height: 10\ncamera_matrix: x\n", "malformed"),
    ],
)
def test_bad_camera_files(tmp_path, text, fragment):
    p = tmp_path / "c.yaml"
    p.write_text(text)
    with pytest.raises(CameraModelError, match=fragment):
        load_camera(p)


def test_parse_pattern():
    assert parse_pattern("9x7") == (9, 7)
    with pytest.raises(CalibrationError):
        parse_pattern("nine")


W, H = 1280, 960
Z = 0.1
PX = 0.02e-3


def _boards(dist, n=8, seed=0):
    f = Z / PX
    cam = Camera(W, H, K=[[f, 0, (W - 1) / 2 + 6], [0, f, (H - 1) / 2 - 4], [0, 0, 1]], dist=dist)
    rng = np.random.default_rng(seed)
    poses = [look_at_board(Z, (0.0, 0.0, 3.0), (0.0, 0.0))]  # first: in the needle plane
    for _ in range(n - 1):
        tilt = (rng.uniform(-30, 30), rng.uniform(-30, 30), rng.uniform(-30, 30))
        off = (rng.uniform(-0.005, 0.005), rng.uniform(-0.004, 0.004))
        poses.append(look_at_board(Z * rng.uniform(0.9, 1.1), tilt, off))
    images = [render_checkerboard(cam, R, t, seed=i) for i, (R, t) in enumerate(poses)]
    truth = pixel_size_at_board(cam.K, cv2.Rodrigues(poses[0][0])[0], poses[0][1], (9, 7), 1e-3)
    return cam, images, truth


@pytest.mark.slow
@pytest.mark.parametrize("dist", [[0, 0, 0, 0, 0], [-0.12, 0.08, 0.0, 0.0, 0.0]])
def test_calibration_pixel_size_within_half_percent(dist):
    cam, images, truth = _boards(np.array(dist, float))
    assert truth == pytest.approx(PX, rel=0.02)
    cal = calibrate_camera(images)
    assert cal.images_used == len(images)
    assert cal.rms_px < 0.3
    assert abs(cal.pixel_size_mm * 1e-3 / truth - 1) < 0.005
    assert np.allclose(cal.camera.K[:2, :2], cam.K[:2, :2], rtol=0.01)


@pytest.mark.slow
def test_camera_calibrate_cli_writes_a_camera_evaluate_accepts(tmp_path, cli):
    _, images, truth = _boards(np.zeros(5), n=6, seed=3)
    paths = []
    for i, img in enumerate(images):
        paths.append(str(tmp_path / f"board_{i}.png"))
        cv2.imwrite(paths[-1], img)
    # an image without a board is skipped (not the first)
    cv2.imwrite(str(tmp_path / "blank.png"), np.full((H, W), 128, np.uint8))
    out = tmp_path / "cam.yaml"
    r = cli(
        "camera-calibrate",
        *paths,
        tmp_path / "blank.png",
        "--pattern",
        "9x7",
        "--square-mm",
        "1.0",
        "-o",
        out,
        "--json",
    )
    assert r.code == 0, r.err
    doc = json.loads(r.out)
    assert {"images_used", "rms_px", "camera_matrix", "dist_coeffs", "pixel_size_mm"} <= set(doc)
    assert doc["images_used"] == 6
    assert abs(doc["pixel_size_mm"] * 1e-3 / truth - 1) < 0.005
    cam = load_camera(out)
    assert cam.pixel_size_m == pytest.approx(doc["pixel_size_mm"] * 1e-3)
    assert (cam.width, cam.height) == (W, H)


def test_camera_calibrate_bad_input(tmp_path, cli):
    blank = tmp_path / "blank.png"
    cv2.imwrite(str(blank), np.full((200, 300), 128, np.uint8))
    r = cli("camera-calibrate", blank)
    assert r.code == 2 and len(r.err_lines) == 1
    assert "no 9x7 board" in r.err and "Traceback" not in r.err
    r = cli("camera-calibrate", tmp_path / "missing.png")
    assert r.code == 2 and "no such file" in r.err
    _, images, _ = _boards(np.zeros(5), n=2)
    p = [str(tmp_path / f"b{i}.png") for i in range(2)]
    for path, img in zip(p, images):
        cv2.imwrite(path, img)
    r = cli("camera-calibrate", *p)
    assert r.code == 2 and "at least 3" in r.err


def test_segmenters_listing(cli):
    r = cli("segmenters", "--json")
    assert r.code == 0
    rows = json.loads(r.out)
    opencv = [r for r in rows if r["name"] == "opencv"]
    assert opencv and opencv[0]["available"] is True
    assert set(opencv[0]) >= {"name", "plugin", "description", "available"}
