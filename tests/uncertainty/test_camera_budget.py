"""The camera measurement's budget against closed forms (synthetic observations, no images)."""

from __future__ import annotations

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


def test_focal_sigma_goes_through_the_plane_mapping_as_a_relative_scale():
    model = camera(fx_std=0.004 * FOCAL_PX)  # 0.4 %
    result = evaluate_observations(
        observations(model), needle_length_mm=35.0, plane_map=_map(model)
    )
    budget = result["uncertainty"]
    intrinsics = budget["components"]["camera_intrinsics"]
    # fx and fy each scale one plane axis by 0.4 %; the needle lies near one axis: ~0.4 % of 15 mm
    assert intrinsics["mm"] == pytest.approx(0.004 * SHOULDER_TO_RCM_MM, rel=0.15)
    assert budget["U_mm"] == pytest.approx(2 * budget["u_mm"]) and budget["k"] == 2
    assert budget["u_mm"] >= intrinsics["mm"] and result["uncertainty"]["weak"] == []
    line = budget["components"]["line_fit"]
    assert line["mm"] == pytest.approx(result["rcm_to_tip_std_mm"])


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
