"""Where the loop's measurements come from: the :class:`MeasurementSource` seam.

The loop commands a maneuver (joint trajectory of the software model, already checked against
the joint limits) and asks a source what it measured in that plane. Sources that ship:

- :class:`~rcmcal.drivers.rig_session.RigMeasurement`, the one frame-measurement source
  (``rcmcal calibrate``, the study's ``render`` model, the simulator's session): a robot
  driver executes the maneuver, the plane's camera delivers the frames as they arrive, the
  segmenter and the estimator measure the RCM from them meanwhile (spooled to disk or not);
- :class:`~rcmcal.calibration.tracked.TrackerMeasurement`: a tracker's needle axes;
- :class:`GeometricMeasurement`: the exact needle geometry of a known physical robot through the
  same estimator, no images (fast; for Monte-Carlo studies and tests).

A source of your own provides ``measure(plane, maneuver) -> PlaneReading`` and
``joint_limits`` (``None``: the URDF's limits only); subclassing :class:`MeasurementSource`
gives it ``joint_limits = None``. This floor names no driver or camera type: the sources that
need them live with the drivers.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

from rcmcal.robot.limits import JointLimits
from rcmcal.robot.model import RobotModel
from rcmcal.robot.rcm import Maneuver
from rcmcal.robot.setup import RobotSetup


@dataclass(frozen=True)
class PlaneReading:
    """What one executed maneuver measured in one plane.

    Attributes:
        rcm_to_tip_mm: the RCM's distance from the needle tip (mm).
        deviation_deg: the radial deviation (signed degrees).
        details: anything the report can show: ``frames``, ``frames_used`` and
            ``observations`` (``shoulders_mm``, ``directions``) for the before/after figures.
    """

    rcm_to_tip_mm: float
    deviation_deg: float
    details: Mapping[str, Any] = field(default_factory=dict)


@runtime_checkable
class MeasurementSource(Protocol):
    """Executes a maneuver in a plane and says what it measured.

    ``joint_limits``: limits beyond the URDF's (acceleration, tighter velocity) that every
    maneuver must keep (:class:`~rcmcal.robot.limits.JointLimits`; the loop slows a maneuver
    to fit them and refuses what still exceeds them); ``None``: the URDF's limits only.
    """

    joint_limits: JointLimits | None = None

    def measure(self, plane: str, maneuver: Maneuver) -> PlaneReading: ...


class GeometricMeasurement(MeasurementSource):
    """The exact geometry of ``physical`` (a hidden robot model) executing the commanded joints,
    projected into the plane and put through the estimator: no images, no noise."""

    def __init__(self, setup: RobotSetup, physical: RobotModel) -> None:
        self.setup = setup
        self.needle = setup.needle.on(physical)
        self.planes = {p.name: p for p in setup.planes(setup.controller())}

    def measure(self, plane: str, maneuver: Maneuver) -> PlaneReading:
        from rcmcal.analysis.analyzer import measure_plane

        m = measure_plane(self.needle, maneuver, self.planes[plane], self.setup.needle_length_m)
        return PlaneReading(m.rcm_to_tip_mm, m.deviation_deg, {"frames": len(maneuver.q)})
