"""The camera model per plane: its files, its plane map, and measuring through it.

Accuracy cases render a pivot maneuver through a pinhole camera at Z = 150 mm (tilted and/or
with radial distortion moving the image corner by 1 %), then evaluate the same frames twice:
through the pixel size (the orthographic fallback, the pixel size at the plane's centre) and
through the camera model. Truth: the shared estimator on the maneuver's exact 2-D geometry.
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from rcmcal_plugins.opencv_segmenter import OpenCVSegmenter

from rcmcal.geometry.plane import Plane
from rcmcal.sim.checkerboard import look_at_board, render_checkerboard
from rcmcal.sim.looks import LOOKS
from rcmcal.sim.maneuver import stage_maneuver, truth_of
from rcmcal.sim.render import NeedleRenderer
from rcmcal.vision.calibrate_camera import calibrate_camera
from rcmcal.vision.camera import CameraModelError, plane_camera, radial_k1_for_corner_shift
from rcmcal.vision.camera_files import camera_model_text, load_camera_model, save_camera_model
from rcmcal.vision.camera_model import CameraModel
from rcmcal.vision.evaluate import evaluate_frames

#: What ``--segmenter opencv`` resolves to.
SEGMENTER = OpenCVSegmenter()

W, H, PX = 1006, 759, 0.064e-3  # quarter of the paper's sensor, 10 px across the needle
Z = 0.15
PLANE = Plane(np.zeros(3), np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]))


def _camera(tilt=(0.0, 0.0), corner_shift=0.0, off_axis_mm=0.0, center=(0.0, 0.0), **kw):
    w, h, px = kw.get("width", W), kw.get("height", H), kw.get("pixel_size_m", PX)
    centre = (center[0] + off_axis_mm * 1e-3, center[1])
    cam = plane_camera(PLANE, px, w, h, Z, center=centre)
    k1 = radial_k1_for_corner_shift(cam, corner_shift)
    return plane_camera(PLANE, px, w, h, Z, center=centre, tilt_deg=tilt, dist=[k1, 0, 0, 0, 0])


# ---- files ----------------------------------------------------------------------------------------


def test_filestorage_file_is_read_by_opencv_and_back(tmp_path):
    cam = _camera(tilt=(8.0, -4.0), corner_shift=-0.01)
    model = CameraModel.from_camera(cam, rms_px=0.12)
    path = tmp_path / "cam.yaml"
    save_camera_model(path, model, {"pixel_size_mm": 0.064})
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    assert np.allclose(fs.getNode("camera_matrix").mat(), cam.K)
    assert np.allclose(fs.getNode("distortion_coefficients").mat().ravel(), cam.dist)
    assert int(fs.getNode("image_width").real()) == W
    assert np.allclose(fs.getNode("plane_tvec").mat().ravel(), cam.t)
    assert fs.getNode("rms_px").real() == pytest.approx(0.12)
    fs.release()
    back = load_camera_model(path)
    assert np.allclose(back.K, model.K) and np.allclose(back.dist, model.dist)
    assert np.allclose(back.plane_rvec, model.plane_rvec)
    assert np.allclose(back.plane_tvec, model.plane_tvec)
    assert back.rms_px == pytest.approx(0.12) and back.pixel_size_mm == pytest.approx(0.064)


def test_file_written_by_opencv_is_read(tmp_path):
    path = tmp_path / "opencv.yaml"
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
    fs.write("image_width", 640)
    fs.write("image_height", 480)
    fs.write("camera_matrix", np.array([[800.0, 0, 320], [0, 800, 240], [0, 0, 1]]))
    fs.write("distortion_coefficients", np.array([[-0.1, 0.01, 0, 0, 0]]))
    fs.write("plane_rvec", np.zeros((3, 1)))
    fs.write("plane_tvec", np.array([[0.0], [0.0], [0.15]]))
    fs.release()
    model = load_camera_model(path)
    assert model.has_plane and model.dist[0] == pytest.approx(-0.1)
    assert model.nominal_pixel_size_mm() == pytest.approx(0.15e3 / 800, rel=1e-6)


ROS_CAMERA_INFO = """\
image_width: 640
image_height: 480
camera_name: narrow_stereo
camera_matrix:
  rows: 3
  cols: 3
  data: [800.0, 0.0, 321.5, 0.0, 805.0, 239.5, 0.0, 0.0, 1.0]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [-0.12, 0.03, 0.001, -0.002, 0.0]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
projection_matrix:
  rows: 3
  cols: 4
  data: [800.0, 0.0, 321.5, 0.0, 0.0, 805.0, 239.5, 0.0, 0.0, 0.0, 1.0, 0.0]
"""


def test_ros_camera_info_is_read(tmp_path):
    path = tmp_path / "camera_info.yaml"
    path.write_text(ROS_CAMERA_INFO)
    model = load_camera_model(path)
    assert model.K[1, 1] == 805.0 and model.dist[3] == -0.002 and not model.has_plane
    with pytest.raises(CameraModelError, match="no plane pose"):
        model.homography()
    path.write_text(
        ROS_CAMERA_INFO + "plane_rvec: {rows: 3, cols: 1, data: [0, 0, 0]}\n"
        "plane_tvec: {rows: 3, cols: 1, data: [0, 0, 0.2]}\n"
    )
    assert load_camera_model(path).has_plane


def test_text_is_filestorage():
    text = camera_model_text(CameraModel.from_camera(_camera()))
    assert text.startswith("%YAML:1.0\n---\n") and "!!opencv-matrix" in text


# ---- the plane map --------------------------------------------------------------------------------


@pytest.mark.parametrize("tilt, shift", [((0, 0), 0.0), ((12, -7), -0.01), ((0, 20), 0.01)])
def test_pixels_map_back_to_plane_points(tilt, shift):
    """Distorted pixels of plane points come back as those points (mm, right-handed)."""
    cam = _camera(tilt=tilt, corner_shift=shift)
    model = CameraModel.from_camera(cam)
    rng = np.random.default_rng(0)
    pts_m = rng.uniform(-0.02, 0.02, (50, 2))
    px = cam.project(PLANE.to_world(pts_m))
    back = model.ideal_to_plane_mm(model.undistort_pixels(px))
    assert np.max(np.abs(back - pts_m * 1e3)) < 1e-6
    assert np.allclose(model.plane_mm_to_image(pts_m * 1e3), px, atol=1e-6)


def test_board_frame_seen_from_the_camera_is_right_handed():
    """Board frames from cv2.calibrateCamera (z away from the camera) give (x, -y)."""
    R, t = look_at_board(Z)
    rvec = cv2.Rodrigues(R)[0].ravel()
    model = CameraModel(W, H, _camera().K, np.zeros(5), rvec, t)
    a, b, c = model.ideal_to_plane_mm(np.array([[500.0, 300.0], [600.0, 300.0], [500.0, 200.0]]))
    assert (b - a)[0] > 0 and abs((b - a)[1]) < 1e-9  # +u -> +x
    assert (c - a)[1] > 0 and abs((c - a)[0]) < 1e-9  # -v (up in the image) -> +y


# ---- measuring through the model -------------------------------------------------------------------


def _maneuver():
    return stage_maneuver(needle_angle=np.pi, lateral_offset=0.8e-3, frames=16)


def _frames(m, cam, seed=1):
    look = LOOKS["default"].with_(blur_sigma_px=0.6)
    renderer = NeedleRenderer(cam, PLANE, look, seed)
    return [renderer.render(s, d, m.needle_length) for s, d in zip(m.shoulders, m.directions)]


def _centre(m):
    return tuple(np.mean(m.shoulders + 0.5 * m.needle_length * m.directions, axis=0))


def _both(frames, model):
    by_px = evaluate_frames(
        frames,
        pixel_size_mm=model.nominal_pixel_size_mm(),
        needle_length_mm=35.0,
        segmenter=SEGMENTER,
    )
    by_model = evaluate_frames(
        frames, needle_length_mm=35.0, camera_model=model, segmenter=SEGMENTER
    )
    assert by_model["scale"] == "camera" and by_px["scale"] == "pixel_size"
    return by_px, by_model


def test_fronto_parallel_lensless_camera_gives_the_pixel_size_result():
    m = _maneuver()
    cam = _camera(center=_centre(m))
    by_px, by_model = _both(_frames(m, cam), CameraModel.from_camera(cam))
    assert by_model["rcm_to_tip_mm"] == pytest.approx(by_px["rcm_to_tip_mm"], abs=1e-6)
    assert by_model["deviation_deg"] == pytest.approx(by_px["deviation_deg"], abs=1e-6)
    assert np.allclose(by_model["rcm_px"], by_px["rcm_px"], atol=1e-3)


@pytest.mark.slow
@pytest.mark.parametrize(
    "tilt, shift, off_axis_mm, min_bias_mm",
    [
        ((0.0, 0.0), -0.01, 0.0, 0.02),  # barrel lens: corner 1 % in
        ((0.0, 0.0), 0.01, 0.0, 0.02),  # pincushion lens
        ((10.0, 0.0), 0.0, 0.0, 0.05),  # tilted 10 degrees: perspective
        ((10.0, 5.0), -0.01, 0.0, 0.05),  # both
        ((0.0, 0.0), -0.01, 10.0, 0.005),  # the needle 10 mm off the optical axis, with a lens
    ],
)
def test_camera_model_removes_the_pixel_size_bias(tilt, shift, off_axis_mm, min_bias_mm):
    m = _maneuver()
    truth = truth_of(m)
    cam = _camera(tilt, shift, off_axis_mm, center=_centre(m))
    by_px, by_model = _both(_frames(m, cam), CameraModel.from_camera(cam))
    err_px = by_px["rcm_to_tip_mm"] - truth["rcm_to_tip_mm"]
    err = by_model["rcm_to_tip_mm"] - truth["rcm_to_tip_mm"]
    assert abs(err_px) > min_bias_mm, err_px  # the orthographic model is off ...
    assert abs(err) < 0.01, (err, err_px)  # ... the camera model is not
    assert abs(by_model["deviation_deg"] - truth["deviation_deg"]) < 0.1
    pivot_px = cam.project(PLANE.to_world(np.array([truth["rcm_m"]])))[0]
    assert np.linalg.norm(np.array(by_model["rcm_px"]) - pivot_px) < 0.5


# ---- camera-calibrate recovers the camera and the plane ---------------------------------------------


def _board_views(cam, n=10, seed=0):
    """Board views through ``cam``: the first lies in the needle's plane (z = 0, e1, e2)."""
    rng = np.random.default_rng(seed)
    # the plane's board: origin at the plane point (0, 0), x along e1, y along -e2 (z away)
    R0 = cam.R @ np.stack([PLANE.e1, -PLANE.e2, -PLANE.normal], axis=1)
    poses = [(R0, cam.t.copy())]
    for _ in range(n - 1):
        tilt = (rng.uniform(-35, 35), rng.uniform(-35, 35), rng.uniform(-40, 40))
        off = (rng.uniform(-0.012, 0.012), rng.uniform(-0.009, 0.009))
        poses.append(look_at_board(Z * rng.uniform(0.9, 1.1), tilt, off, (9, 7), 2e-3))
    return [render_checkerboard(cam, R, t, (9, 7), 2e-3, seed=i) for i, (R, t) in enumerate(poses)]


@pytest.mark.slow
def test_calibration_recovers_camera_and_plane_and_measures_through_it():
    cam = _camera(tilt=(6.0, 0.0), corner_shift=-0.01, center=(0.0, 0.0))
    views = _board_views(cam)
    cal = calibrate_camera(views, pattern=(9, 7), square_mm=2.0)
    model = cal.model
    assert cal.rms_px < 0.2
    assert np.allclose(np.diag(model.K)[:2], np.diag(cam.K)[:2], rtol=0.002)
    # the plane pose: plane points land within 0.05 mm of where the true camera puts them
    pts_mm = np.array([[-15.0, -10.0], [15.0, -10.0], [0.0, 0.0], [15.0, 12.0]])
    px = cam.project(PLANE.to_world(pts_mm * 1e-3))
    back = model.ideal_to_plane_mm(model.undistort_pixels(px))
    assert np.max(np.linalg.norm(back - pts_mm, axis=1)) < 0.05


def _displacement(model_or_cam, pts):
    return model_or_cam.undistort_pixels(pts) - pts


@pytest.mark.slow
@pytest.mark.parametrize("shift, allowed", [(0.0, {"pinhole", "k1"}), (-0.01, {"k1", "k1k2"})])
def test_distortion_model_chosen_by_evidence(shift, allowed):
    """No spurious k2/k3: the implied undistortion is within 0.5 px over the central 80 %."""
    cam = _camera(corner_shift=shift)
    cal = calibrate_camera(_board_views(cam, seed=4), pattern=(9, 7), square_mm=2.0)
    assert cal.distortion_model in allowed, (cal.distortion_model, cal.holdout_rms_px)
    u, v = np.meshgrid(np.linspace(0.1 * W, 0.9 * W, 15), np.linspace(0.1 * H, 0.9 * H, 15))
    pts = np.stack([u.ravel(), v.ravel()], axis=1)
    err = _displacement(cal.model, pts) - _displacement(cam, pts)
    assert np.max(np.linalg.norm(err, axis=1)) < 0.5


@pytest.mark.slow
def test_parallel_views_are_refused(cli, tmp_path):
    cam = _camera()
    paths = []
    for i in range(4):
        R, t = look_at_board(
            Z * (1 + 0.03 * i), (0.0, 0.0, 0.0), (0.004 * i - 0.006, 0.0), (9, 7), 2e-3
        )
        paths.append(tmp_path / f"b{i}.png")
        cv2.imwrite(str(paths[-1]), render_checkerboard(cam, R, t, (9, 7), 2e-3, seed=i))
    r = cli("camera-calibrate", *paths, "--square-mm", "2", "-o", tmp_path / "cam.yaml")
    assert r.code == 2 and len(r.err_lines) == 1 and "parallel" in r.err
    assert not (tmp_path / "cam.yaml").exists()


@pytest.mark.slow
def test_evaluate_through_a_calibrated_camera_file(cli, tmp_path):
    """Boards and needle through one tilted, distorted camera: camera-calibrate, then evaluate."""
    import json

    from rcmcal.sim.frame_files import write_frames

    m = _maneuver()
    truth = truth_of(m)
    cam = _camera(tilt=(8.0, 0.0), corner_shift=-0.01, center=(0.0, 0.0))
    boards = []
    for i, img in enumerate(_board_views(cam, seed=7)):
        boards.append(tmp_path / f"board_{i}.png")
        cv2.imwrite(str(boards[-1]), img)
    out = tmp_path / "cam.yaml"
    r = cli(
        "camera-calibrate", *boards, "--pattern", "9x7", "--square-mm", "2", "-o", out, "--json"
    )
    assert r.code == 0, r.err
    write_frames(tmp_path / "frames", _frames(m, cam))
    common = ("evaluate", tmp_path / "frames", "--needle-length-mm", "35", "--json")
    by_model = json.loads(cli(*common, "--camera", out).out)
    pixel = json.loads(r.out)["pixel_size_mm"]
    by_px = json.loads(cli(*common, "--pixel-size-mm", pixel).out)
    err = by_model["rcm_to_tip_mm"] - truth["rcm_to_tip_mm"]
    err_px = by_px["rcm_to_tip_mm"] - truth["rcm_to_tip_mm"]
    assert abs(err) < 0.01 and abs(err_px) > 0.05, (err, err_px)


# ---- thick parts: the hub face seen obliquely --------------------------------------------------------


@pytest.mark.slow
@pytest.mark.parametrize("hub_off_axis_mm", [5.0, 10.0, 15.0])
def test_thick_part_model_removes_the_oblique_face_bias(hub_off_axis_mm):
    """Needle and hub rendered as cylinders in perspective; the hub 5-15 mm off the axis."""
    m = _maneuver()
    truth = truth_of(m)
    shoulder = np.mean(m.shoulders, axis=0)
    cam = _camera(center=tuple(shoulder - [hub_off_axis_mm * 1e-3, 0.0]))
    look = LOOKS["default"].with_(blur_sigma_px=0.6)
    renderer = NeedleRenderer(cam, PLANE, look, 1, solids=True)
    frames = [renderer.render(s, d, m.needle_length) for s, d in zip(m.shoulders, m.directions)]
    model = CameraModel.from_camera(cam)
    flat = evaluate_frames(frames, needle_length_mm=35.0, camera_model=model, segmenter=SEGMENTER)
    hub_mm = 2e3 * look.hub_front_radius_m
    thick = evaluate_frames(
        frames,
        needle_length_mm=35.0,
        camera_model=model,
        hub_diameter_mm=hub_mm,
        segmenter=SEGMENTER,
    )
    bias = flat["rcm_to_tip_mm"] - truth["rcm_to_tip_mm"]
    err = thick["rcm_to_tip_mm"] - truth["rcm_to_tip_mm"]
    # the face moves by up to x r / Z: 0.03 mm at 5 mm, 0.09 mm at 15 mm (r = 0.9 mm, Z = 150)
    assert bias > 0.3 * hub_off_axis_mm * 0.9 / 150, bias
    assert abs(err) < 0.01, (err, bias)


def test_hub_diameter_needs_a_camera_model():
    from rcmcal.vision.evaluate import VisionInputError

    with pytest.raises(VisionInputError, match="camera model"):
        evaluate_frames(
            [np.zeros((64, 64), np.uint8)],
            pixel_size_mm=0.05,
            hub_diameter_mm=1.8,
            segmenter=SEGMENTER,
        )


def test_chord_of_a_fronto_ray_is_the_flat_silhouette():
    from rcmcal.vision.thick_parts import chord_offsets

    s = np.linspace(-1.0, 1.0, 5)
    inside, lo, hi = chord_offsets(s, 1.0, np.zeros(5), np.zeros(5))
    assert np.allclose(inside, 1.0 - np.abs(s)) and np.allclose(lo, 0) and np.allclose(hi, 0)
    # a ray sloping along the axis by k sees the face of radius r extended by k sqrt(r^2 - s^2)
    _, lo, _ = chord_offsets(np.array([0.0, 0.6]), 1.0, np.array([0.1, 0.1]), np.zeros(2))
    assert np.allclose(lo, [-0.1, -0.08])


def test_camera_specs_per_plane(tmp_path):
    from rcmcal.vision.camera_files import camera_models_from_specs

    path = tmp_path / "xz.yaml"
    save_camera_model(path, CameraModel.from_camera(_camera()))
    models = camera_models_from_specs([f"xz={path}"])
    assert set(models) == {"xz"} and models["xz"].has_plane
    for bad, fragment in [
        ("xz", "PLANE=CAMERA"),
        ("=a.yaml", "PLANE=CAMERA"),
        (f"xz={path}", "twice"),
    ]:
        with pytest.raises(CameraModelError, match=fragment):
            camera_models_from_specs([f"xz={path}", bad] if fragment == "twice" else [bad])
    with pytest.raises(CameraModelError, match="cannot read"):
        camera_models_from_specs([f"yz={tmp_path / 'missing.yaml'}"])
