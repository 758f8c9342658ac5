"""A driver plugin's session (a robot and its cameras in one object) corrects the needle's
depth through the other plane's camera too."""

from __future__ import annotations

import numpy as np
import pytest
from rcmcal_plugins.opencv_segmenter import OpenCVSegmenter

from rcmcal.calibration.measure import GeometricMeasurement
from rcmcal.drivers.rig_session import RigMeasurement
from rcmcal.sim.scene import CameraSettings
from rcmcal.sim.world import SimulatedSession, random_assembly


@pytest.mark.parametrize("rig_frame", [True, False])
def test_a_frame_session_measures_through_the_other_camera(eye5dof, rig_frame):
    settings = CameraSettings(1006, 759, 0.064, needle_depth_mm=2.0, rig_frame=rig_frame)
    session = SimulatedSession(eye5dof, random_assembly(eye5dof, 3), settings)
    source = RigMeasurement.of_session(session, eye5dof.needle_length_m * 1e3, OpenCVSegmenter())
    spec = eye5dof.plane_specs[0]
    maneuver = eye5dof.controller().maneuver(
        spec.name, np.asarray(spec.normal, float), samples_per_cycle=12
    )
    reading = source.measure(spec.name, maneuver)
    truth = GeometricMeasurement(eye5dof, session.truth()).measure(spec.name, maneuver)
    error = reading.rcm_to_tip_mm - truth.rcm_to_tip_mm
    if rig_frame:
        assert reading.details["depth_correction"]["depth_mm"] == pytest.approx(2.0, abs=0.1)
        assert abs(error) <= 0.03
    else:
        assert "depth_correction" not in reading.details
        assert error == pytest.approx(-0.23, abs=0.05)  # 2 mm in front of the board
