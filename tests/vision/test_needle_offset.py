"""The needle's depth off a camera's board, measured through the other plane's camera."""

from __future__ import annotations

import numpy as np
import pytest

from rcmcal.sim.scene import CameraSettings, SimulatedCameras, SimulatedRobot
from rcmcal.vision.camera import CameraModelError
from rcmcal.vision.camera_files import load_camera_model, save_camera_model
from rcmcal.vision.needle_offset import NeedleOffsetError, needle_offset, pair_indices
from rcmcal.vision.observation import FrameObservation

SMALL = CameraSettings(width=1006, height=759, pixel_size_mm=0.064, rig_frame=True)


def _scene(setup, settings=SMALL):
    planes = {p.name: p for p in setup.planes(setup.controller())}
    return SimulatedCameras(setup, SimulatedRobot(setup.model), planes, settings)


def _observe(scene, plane, shoulders_w, directions_w):
    """Exact observations (ideal pixels) of 3-D needles through a scene camera's true pose."""
    cam = scene.camera(plane)
    out = []
    for s, d in zip(shoulders_w, directions_w):
        a, b = cam.project(np.stack([s, s + 0.01 * d]))  # metres, world = rig frame
        direction = (b - a) / np.linalg.norm(b - a)
        out.append(FrameObservation(ok=True, shoulder_px=a, direction_px=direction))
    return out


def _needles(setup, depth_axis, depth_m, n=9):
    """Needle states of the first plane's maneuver moved ``depth_m`` along ``depth_axis``."""
    spec = setup.plane_specs[0]
    m = setup.controller().maneuver(spec.name, np.asarray(spec.normal, float))
    tips, dirs = setup.needle.states(m.q[:: max(1, len(m.q) // n)])
    shoulders = tips - setup.needle_length_m * dirs + depth_m * depth_axis
    return shoulders, dirs


def test_a_camera_file_keeps_the_rig_pose(tmp_path, eye5dof):
    scene = _scene(eye5dof)
    model = scene.camera_model(eye5dof.plane_specs[0].name)
    assert model.has_rig_pose
    back = load_camera_model(save_camera_model(tmp_path / "cam.yaml", model))
    np.testing.assert_allclose(back.rig_rvec, model.rig_rvec, atol=1e-15)
    np.testing.assert_allclose(back.rig_tvec, model.rig_tvec, atol=1e-15)
    np.testing.assert_allclose(
        back.centre_rig_m(), scene.camera(eye5dof.plane_specs[0].name).center_world, atol=1e-12
    )


def test_a_rig_pose_needs_both_halves_and_a_plane(tmp_path, eye5dof):
    text = save_camera_model(tmp_path / "c.yaml", _scene(eye5dof).camera_model("xz")).read_text()
    half = text[: text.index("rig_tvec")]
    (tmp_path / "half.yaml").write_text(half)
    with pytest.raises(CameraModelError, match="rig_rvec and rig_tvec go together"):
        load_camera_model(tmp_path / "half.yaml")
    no_plane = "\n".join(line for line in text.splitlines() if not line.startswith("plane_"))
    (tmp_path / "noplane.yaml").write_text(no_plane)
    with pytest.raises(CameraModelError):
        load_camera_model(tmp_path / "noplane.yaml")


@pytest.mark.parametrize("depth_mm", [-2.0, 0.0, 2.0])
def test_the_plane_at_a_depth_measures_what_lies_there(eye5dof, depth_mm):
    scene = _scene(eye5dof)
    plane = scene.world_plane("xz")
    model = scene.camera_model("xz").with_plane_offset(depth_mm * 1e-3)
    cam = scene.camera("xz")
    coords = np.array([[0.003, -0.002], [-0.004, 0.005]])  # plane coordinates, m
    points = plane.to_world(coords) + depth_mm * 1e-3 * plane.normal  # towards the camera
    measured = model.ideal_to_plane_mm(cam.project(points))
    np.testing.assert_allclose(measured, coords * 1e3, atol=1e-9)
    assert model.depth_off_board_m(points) == pytest.approx([0.0, 0.0], abs=1e-12)


@pytest.mark.parametrize("depth_mm", [-2.0, 0.5, 3.0])
def test_the_side_camera_gives_the_depth_exactly(eye5dof, depth_mm):
    scene = _scene(eye5dof)
    first, side = (s.name for s in eye5dof.plane_specs)
    towards = scene.camera_model(first).towards_camera_rig()
    shoulders, dirs = _needles(eye5dof, towards, depth_mm * 1e-3)
    offset = needle_offset(
        _observe(scene, first, shoulders, dirs),
        scene.camera_model(first),
        _observe(scene, side, shoulders, dirs),
        scene.camera_model(side),
        side,
    )
    assert offset.depth_mm == pytest.approx(depth_mm, abs=1e-9)
    assert offset.pairs == len(shoulders) and offset.side == side


def test_pairs_follow_the_position_in_the_maneuver():
    assert pair_indices(3, 3) == [(0, 0), (1, 1), (2, 2)]
    assert pair_indices(3, 5) == [(0, 0), (1, 2), (2, 4)]
    assert pair_indices(0, 4) == []


def test_too_few_pairs_or_no_rig_pose_is_one_line(eye5dof):
    scene = _scene(eye5dof)
    first, side = (s.name for s in eye5dof.plane_specs)
    shoulders, dirs = _needles(eye5dof, np.zeros(3), 0.0)
    seen = _observe(scene, first, shoulders, dirs)
    lost = [FrameObservation(ok=False, reason="no needle")] * len(seen)
    with pytest.raises(NeedleOffsetError, match="needs 3 frame pairs in which both cameras"):
        needle_offset(seen, scene.camera_model(first), lost, scene.camera_model(side), side)
    plain = _scene(eye5dof, CameraSettings(width=1006, height=759, pixel_size_mm=0.064))
    with pytest.raises(NeedleOffsetError, match="no rig pose"):
        needle_offset(seen, plain.camera_model(first), seen, plain.camera_model(side), side)


def test_cameras_looking_along_each_other_are_refused(eye5dof):
    scene = _scene(eye5dof)
    first = eye5dof.plane_specs[0].name
    shoulders, dirs = _needles(eye5dof, np.zeros(3), 0.0)
    seen = _observe(scene, first, shoulders, dirs)
    model = scene.camera_model(first)
    with pytest.raises(NeedleOffsetError, match="look along each other"):
        needle_offset(seen, model, seen, model, "the same")
