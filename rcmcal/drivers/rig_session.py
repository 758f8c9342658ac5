"""A robot driver and one camera driver per plane, composed into the loop's measurement source.

:class:`RigMeasurement` opens every camera before anything moves (a missing camera stops the
run while the robot is still), then per maneuver: the plane's camera starts capturing, the
robot driver executes the trajectory, the camera stops and hands back its frames, and the
shared vision pipeline measures them, through the plane's camera model when one is given
(:class:`~rcmcal.vision.camera_model.CameraModel`), else with the plane's pixel size.

The rig's joint limits (:class:`~rcmcal.robot.limits.JointLimits`: a joint limits file and what
the robot driver declares) are :attr:`RigMeasurement.joint_limits`; the loop slows every
maneuver to fit them and refuses what exceeds them before anything moves.

Ctrl-C or SIGTERM (a ``KeyboardInterrupt``) mid-maneuver calls the robot driver's ``stop()``,
takes the frames grabbed so far from the camera (its ``abort()`` when it has one, which does
not wait for the rest of the maneuver) and holds them, unmeasured, as
:attr:`RigMeasurement.interrupted` for the caller to keep (``rcmcal calibrate`` writes them to
a folder ``rcmcal evaluate`` reads); the interrupt itself goes on.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from rcmcal.calibration.measure import MeasurementSource, PlaneReading
from rcmcal.errors import RcmcalError
from rcmcal.robot.limits import JointLimits
from rcmcal.robot.rcm import Maneuver

if TYPE_CHECKING:
    from rcmcal.robot.model import RobotModel
    from rcmcal.vision.segment import Segmenter


@dataclass(frozen=True)
class PlaneCamera:
    """A plane's camera driver (opened by :class:`RigMeasurement`) and how its pixels scale.

    Attributes:
        driver: a :class:`~rcmcal.drivers.frames.CameraDriver`.
        camera_model: the plane's calibrated camera (a ``CameraModel``), or None.
        pixel_size_mm: mm per pixel at the needle's plane when there is no camera model.
    """

    driver: Any
    camera_model: Any = None
    pixel_size_mm: float | None = None
    camera_file: str | None = None  #: where ``camera_model`` was read from, for messages
    label: str = ""  #: the driver's name and its device (serial, topic), for the banner

    def __post_init__(self) -> None:
        if self.camera_model is None and self.pixel_size_mm is None:
            raise RcmcalError("a plane camera needs a camera model or a pixel size")


@dataclass(frozen=True)
class InterruptedManeuver:
    """The frames of a maneuver an interrupt cut short, not measured.

    Attributes:
        plane: the plane's name.
        number: the plane's maneuver number, from 1.
        maneuver: what was commanded.
        frames: the :class:`~rcmcal.drivers.frames.Frame` objects grabbed before the interrupt.
        complete: True when the camera had delivered the whole maneuver (the interrupt came
            while it was being measured).
        camera: the plane's camera (its scale, for measuring the frames later).
    """

    plane: str
    number: int
    maneuver: Maneuver
    frames: list
    complete: bool
    camera: PlaneCamera


class RigMeasurement(MeasurementSource):
    """The loop's measurement source on a rig (see the module docstring).

    Args:
        robot: the robot driver (``execute(joint_names, times_s, q) -> q_reached | None``;
            optionally ``stop()``, ``close()``, and ``physical``, the hidden robot model of a
            simulated one).
        cameras: the camera of every plane.
        needle_length_mm: shoulder-to-tip length (mm).
        segmenter: the segmentation backend (an instance).
        joint_limits: the rig's limits beyond the URDF's (None: the URDF's only).
        track: follow the needle's window (exact; False: segment every full frame).
        robot_label: the robot driver's name and device, for the banner.

    The command builds one with :func:`rcmcal.plugin.resolve.build_rig_measurement`.
    """

    def __init__(
        self,
        robot: Any,
        cameras: Mapping[str, PlaneCamera],
        needle_length_mm: float,
        segmenter: Segmenter,
        joint_limits: JointLimits | None = None,
        track: bool = True,
        robot_label: str = "",
    ) -> None:
        self.robot_driver = robot
        self.robot_label = robot_label  #: the robot driver's name and device, for the banner
        self.track = track  #: follow the needle's window (exact; False: every full frame)
        self.plane_cameras = dict(cameras)
        self.needle_length_mm = needle_length_mm
        self.segmenter = segmenter
        self.joint_limits = joint_limits  #: the rig's limits, for the loop (None: the URDF's)
        self.interrupted: InterruptedManeuver | None = None  #: set by an interrupt mid-maneuver
        self._numbers: dict[str, int] = {}
        self._opened: list[Any] = []

    def open(self) -> None:
        """Open every camera; on any failure close those opened, so nothing is left held."""
        try:
            for camera in self.plane_cameras.values():
                camera.driver.open()
                self._opened.append(camera.driver)
        except BaseException:
            self.close()
            raise

    def close(self) -> None:
        while self._opened:
            self._opened.pop().close()
        close_robot = getattr(self.robot_driver, "close", None)
        if close_robot is not None:
            close_robot()

    def __enter__(self) -> RigMeasurement:
        self.open()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def measure(self, plane: str, maneuver: Maneuver) -> PlaneReading:
        from rcmcal.vision.evaluate import evaluate_frames

        if plane not in self.plane_cameras:
            known = ", ".join(sorted(self.plane_cameras)) or "none"
            raise RcmcalError(f"no camera watches plane {plane!r} (cameras: {known})")
        camera = self.plane_cameras[plane]
        number = self._numbers[plane] = self._numbers.get(plane, 0) + 1
        self.interrupted = None
        camera.driver.start()
        moving = True
        try:
            reached = self.robot_driver.execute(maneuver.joint_names, maneuver.times_s, maneuver.q)
            moving = False  # the robot driver is done; the camera may still wait for frames
            frames = camera.driver.stop()
        except BaseException as exc:  # Ctrl-C, SIGTERM or a driver error mid-maneuver
            self._stop_robot()
            grabbed = self._frames_so_far(camera.driver, stopping=not moving)
            if isinstance(exc, KeyboardInterrupt) and grabbed:
                self.interrupted = InterruptedManeuver(
                    plane, number, maneuver, grabbed, False, camera
                )
            raise
        if not frames:
            raise RcmcalError(f"the camera of plane {plane} delivered no frames")
        try:
            evaluation = evaluate_frames(
                [f.image for f in frames],
                pixel_size_mm=camera.pixel_size_mm,
                camera_model=camera.camera_model,
                needle_length_mm=self.needle_length_mm,
                segmenter=self.segmenter,
                include_observations=True,
                track=self.track,
            )
        except KeyboardInterrupt:  # grabbed in full, not yet measured: keep them too
            self.interrupted = InterruptedManeuver(plane, number, maneuver, frames, True, camera)
            raise
        details = dict(evaluation)
        details["timestamps_s"] = [f.camera_time_s or f.host_time_s for f in frames]
        if reached is not None:
            lag = np.abs(np.asarray(reached) - maneuver.q)
            details["tracking_error_max"] = float(lag.max()) if lag.size else 0.0
        return PlaneReading(evaluation["rcm_to_tip_mm"], evaluation["deviation_deg"], details)

    @staticmethod
    def _frames_so_far(driver: Any, stopping: bool) -> list:
        """Stop the camera after an interrupt or error; the frames it had grabbed. Uses the
        driver's ``abort()`` (no waiting for the rest of the maneuver) when it has one, else
        ``stop()`` unless that is what was interrupted. Never raises an ``Exception``, so the
        first failure is the one reported."""
        abort = getattr(driver, "abort", None)
        try:
            if abort is not None:
                return list(abort() or [])
            if not stopping:
                return list(driver.stop() or [])
        except Exception:  # noqa: BLE001 - already unwinding from the first failure
            pass
        return []

    def _stop_robot(self) -> None:
        """Ask the robot driver to stop (drivers that can, have ``stop()``); never raises, so
        the interrupt or error that caused it is the one reported."""
        stop = getattr(self.robot_driver, "stop", None)
        if stop is not None:
            try:
                stop()
            except Exception:  # noqa: BLE001 - already unwinding from the first failure
                pass

    def truth(self) -> RobotModel | None:
        """The hidden physical robot, when the robot driver is a simulation or a dry run."""
        return getattr(self.robot_driver, "physical", None)
