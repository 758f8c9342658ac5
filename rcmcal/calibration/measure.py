"""Where the loop's measurements come from: the :class:`MeasurementSource` seam.

The loop commands a maneuver (joint trajectory of the software model, already checked against
the joint limits) and asks a source what it measured in that plane. Sources that ship:

- :class:`~rcmcal.drivers.rig_session.RigMeasurement` (``rcmcal calibrate``): a robot driver
  executes the maneuver, the plane's camera delivers the frames as they arrive, the
  segmenter and the estimator measure the RCM from them meanwhile;
- :class:`FrameMeasurement`: the same from a :class:`FrameSession` (a robot and cameras in
  one object, the simulator's :class:`~rcmcal.sim.world.SimulatedSession`);
- :class:`GeometricMeasurement`: the exact needle geometry of a known physical robot through the
  same estimator, no images (fast; for Monte-Carlo studies and tests).

A source of your own provides ``measure(plane, maneuver) -> PlaneReading`` and
``joint_limits`` (``None``: the URDF's limits only); subclassing :class:`MeasurementSource`
gives it ``joint_limits = None``.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

from rcmcal.contracts import RobotDriver
from rcmcal.errors import RcmcalError
from rcmcal.robot.limits import JointLimits
from rcmcal.robot.model import RobotModel
from rcmcal.robot.rcm import Maneuver
from rcmcal.robot.setup import RobotSetup

if TYPE_CHECKING:
    from rcmcal.drivers.frames import CameraDriver, Frame
    from rcmcal.vision.evaluate import FrameEvaluator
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


class FrameSession(Protocol):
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

    def finished(self) -> FrameEvaluator:
        """Wait for the last frame; the evaluator of every frame (its error raised here)."""
        self._thread.join()
        if self._error is not None:
            raise self._error
        return self._evaluator

    def result(self) -> dict[str, Any]:
        """Wait for the last frame; the evaluation (:meth:`FrameEvaluator.result`)."""
        return self.finished().result()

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
    segmenter: Segmenter,
    follow: bool = True,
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
        follow=follow,
    )


def side_camera_name(cameras: Mapping[str, Any], plane: str) -> str | None:
    """The other plane whose camera measures this plane's needle depth: the first whose camera
    model (``camera_model``) shares a rig frame with this plane's; None: no correction."""
    model = getattr(cameras[plane], "camera_model", None)
    if model is None or not model.has_rig_pose:
        return None
    for name, other in cameras.items():
        other_model = getattr(other, "camera_model", None)
        if name != plane and other_model is not None and other_model.has_rig_pose:
            return name
    return None


def evaluate_with_depth(
    evaluator: FrameEvaluator,
    model: Any,
    side: tuple[str, FrameEvaluator, Any] | None,
) -> dict[str, Any]:
    """A plane's evaluation; with ``side`` (the other camera's name, evaluator and camera
    model) on the plane at the needle's depth it measured (:mod:`rcmcal.vision.needle_offset`).
    A depth it cannot measure is a warning on the evaluation, measured uncorrected."""
    from rcmcal.vision.needle_offset import needle_offset

    if side is None:
        return evaluator.result()
    name, side_evaluator, side_model = side
    try:
        offset = needle_offset(
            evaluator.observations(), model, side_evaluator.observations(), side_model, name
        )
    except RcmcalError as exc:
        evaluation = evaluator.result()
        evaluation["warnings"].append(f"the needle's depth is not corrected: {exc}")
        return evaluation
    return evaluator.result(offset)


class FrameMeasurement(MeasurementSource):
    """The default source: the driver executes, the plane's camera delivers its frames as they
    arrive, the segmenter and the estimator measure them meanwhile
    (:class:`rcmcal.vision.evaluate.FrameEvaluator`, through a :class:`FrameFeed`).

    Args:
        session: the robot and its cameras.
        needle_length_mm: shoulder-to-tip length (mm).
        segmenter: the segmentation backend (an instance, e.g. a
            :class:`~rcmcal.plugin.specs.SegmenterSpec`'s ``factory()``).
        follow: follow the needle's window from frame to frame (:mod:`rcmcal.vision.live`;
            the same result as measuring every frame on its own, at about half the CPU time);
            ``False`` measures every frame on the full frame.
    """

    def __init__(
        self,
        session: FrameSession,
        needle_length_mm: float,
        segmenter: Segmenter,
        follow: bool = True,
    ) -> None:
        self.session = session
        self.needle_length_mm = needle_length_mm
        self.segmenter = segmenter
        self.follow = follow

    def measure(self, plane: str, maneuver: Maneuver) -> PlaneReading:
        """Execute ``maneuver`` while the plane's camera (and the camera that measures the
        needle's depth, :func:`side_camera_name`) delivers its frames."""
        cameras = self.session.cameras
        if plane not in cameras:
            known = ", ".join(sorted(cameras)) or "none"
            raise RcmcalError(f"no camera watches plane {plane!r} (cameras: {known})")
        side = side_camera_name(cameras, plane)
        names = [plane] if side is None else [plane, side]
        feeds: dict[str, FrameFeed] = {}
        try:
            for name in names:
                camera = cameras[name]
                evaluator = frame_evaluator(
                    camera, self.needle_length_mm, self.segmenter, self.follow
                )
                camera.start()
                feeds[name] = FrameFeed(camera.frames(), evaluator)
            self.session.robot.execute(maneuver.joint_names, maneuver.times_s, maneuver.q)
            for name in names:
                cameras[name].stop()
            evaluators = {name: feed.finished() for name, feed in feeds.items()}
            other = None if side is None else (side, evaluators[side], cameras[side].camera_model)
            evaluation = evaluate_with_depth(evaluators[plane], cameras[plane].camera_model, other)
        except BaseException:
            for name, feed in feeds.items():
                feed.abandon(cameras[name])
            raise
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
