"""Where the loop's measurements come from: the :class:`MeasurementSource` seam.

The loop commands a maneuver (joint trajectory of the software model, already checked against
the joint limits) and asks a source what it measured in that plane. Two sources ship:

- :class:`FrameMeasurement` (the default): a driver session executes the maneuver, its cameras
  return the frames, the segmenter and the estimator measure the RCM from them;
- :class:`GeometricMeasurement`: the exact needle geometry of a known physical robot through the
  same estimator, no images (fast; for Monte-Carlo studies and tests).

A source of your own only needs ``measure(plane, maneuver) -> PlaneReading``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np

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
    """Executes a maneuver in a plane and says what it measured."""

    def measure(self, plane: str, maneuver: Maneuver) -> PlaneReading: ...


class RobotDriver(Protocol):
    def execute(self, joint_names: Sequence[str], times_s: np.ndarray, q: np.ndarray) -> None: ...


class FrameSource(Protocol):
    def start(self, plane: str) -> None: ...

    def stop(self) -> list[np.ndarray]: ...

    def pixel_size_mm(self, plane: str) -> float: ...


class DriverSession(Protocol):
    """A driver plugin's session: ``robot`` executes joint trajectories (rad or m per joint);
    ``cameras`` record frames between ``start(plane)`` and ``stop()``."""

    robot: RobotDriver
    cameras: FrameSource


class FrameMeasurement:
    """The default source: the driver executes, the cameras give frames, the segmenter and the
    estimator measure (:func:`rcmcal.vision.evaluate.evaluate_frames`).

    ``track`` (default on): follow the needle's window from frame to frame
    (:mod:`rcmcal.vision.live`; the same result as measuring every frame on its own, at about
    half the CPU time); ``False`` measures every frame on the full frame.
    """

    def __init__(
        self,
        session: DriverSession,
        needle_length_mm: float,
        segmenter: str = "opencv",
        track: bool = True,
    ):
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


class GeometricMeasurement:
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


def as_measurement_source(
    source: MeasurementSource | DriverSession,
    setup: RobotSetup,
    segmenter: str = "opencv",
    track: bool = True,
) -> MeasurementSource:
    """A measurement source as it is, a driver session wrapped in :class:`FrameMeasurement`
    (with ``segmenter`` and ``track``)."""
    if hasattr(source, "robot") and hasattr(source, "cameras"):
        return FrameMeasurement(source, setup.needle_length_m * 1e3, segmenter, track=track)
    if isinstance(source, MeasurementSource):
        return source
    raise TypeError(
        f"{type(source).__name__} is neither a measurement source (measure(plane, maneuver)) "
        "nor a driver session (robot, cameras)"
    )
