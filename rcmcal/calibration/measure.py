"""Where the loop's measurements come from: the :class:`MeasurementSource` seam.

The loop commands a maneuver (joint trajectory of the software model, already checked against
the joint limits) and asks a source what it measured in that plane. Two sources ship:

- :class:`FrameMeasurement` (the default): a driver session executes the maneuver, the plane's
  camera delivers the frames as they arrive, the segmenter and the estimator measure the RCM
  from them meanwhile;
- :class:`GeometricMeasurement`: the exact needle geometry of a known physical robot through the
  same estimator, no images (fast; for Monte-Carlo studies and tests).

A source of your own only needs ``measure(plane, maneuver) -> PlaneReading``.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np

from rcmcal.errors import RcmcalError
from rcmcal.robot.model import RobotModel
from rcmcal.robot.rcm import Maneuver
from rcmcal.robot.setup import RobotSetup

if TYPE_CHECKING:
    from rcmcal.drivers.frames import CameraDriver, Frame
    from rcmcal.vision.evaluate import FrameEvaluator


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


class DriverSession(Protocol):
    """A driver plugin's session: ``robot`` executes joint trajectories (rad or m per joint);
    ``cameras`` has one camera per plane (the camera contract,
    :class:`~rcmcal.drivers.frames.CameraDriver`: frames as they arrive between ``start()``
    and ``stop()``)."""

    robot: RobotDriver
    cameras: Mapping[str, CameraDriver]


#: Longest wait (s), after an interrupt or error, for the frames that had arrived to be kept.
DRAIN_WAIT_S = 10.0


class FrameFeed:
    """A camera's frames, measured in a thread as they arrive, while the robot moves.

    Each frame goes first to ``keep`` (a rig's spool, for an interrupt), then, unless
    :meth:`cancel` was called or measuring failed, to ``evaluator.add``: only its observation
    stays. A measuring error stops the measuring, not the reading (a live camera's frames must
    not pile up); it, or the camera's own error, is raised by :meth:`result`.
    """

    def __init__(
        self,
        frames: Iterator[Frame],
        evaluator: FrameEvaluator,
        keep: Callable[[Frame], None] | None = None,
    ) -> None:
        self.delivered = 0  #: frames the camera delivered
        self.timestamps_s: list[float] = []  #: per frame: the camera's clock, else the host's
        self._evaluator, self._keep = evaluator, keep
        self._measuring = True
        self._error: BaseException | None = None
        self._thread = threading.Thread(
            target=self._run, args=(frames,), name="rcmcal-measure", daemon=True
        )
        self._thread.start()

    def _run(self, frames: Iterator[Frame]) -> None:
        try:
            for frame in frames:
                if self._keep is not None:
                    self._keep(frame)
                self.timestamps_s.append(frame.camera_time_s or frame.host_time_s)
                self.delivered += 1
                if self._measuring:
                    try:
                        self._evaluator.add(frame.image)
                    except Exception as exc:  # noqa: BLE001 - raised by result()
                        self._error, self._measuring = exc, False
        except BaseException as exc:  # the camera's error: raised by result()
            self._error = self._error or exc

    def cancel(self) -> None:
        """Measure no more frames (they are still read and kept)."""
        self._measuring = False

    def join(self, timeout_s: float | None = None) -> None:
        """Wait (at most ``timeout_s``) until the camera's frames have ended."""
        self._thread.join(timeout_s)

    def result(self) -> dict[str, Any]:
        """Wait for the last frame; the evaluation (:meth:`FrameEvaluator.result`)."""
        self._thread.join()
        if self._error is not None:
            raise self._error
        return self._evaluator.result()

    def abandon(self, camera: CameraDriver) -> None:
        """After an interrupt or error: stop measuring, abort the camera and wait (at most
        :data:`DRAIN_WAIT_S`) for the frames that had arrived to be kept. Never raises an
        ``Exception``, so the first failure is the one reported."""
        self.cancel()
        try:
            camera.abort()
        except Exception:  # noqa: BLE001 - already unwinding from the first failure
            pass
        self.join(DRAIN_WAIT_S)
        self._evaluator.close()


def frame_evaluator(
    camera: CameraDriver,
    needle_length_mm: float,
    segmenter: str = "opencv",
    track: bool = True,
) -> FrameEvaluator:
    """The evaluator of a camera's frames: its pixel size, else its own camera model."""
    from rcmcal.vision.evaluate import FrameEvaluator

    scale = camera.pixel_size_mm
    return FrameEvaluator(
        pixel_size_mm=scale,
        camera=camera.camera_model if scale is None else None,
        needle_length_mm=needle_length_mm,
        segmenter=segmenter,
        include_observations=True,
        track=track,
    )


class FrameMeasurement:
    """The default source: the driver executes, the plane's camera delivers its frames as they
    arrive, the segmenter and the estimator measure them meanwhile
    (:class:`rcmcal.vision.evaluate.FrameEvaluator`, through a :class:`FrameFeed`).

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
        cameras = self.session.cameras
        if plane not in cameras:
            known = ", ".join(sorted(cameras)) or "none"
            raise RcmcalError(f"no camera watches plane {plane!r} (cameras: {known})")
        camera = cameras[plane]
        evaluator = frame_evaluator(camera, self.needle_length_mm, self.segmenter, self.track)
        camera.start()
        feed = FrameFeed(camera.frames(), evaluator)
        try:
            self.session.robot.execute(maneuver.joint_names, maneuver.times_s, maneuver.q)
            camera.stop()
            evaluation = feed.result()
        except BaseException:
            feed.abandon(camera)
            raise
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
