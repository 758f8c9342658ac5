"""``rcmcal calibrate --log session.mcap``: the whole run as standard ROS 2 messages.

The log wraps the rig's robot driver and cameras and the loop's measurement source, so the loop
itself is untouched; ``ros2 bag play``, Foxglove, rerun and the ``mcap`` tools open the file.
Topics (stamps: the camera's clock for frames, else the host's wall clock):

- ``/rcmcal/PLANE/image/compressed`` (``sensor_msgs/CompressedImage``, PNG: lossless, the
  camera's own sample depth): every frame the plane's camera delivered, or those ``--log-frames``
  keeps (:mod:`rcmcal.ros.log_frames`), encoded off the measuring thread
  (:mod:`rcmcal.ros.frame_encoder`: every message written in log-time order, memory bounded);
- ``/rcmcal/joint_states/commanded`` and ``/joint_states`` (``sensor_msgs/JointState``, rad or m):
  each maneuver's samples as commanded and as the robot driver says it reached them;
- ``/rcmcal/trajectory`` (``trajectory_msgs/JointTrajectory``): each maneuver as sent;
- ``/rcmcal/PLANE/shoulder`` (``geometry_msgs/PointStamped``) and ``/rcmcal/PLANE/needle_direction``
  (``Vector3Stamped``): each used frame's observation in the plane's coordinates (m; frame_id
  ``rcmcal_plane_PLANE``);
- ``/rcmcal/PLANE/rcm_estimate`` (``std_msgs/String``, JSON): each maneuver's estimate (mm,
  degrees) with its window (``start_s``, ``end_s`` from the log's first message), which holds its
  trajectory, its joint states and its frames (``log_frames``, ``frames_delivered``,
  ``frames_logged``: how many the log kept), so ``rcmcal evaluate LOG --image-topic
  /rcmcal/PLANE/image/compressed`` measures each maneuver again (``--maneuver K``: one);
- ``/rcmcal/progress``, ``/rcmcal/updates`` and ``/rcmcal/parameters`` (``std_msgs/String``):
  the loop's progress lines, each update and the final parameters (JSON); ``/rcmcal/error``: what
  ended a failed or interrupted run.

The log is written whatever happens (a failure or an interrupt closes it with what it holds): it
records what happened, outside the all-or-nothing rule of the calibration's outputs.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Iterator, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from rcmcal.calibration.measure import MeasurementSource, PlaneReading
from rcmcal.drivers.frames import CameraDriver, Frame
from rcmcal.ros import messages
from rcmcal.ros.bag_write import BagWriter
from rcmcal.ros.frame_encoder import OrderedLog
from rcmcal.ros.log_frames import ALL, LogFrames

if TYPE_CHECKING:
    import os

    from rcmcal.calibration.loop import CalibrationResult
    from rcmcal.calibration.plan import CalibrationPlan
    from rcmcal.drivers.rig_session import RigMeasurement
    from rcmcal.robot.limits import JointLimits
    from rcmcal.robot.rcm import Maneuver


def image_topic(plane: str) -> str:
    return f"/rcmcal/{plane}/image/compressed"


class SessionLog:
    """The MCAP being written (thread-safe: frames arrive in the measuring thread); ``frames``:
    which frames it keeps; ``workers``, ``max_pending``: :class:`OrderedLog`'s (None: its
    defaults)."""

    def __init__(
        self,
        path: str | os.PathLike,
        frames: LogFrames = ALL,
        workers: int | None = None,
        max_pending: int | None = None,
    ) -> None:
        self.writer = BagWriter(path, "mcap")
        self.store = self.writer.typestore
        self.frames = frames
        self.queue = OrderedLog(self.writer.write, workers, max_pending)

    @property
    def first_ns(self) -> int | None:
        return self.queue.first_ns

    def write(self, topic: str, built: tuple[str, Any], time_ns: int | None = None) -> int:
        """Queue one built message (``messages.*``); its log time (ns)."""
        return self.queue.message(topic, built, time_ns)

    def image(self, plane: str, image: np.ndarray, stamp_s: float) -> int:
        """Queue a frame of ``plane``'s camera (encoded as PNG in the pool); its log time (ns)."""
        store, frame_id = self.store, f"cam_{plane}"
        return self.queue.frame(
            image_topic(plane),
            image,
            lambda data: messages.png_image(store, data, stamp_s, frame_id),
        )

    def text(self, topic: str, document: Any) -> None:
        self.write(topic, messages.text(self.store, document))

    def since_start_s(self, time_ns: int) -> float:
        """A log time as s from the log's first message (what ``--start-s`` counts)."""
        return (time_ns - (self.first_ns or time_ns)) / 1e9

    def close(self, failed: bool = False) -> None:
        """Write what is queued and finish the file; an encode or write error is raised unless
        the run already ``failed`` (its own error is the one reported)."""
        try:
            self.queue.close(raise_error=not failed)
        finally:
            self.writer.close()


class LoggedRobot:
    """A robot driver whose maneuvers (commanded, reached) go to the log; everything else is
    the driver's own."""

    def __init__(self, inner: Any, log: SessionLog) -> None:
        self._inner, self._log = inner, log
        self.window_ns: list[int] = []  #: log times of the running maneuver's messages

    def __getattr__(self, name: str) -> Any:
        return getattr(self._inner, name)

    def execute(self, joint_names: Sequence[str], times_s: np.ndarray, q: np.ndarray) -> Any:
        store, start = self._log.store, time.time()
        times = np.asarray(times_s, float) - float(times_s[0])
        window = self.window_ns = []
        built = messages.joint_trajectory(store, joint_names, times, q, start)
        window.append(self._log.write("/rcmcal/trajectory", built))
        for t, row in zip(times, np.asarray(q, float)):
            built = messages.joint_state(store, joint_names, row, start + t)
            window.append(self._log.write("/rcmcal/joint_states/commanded", built))
        reached = self._inner.execute(joint_names, times_s, q)
        if reached is not None:
            for t, row in zip(times, np.asarray(reached, float)):
                built = messages.joint_state(store, joint_names, row, start + t)
                window.append(self._log.write("/joint_states", built))
        return reached


class LoggedCamera:
    """A plane's camera whose frames go to the log (PNG; those ``log.frames`` keeps, by their
    index within the maneuver) as they pass to the measuring."""

    def __init__(self, inner: CameraDriver, log: SessionLog, plane: str) -> None:
        self._inner, self._log, self.plane = inner, log, plane
        self.window_ns: list[int] = []  #: log times of the running maneuver's logged frames
        self.delivered = 0  #: frames the running maneuver's camera delivered
        log.writer.declare(image_topic(plane), messages.COMPRESSED)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._inner, name)

    def open(self) -> None:
        self._inner.open()

    def close(self) -> None:
        self._inner.close()

    def start(self) -> None:
        self.window_ns, self.delivered = [], 0
        self._inner.start()

    def stop(self) -> None:
        self._inner.stop()

    def abort(self) -> None:
        self._inner.abort()

    def frames(self) -> Iterator[Frame]:
        keeps = self._log.frames.keeps
        for frame in self._inner.frames():
            index, self.delivered = self.delivered, self.delivered + 1
            if keeps(index):
                stamp = frame.camera_time_s if frame.camera_time_s is not None else time.time()
                self.window_ns.append(self._log.image(self.plane, frame.image, stamp))
            yield frame


class LoggedSource(MeasurementSource):
    """The rig's measurements, each one's observations and estimate logged."""

    def __init__(self, rig: RigMeasurement, log: SessionLog) -> None:
        self.rig, self.log = rig, log
        self.joint_limits: JointLimits | None = rig.joint_limits
        self.numbers: dict[str, int] = {}

    def measure(self, plane: str, maneuver: Maneuver) -> PlaneReading:
        reading = self.rig.measure(plane, maneuver)
        self.log.queue.raise_error()  # a frame of this maneuver that did not encode
        number = self.numbers[plane] = self.numbers.get(plane, 0) + 1
        camera = self.rig.plane_cameras[plane].driver
        window = getattr(camera, "window_ns", [])
        details = dict(reading.details)
        stamps = [float(t) for t in details.get("timestamps_s", [])]
        self._observations(plane, details.get("observations") or {}, stamps)
        estimate = {
            key: value
            for key, value in details.items()
            if key not in ("observations", "timestamps_s")
        }
        estimate.update(
            plane=plane,
            maneuver=number,
            image_topic=image_topic(plane),
            rcm_to_tip_mm=reading.rcm_to_tip_mm,
            deviation_deg=reading.deviation_deg,
            log_frames=str(self.log.frames),
            frames_delivered=getattr(camera, "delivered", None),
            frames_logged=len(window),
        )
        window = [*window, *getattr(self.rig.robot_driver, "window_ns", [])]
        if window:  # the maneuver's frames and joint states (sent, then reached) all lie in it
            estimate["start_s"] = self.log.since_start_s(min(window))
            estimate["end_s"] = self.log.since_start_s(max(window) + 1)
        self.log.text(f"/rcmcal/{plane}/rcm_estimate", estimate)
        return reading

    def _observations(self, plane: str, observations: dict, stamps: list[float]) -> None:
        shoulders = observations.get("shoulders_mm", [])
        directions = observations.get("directions", [])
        if len(stamps) != len(shoulders):  # some frames rejected: stamped at the maneuver's end
            stamps = [time.time()] * len(shoulders)
        frame_id, store = f"rcmcal_plane_{plane}", self.log.store
        for stamp, shoulder, direction in zip(stamps, shoulders, directions):
            xyz = [shoulder[0] * 1e-3, shoulder[1] * 1e-3, 0.0]
            self.log.write(f"/rcmcal/{plane}/shoulder", messages.point(store, xyz, stamp, frame_id))
            vector = [direction[0], direction[1], 0.0]
            self.log.write(
                f"/rcmcal/{plane}/needle_direction", messages.vector(store, vector, stamp, frame_id)
            )


def attach(log: SessionLog, rig: RigMeasurement) -> LoggedSource:
    """Wrap the rig's robot driver and cameras (in place) and its measurements for ``log``."""
    rig.robot_driver = LoggedRobot(rig.robot_driver, log)
    for plane, camera in list(rig.plane_cameras.items()):
        wrapped = LoggedCamera(camera.driver, log, plane)
        rig.plane_cameras[plane] = dataclasses.replace(camera, driver=wrapped)
    return LoggedSource(rig, log)


def run_logged(
    plan: CalibrationPlan[RigMeasurement],
    path: str | os.PathLike,
    progress: Callable[[str], None],
    frames: LogFrames = ALL,
) -> CalibrationResult:
    """Run ``plan`` (its rig already open) with the session log written to ``path``, keeping
    the frames ``frames`` says."""
    log = SessionLog(path, frames)
    failed = False
    try:
        source = attach(log, plan.source)

        def logged_progress(text: str) -> None:
            log.text("/rcmcal/progress", {"text": text})
            progress(text)

        result = dataclasses.replace(plan, source=source).run(logged_progress)
        _finish(log, plan, result)
        log.queue.flush()  # every frame encoded: an encoder error fails the run here
        return result
    except BaseException as exc:
        failed = True
        log.text("/rcmcal/error", {"type": type(exc).__name__, "message": str(exc)})
        raise
    finally:
        log.close(failed)


def _finish(
    log: SessionLog, plan: CalibrationPlan[RigMeasurement], result: CalibrationResult
) -> None:
    """Each update and the final parameters (mm or degrees, as the report shows them)."""
    from rcmcal.calibration.loop import parameter_table

    for number, iteration in enumerate(result.iterations, 1):
        log.text("/rcmcal/updates", {"iteration": number, **iteration})
    parameters = parameter_table(
        plan.setup, result.software, list(plan.protocol.instrument_parameters)
    )
    log.text(
        "/rcmcal/parameters",
        {
            "converged": result.converged,
            "stop_reason": result.stop_reason,
            "maneuvers": result.maneuvers,
            "parameters": parameters,
        },
    )
