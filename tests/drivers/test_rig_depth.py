"""A needle off the board's plane: measured through the other plane's camera, corrected."""

from __future__ import annotations

import numpy as np
import pytest

from rcmcal.calibration.measure import GeometricMeasurement
from rcmcal.drivers.rig import CameraChoice, RobotChoice
from rcmcal.plugin.manager import default_registry
from rcmcal.plugin.resolve import build_rig_measurement, make_segmenter

FULL = {"width": 4024, "height": 3036, "pixel_size_mm": 0.016}  #: the paper's camera
QUARTER = {"width": 1006, "height": 759, "pixel_size_mm": 0.064}


def _rig(setup, depth_mm, rig_frame, size, depth_from_side=True):
    """Sim robot and cameras; the first plane's board lay ``depth_mm`` behind the needle."""
    registry = default_registry()
    first = setup.plane_specs[0].name
    cameras = {
        p.name: CameraChoice(
            "sim",
            {**size, "rig_frame": rig_frame, "needle_depth_mm": depth_mm if p.name == first else 0},
        )
        for p in setup.plane_specs
    }
    rig = build_rig_measurement(
        setup,
        registry,
        RobotChoice("sim", {"seed": 3}),
        cameras,
        make_segmenter("opencv", registry),
    )
    rig.depth_from_side = depth_from_side
    return rig


def _error_mm(setup, rig):
    """The first plane's measured RCM distance minus the truth's (exact geometry), and the
    reading."""
    spec = setup.plane_specs[0]
    maneuver = setup.controller().maneuver(
        spec.name, np.asarray(spec.normal, float), samples_per_cycle=12
    )
    with rig:
        reading = rig.measure(spec.name, maneuver)
    truth = GeometricMeasurement(setup, rig.truth()).measure(spec.name, maneuver)
    return reading.rcm_to_tip_mm - truth.rcm_to_tip_mm, reading


@pytest.mark.slow
@pytest.mark.parametrize("depth_mm", [2.0, -2.0])
def test_both_cameras_measure_a_needle_off_the_board_at_full_resolution(eye5dof, depth_mm):
    error, reading = _error_mm(eye5dof, _rig(eye5dof, depth_mm, True, FULL))
    assert abs(error) <= 0.02
    correction = reading.details["depth_correction"]
    assert correction["depth_mm"] == pytest.approx(depth_mm, abs=0.05)
    assert correction["from_camera"] == eye5dof.plane_specs[1].name


def test_the_other_camera_corrects_a_misplaced_board(eye5dof):
    error, reading = _error_mm(eye5dof, _rig(eye5dof, 2.0, True, QUARTER))
    assert reading.details["depth_correction"]["depth_mm"] == pytest.approx(2.0, abs=0.1)
    assert abs(error) <= 0.03
    off, plain = _error_mm(eye5dof, _rig(eye5dof, 2.0, True, QUARTER, depth_from_side=False))
    assert "depth_correction" not in plain.details
    assert abs(off) > 0.15  # what the board's 2 mm cost without the other camera


def test_without_a_shared_rig_frame_no_camera_measures_the_depth(eye5dof):
    rig = _rig(eye5dof, 0.0, False, QUARTER)
    assert all(rig.side_camera(p.name) is None for p in eye5dof.plane_specs)
    rig = _rig(eye5dof, 0.0, True, QUARTER)
    first, second = (p.name for p in eye5dof.plane_specs)
    assert rig.side_camera(first) == second and rig.side_camera(second) == first
