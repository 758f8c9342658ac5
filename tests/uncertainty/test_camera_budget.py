"""The camera measurement's budget against closed forms (synthetic observations, no images)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from rcmcal.vision.camera_model import CameraModel
from rcmcal.vision.evaluate import evaluate_observations
from rcmcal.vision.observation import FrameObservation

FOCAL_PX = 9000.0
SHOULDER_TO_RCM_MM = 15.0


def camera(fx_std: float | None) -> CameraModel:
    K = [[FOCAL_PX, 0, 2000], [0, FOCAL_PX, 1500], [0, 0, 1]]
    std = None if fx_std is None else {"fx": fx_std, "fy": fx_std, "cx": 1.0, "cy": 1.0}
    return CameraModel(
        4000, 3000, K, np.zeros(5), np.zeros(3), np.array([0, 0, 0.15]), 0.2,
        source="cam.yaml", intrinsics_std=std,
    )  # fmt: skip


def observations(model: CameraModel, seed: int = 0) -> list[FrameObservation]:
    """A pivot of +-6 degrees about the plane point (1, 2) mm, a little noise on the shoulder."""
    rng = np.random.default_rng(seed)
    out = []
    for theta in np.radians(np.linspace(-6, 6, 61)):
        d = np.array([np.sin(theta), -np.cos(theta)])
        shoulder = np.array([1.0, 2.0]) - SHOULDER_TO_RCM_MM * d
        a, b = model.plane_mm_to_image(np.array([shoulder, shoulder + 5 * d]))
        a = a + rng.normal(0, 0.05, 2)
        out.append(
            FrameObservation(ok=True, shoulder_px=a, direction_px=(b - a) / np.linalg.norm(b - a))
        )
    return out


def _fitted_file(true: CameraModel, K: np.ndarray, noise_px: float = 0.0, seed: int = 0):
    """The camera file a calibration with intrinsics ``K`` writes: its plane pose fitted
    (``solvePnP``) to the plane image's board, 9 x 7 corners of 2 mm around the maneuver
    (plane mm, centred on (1, 9.5)), seen through the ``true`` camera with ``noise_px``."""
    import cv2

    xs, ys = np.meshgrid(np.arange(9) * 2.0 - 8.0 + 1.0, np.arange(7) * 2.0 - 6.0 + 9.5)
    grid = np.column_stack([xs.ravel(), ys.ravel()])
    px = true.plane_mm_to_image(grid)
    px = px + np.random.default_rng(seed).normal(0, noise_px, px.shape)
    flip = true._flip
    board = np.column_stack([grid[:, 0] * 1e-3, flip * grid[:, 1] * 1e-3, np.zeros(len(grid))])
    _, rvec, tvec = cv2.solvePnP(board, px, K, None, true.plane_rvec.reshape(3, 1).copy(),
                                 true.plane_tvec.reshape(3, 1).copy(), useExtrinsicGuess=True)  # fmt: skip
    return dataclasses.replace(true, K=K, plane_rvec=rvec.ravel(), plane_tvec=tvec.ravel())


def _through(model: CameraModel, obs, bootstrap: int = 200) -> dict:
    return evaluate_observations(
        obs, needle_length_mm=35.0, plane_map=_map(model), bootstrap_samples=bootstrap
    )


def test_a_focal_error_is_taken_up_by_the_plane_pose_as_in_the_calibration():
    """Files whose fx is off by +-0.4 %, each plane pose fitted to the plane image with that
    fx, measure the RCM distance and the deviation off by an RMS that the component states
    for fx +-0.4 % (the pose takes up more of one sign than of the other: a central
    difference); the plane pose held as given would state the whole 0.4 % of 15 mm."""
    true = camera(None)
    obs = observations(true)
    exact = _through(true, obs)
    errors = []
    for sign in (1, -1):
        K = true.K.copy()
        K[0, 0] *= 1 + sign * 0.004
        off = _through(_fitted_file(true, K), obs)
        errors.append(
            [
                off["rcm_to_tip_mm"] - exact["rcm_to_tip_mm"],
                off["deviation_deg"] - exact["deviation_deg"],
            ]
        )
    actual = np.sqrt(np.mean(np.square(errors), axis=0))
    stated = dataclasses.replace(true, intrinsics_std={"fx": 0.004 * FOCAL_PX})
    result = _through(stated, obs)
    budget = result["uncertainty"]
    component = budget["components"]["camera_intrinsics"]
    assert component["mm"] == pytest.approx(actual[0], rel=0.3)
    assert component["deg"] == pytest.approx(actual[1], rel=0.3)
    assert component["mm"] < 0.5 * 0.004 * SHOULDER_TO_RCM_MM
    assert "re-fitted" in component["basis"]
    assert budget["U_mm"] == pytest.approx(2 * budget["u_mm"]) and budget["k"] == 2
    line = budget["components"]["line_fit"]
    assert line["mm"] == pytest.approx(result["rcm_to_tip_std_mm"])


def test_the_plane_pose_component_matches_the_spread_of_refitted_poses():
    """Monte Carlo: plane images whose 63 corners carry the file's rms (0.2 px) give plane
    poses whose spread of the RCM distance and deviation the ``plane_pose`` component states
    (within 35 %); the segmentation bias, common to all frames, turns the deviation only by
    its part across the needle (0.03 px over the shoulder-to-RCM distance)."""
    true = camera(None)
    obs = observations(true)
    exact = _through(true, obs)
    errors = []
    for seed in range(40):
        r = _through(_fitted_file(true, true.K, noise_px=true.rms_px, seed=seed), obs, 5)
        errors.append(
            [
                r["rcm_to_tip_mm"] - exact["rcm_to_tip_mm"],
                r["deviation_deg"] - exact["deviation_deg"],
            ]
        )
    spread = np.sqrt(np.mean(np.square(errors), axis=0))
    components = exact["uncertainty"]["components"]
    pose = components["plane_pose"]
    assert pose["mm"] == pytest.approx(spread[0], rel=0.35)
    assert pose["deg"] == pytest.approx(spread[1], rel=0.35)
    from rcmcal.vision.measurement_budget import SHOULDER_ACROSS_BIAS_PX, SHOULDER_BIAS_PX

    seg = components["segmentation"]
    across_deg = np.degrees(
        seg["mm"] * SHOULDER_ACROSS_BIAS_PX / SHOULDER_BIAS_PX / SHOULDER_TO_RCM_MM
    )
    assert seg["mm"] > 0 and seg["deg"] == pytest.approx(across_deg, rel=0.05)


def test_a_focal_sigma_over_one_percent_is_weak_and_no_std_is_a_note():
    weak = evaluate_observations(
        observations(camera(0.015 * FOCAL_PX)), plane_map=_map(camera(0.015 * FOCAL_PX))
    )
    assert any("1.5 % exceeds 1 %" in w for w in weak["uncertainty"]["weak"])
    bare = evaluate_observations(observations(camera(None)), plane_map=_map(camera(None)))
    assert "camera_intrinsics" not in bare["uncertainty"]["components"]
    assert any("no intrinsics_std" in n for n in bare["uncertainty"]["notes"])


def test_a_hand_given_pixel_size_counts_its_relative_sigma():
    model = camera(None)
    obs = observations(model)
    pixel = model.nominal_pixel_size_mm()
    given = evaluate_observations(obs, pixel, scale_sigmas=(0.005, None))
    exact = evaluate_observations(obs, pixel)
    assert given["uncertainty"]["components"]["pixel_size"]["mm"] == pytest.approx(
        0.005 * abs(given["shoulder_to_rcm_mm"])
    )
    assert "pixel_size" not in exact["uncertainty"]["components"]
    assert given["uncertainty"]["u_mm"] > exact["uncertainty"]["u_mm"]


def _map(model: CameraModel):
    from rcmcal.vision.plane_map import PlaneMetric

    return PlaneMetric(model)


def _budget_with_depth(depth_mm: float, std_mm: float):
    from rcmcal.geometry.estimate import estimate_rcm
    from rcmcal.vision.measurement_budget import camera_budget
    from rcmcal.vision.needle_depth import NeedleDepth
    from rcmcal.vision.plane_map import directions_mm, shoulders_mm

    model = camera(None)
    obs = observations(model)
    pm = _map(model)
    s = shoulders_mm(pm, obs)
    d = directions_mm(pm, np.array([o.shoulder_px for o in obs]), [o.direction_px for o in obs])
    est = estimate_rcm(s, d, 35.0)
    depth = NeedleDepth(0.64, 0.642, 1.0, depth_mm, std_mm)
    return camera_budget(obs, pm, est, (0.001, 0.0), 35.0, depth), est


def test_a_depth_within_its_own_noise_is_not_counted_a_significant_one_is():
    """At 10 px across the needle its diameter gives the depth to +-3 mm: a reading of -2 mm
    says nothing of where it lies (the board in its plane, by the camera file's rule, noted);
    -2 +- 0.2 mm puts it off the plane: ``sqrt(dz^2 + s^2) / Z`` of the shoulder-to-RCM."""
    vague, _ = _budget_with_depth(-2.0, 3.0)
    assert "needle_depth" not in {c.name for c in vague.components}
    assert any("within 3 sigma" in n for n in vague.notes)
    sure, est = _budget_with_depth(-2.0, 0.2)
    depth = {c.name: c for c in sure.components}["needle_depth"]
    assert depth.mm == pytest.approx(
        np.hypot(2.0, 0.2) / 150.0 * abs(est.shoulder_to_rcm), rel=1e-3
    )
    assert depth.deg == 0.0


def test_a_common_shoulder_bias_moves_the_distance_one_to_one_and_not_the_deviation():
    """What the ``segmentation`` component claims: every shoulder read b too far along its
    needle moves the RCM distance by b and the deviation only by b / r of itself (second
    order: under 5 % of ``b / r`` rad); read b across it (a centre line's common offset, which
    the budget's ``SHOULDER_ACROSS_BIAS_PX``), the deviation turns by ``b / r`` and the distance stays."""
    from rcmcal.geometry.estimate import estimate_rcm

    theta = np.radians(np.linspace(-6, 6, 61))
    d = np.column_stack([np.sin(theta), -np.cos(theta)])
    across = np.column_stack([np.cos(theta), np.sin(theta)])
    # a shoulder arc that is not a circle about the RCM: a deviation to keep
    shoulders = np.array([1.0, 2.0]) - (SHOULDER_TO_RCM_MM + 0.3 * theta)[:, None] * d
    base = estimate_rcm(shoulders, d, 35.0)
    b = 0.01
    along = estimate_rcm(shoulders + b * d, d, 35.0)
    side = estimate_rcm(shoulders + b * across, d, 35.0)
    assert along.rcm_to_tip - base.rcm_to_tip == pytest.approx(b, rel=1e-3)
    first_order = b / SHOULDER_TO_RCM_MM
    assert abs(along.deviation_rad - base.deviation_rad) < 0.05 * first_order
    assert abs(side.rcm_to_tip - base.rcm_to_tip) < 1e-3 * b
    assert abs(side.deviation_rad - base.deviation_rad) == pytest.approx(first_order, rel=0.05)
    assert abs(np.degrees(base.deviation_rad)) > 0.1


@pytest.mark.parametrize(
    ("near", "blur", "along_px"), [(0, 2.0, 0.1), (40, 2.0, 0.5), (61, 0.2, 0.1)]
)
def test_a_small_hub_face_widens_the_shoulder_term_with_the_blur(near, blur, along_px):
    """Where most frames read the hub face beside the shaft (``face_near_shaft``), the
    shoulder's along-needle sigma is 0.25 px per px of blur (never under the 0.1 px of a face
    with rows clear of the blur); a minority of such frames leaves it at 0.1 px."""
    model = camera(None)
    obs = [
        dataclasses.replace(o, face_near_shaft=i < near, blur_px=blur)
        for i, o in enumerate(observations(model))
    ]
    seg = _through(model, obs, bootstrap=20)["uncertainty"]["components"]["segmentation"]
    mm_per_px = 1e3 * 0.15 / FOCAL_PX  # the plane at 150 mm
    assert seg["mm"] == pytest.approx(along_px * mm_per_px, rel=0.02)
    assert ("small hub face" in seg["basis"]) == (near > 30)
