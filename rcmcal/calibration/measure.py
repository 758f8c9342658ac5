"""Where the loop's measurements come from: the :class:`MeasurementSource` seam.

The loop commands a maneuver (joint trajectory of the software model, already checked against
the joint limits) and asks a source what it measured in that plane. Sources that ship:

- :class:`~rcmcal.drivers.rig_session.RigMeasurement` (``rcmcal calibrate``): a robot driver
  executes the maneuver, the plane's camera driver returns the frames, the segmenter and the
  estimator measure the RCM from them;
- :class:`FrameMeasurement`: the same from a :class:`FrameSession` (a robot and cameras in one
  object, the simulator's :class:`~rcmcal.sim.world.SimulatedSession`);
- :class:`GeometricMeasurement`: the exact needle geometry of a known physical robot through the
  same estimator, no images (fast; for Monte-Carlo studies and tests).

A source of your own provides ``measure(plane, maneuver) -> PlaneReading`` and
``joint_limits`` (``None``: the URDF's limits only); subclassing :class:`MeasurementSource`
gives it ``joint_limits = None``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np

from rcmcal.robot.limits import JointLimits
from rcmcal.robot.model import RobotModel
from rcmcal.robot.rcm import Maneuver
from rcmcal.robot.setup import RobotSetup

if TYPE_CHECKING:
    from rcmcal.vision.segment import Segmenter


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


class SessionRobot(Protocol):
    """Executes a joint trajectory (rad or m per joint, one row of ``q`` per time in s)."""

    def execute(self, joint_names: Sequence[str], times_s: np.ndarray, q: np.ndarray) -> Any: ...


class SessionCameras(Protocol):
    """Records frames of one plane between :meth:`start` and :meth:`stop`."""

    def start(self, plane: str) -> None: ...

    def stop(self) -> list[np.ndarray]: ...

    def pixel_size_mm(self, plane: str) -> float: ...


class FrameSession(Protocol):
    """A robot and the cameras that watch it, in one object (what :class:`FrameMeasurement`
    measures): ``robot`` executes, ``cameras`` record."""

    robot: SessionRobot
    cameras: SessionCameras


class FrameMeasurement(MeasurementSource):
    """The session's robot executes, its cameras give frames, the segmenter and the estimator
    measure (:func:`rcmcal.vision.evaluate.evaluate_frames`).

    Args:
        session: the robot and its cameras.
        needle_length_mm: shoulder-to-tip length (mm).
        segmenter: the segmentation backend (an instance, e.g. a
            :class:`~rcmcal.plugin.specs.SegmenterSpec`'s ``factory()``).
        track: follow the needle's window from frame to frame (:mod:`rcmcal.vision.live`;
            the same result as measuring every frame on its own, at about half the CPU time);
            ``False`` measures every frame on the full frame.
    """

    def __init__(
        self,
        session: FrameSession,
        needle_length_mm: float,
        segmenter: Segmenter,
        track: bool = True,
    ) -> None:
        self.session = session
        self.needle_length_mm = needle_length_mm
        self.segmenter = segmenter
        self.track = track

    def measure(self, plane: str, maneuver: Maneuver) -> PlaneReading:
        from rcmcal.vision.evaluate import evaluate_frames

        cameras = self.session.cameras
        cameras.start(plane)
        self.session.robot.execute(maneuver.joint_names, maneuver.times_s, maneuver.q)
        frames = cameras.stop()
        evaluation = evaluate_frames(
            frames,
            pixel_size_mm=cameras.pixel_size_mm(plane),
            needle_length_mm=self.needle_length_mm,
            segmenter=self.segmenter,
            include_observations=True,
            track=self.track,
        )
        return PlaneReading(evaluation["rcm_to_tip_mm"], evaluation["deviation_deg"], evaluation)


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
