"""The one frame-measurement source: a robot driver and one camera driver per plane, composed
into the loop's measurement source. ``rcmcal calibrate`` and the study (its ``render`` model,
through the simulator's session, :meth:`RigMeasurement.of_session`) both measure through it.

:class:`RigMeasurement` opens every camera before anything moves (a missing camera stops the
run while the robot is still), then per maneuver: the plane's camera starts capturing, the
robot driver executes the trajectory, the camera stops; meanwhile the shared vision pipeline
measures each frame as it arrives (:class:`~rcmcal.drivers.feed.FrameFeed`), through the
plane's camera model when one is given (:class:`~rcmcal.vision.camera_model.CameraModel`), else
with the plane's pixel size. With spooling (``spool=True``, ``rcmcal calibrate``'s) each frame
goes to disk as it arrives (:class:`~rcmcal.drivers.spool.FrameSpool`) and is measured as it
is read back, so a camera faster than the measuring piles its frames up on disk, not in
memory; without (a simulated camera, which renders a frame only when it is asked for), the
frames go straight to the measuring.

The rig's joint limits (:class:`~rcmcal.robot.limits.JointLimits`: a joint limits file and what
the robot driver declares) are :attr:`RigMeasurement.joint_limits`; the loop slows every
maneuver to fit them and refuses what exceeds them before anything moves.

Ctrl-C or SIGTERM (a ``KeyboardInterrupt``) mid-maneuver calls the robot driver's ``stop()``,
ends the capture with the camera's ``abort()`` (no waiting for the rest of the maneuver) and,
when spooling, holds the frames grabbed so far, unmeasured, as
:attr:`RigMeasurement.interrupted` for the caller to keep (``rcmcal calibrate`` writes them to a
folder ``rcmcal evaluate`` reads): they wait in a :class:`~rcmcal.drivers.spool.FrameSpool` on
disk, not in memory. The interrupt itself goes on.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from rcmcal.calibration.measure import MeasurementSource, PlaneReading
from rcmcal.contracts import CameraDriver, Frame, RobotDriver, complete
from rcmcal.drivers.feed import FrameFeed, evaluate_with_depth, side_camera_name
from rcmcal.drivers.spool import FrameSpool
from rcmcal.errors import RcmcalError
from rcmcal.robot.limits import JointLimits
from rcmcal.robot.rcm import Maneuver

if TYPE_CHECKING:
    from rcmcal.robot.model import RobotModel
    from rcmcal.vision.camera_model import CameraModel
    from rcmcal.vision.evaluate import FrameEvaluator
    from rcmcal.vision.segment import Segmenter


@dataclass(frozen=True)
class PlaneCamera:
    """A plane's camera driver (opened by :class:`RigMeasurement`) and how its pixels scale.

    Attributes:
        driver: the camera (the camera contract, :class:`~rcmcal.drivers.frames.CameraDriver`).
        camera_model: the plane's calibrated camera (a ``CameraModel``), or None.
        pixel_size_mm: mm per pixel at the needle's plane when there is no camera model.
    """

    driver: CameraDriver
    camera_model: CameraModel | None = None
    pixel_size_mm: float | None = None
    camera_file: str | None = None  #: where ``camera_model`` was read from, for messages
    label: str = ""  #: the driver's name and its device (serial, topic), for the banner

    def __post_init__(self) -> None:
        if self.camera_model is None and self.pixel_size_mm is None:
            raise RcmcalError("a plane camera needs a camera model or a pixel size")

    @classmethod
    def declared(cls, driver: CameraDriver, label: str = "") -> PlaneCamera:
        """A camera driver scaled as it declares itself: its ``pixel_size_mm``, else (a
        simulated lens) its own true ``camera_model``, as ``rcmcal calibrate`` scales a plane
        without a camera file."""
        pixel_size = driver.pixel_size_mm
        model = driver.camera_model if pixel_size is None else None
        return cls(driver, model, pixel_size, label=label)


class FrameSession(Protocol):
    """A robot driver and its cameras in one object (the simulator's
    :class:`~rcmcal.sim.world.SimulatedSession`): ``robot`` executes joint trajectories (rad or
    m per joint, the robot driver's ``execute``); ``cameras`` has one camera driver per plane
    (the camera contract, :class:`~rcmcal.contracts.CameraDriver`), each declaring its
    own scale (:meth:`PlaneCamera.declared`)."""

    robot: RobotDriver
    cameras: Mapping[str, CameraDriver]


@dataclass(frozen=True)
class InterruptedManeuver:
    """The frames of a maneuver an interrupt cut short, not measured.

    Attributes:
        plane: the plane's name.
        number: the plane's maneuver number, from 1.
        maneuver: what was commanded.
        frames: the :class:`~rcmcal.drivers.frames.Frame` objects grabbed before the interrupt,
            in order (read from the rig's spool one at a time: iterate, do not keep them all).
        complete: True when the camera had delivered the whole maneuver (the interrupt came
            while it was being measured).
        camera: the plane's camera (its scale, for measuring the frames later).
    """

    plane: str
    number: int
    maneuver: Maneuver
    frames: Sequence[Frame]
    complete: bool
    camera: PlaneCamera


class RigMeasurement(MeasurementSource):
    """The loop's measurement source on a rig (see the module docstring).

    ``spool``: each frame goes to disk as it arrives and is measured as it is read back (a
    live camera's frames never pile up in memory; an interrupt keeps them); False: measured as
    they arrive, kept nowhere (a simulated camera renders each when it is asked for).
    ``spool_dir``: where the running maneuver's frames wait on disk (:mod:`rcmcal.drivers.spool`;
    None: the system's temporary folder, or ``/var/tmp`` when that is a tmpfs).
    """

    def __init__(
        self,
        robot: Any,
        cameras: Mapping[str, PlaneCamera],
        needle_length_mm: float,
        segmenter: Segmenter,
        joint_limits: JointLimits | None = None,
        follow: bool = True,
        robot_label: str = "",
        spool_dir: str | os.PathLike | None = None,
        depth_from_side: bool = True,
        spool: bool = True,
        joint_types: Mapping[str, str] | None = None,
    ) -> None:
        self.robot_driver = robot
        #: joint name -> URDF type, for the joint lag's units (None or a missing name: revolute)
        self.joint_types = dict(joint_types or {})
        #: measure the needle's depth through another plane's camera where both camera files
        #: share a rig frame (:mod:`rcmcal.vision.needle_offset`), and correct the scale
        self.depth_from_side = depth_from_side
        self.robot_label = robot_label  #: the robot driver's name and device, for the banner
        self.follow = follow  #: follow the needle's window (exact; False: every full frame)
        self.plane_cameras = dict(cameras)
        self.needle_length_mm = needle_length_mm
        self.segmenter = segmenter
        self.joint_limits = joint_limits  #: the rig's limits, for the loop (None: the URDF's)
        self.spool = spool  #: spool each frame to disk before it is measured
        self.spool_dir = spool_dir
        #: called as ``progress(frames measured, None, note)`` while a maneuver is measured
        self.progress: Callable[..., None] | None = None
        self.interrupted: InterruptedManeuver | None = None  #: set by an interrupt mid-maneuver
        self._numbers: dict[str, int] = {}
        self._opened: list[Any] = []

    @classmethod
    def of_session(
        cls,
        session: FrameSession,
        needle_length_mm: float,
        segmenter: Segmenter,
        follow: bool = True,
        spool: bool = False,
    ) -> RigMeasurement:
        """The source of a :class:`FrameSession` (the simulator's: the study's ``render`` model),
        each camera scaled as it declares itself (:meth:`PlaneCamera.declared`); not spooled by
        default (the simulator renders a frame only when it is measured).

        Args:
            session: the robot and its cameras.
            needle_length_mm: shoulder-to-tip length (mm).
            segmenter: the segmentation backend (an instance, e.g. a
                :class:`~rcmcal.plugin.specs.SegmenterSpec`'s ``factory()``).
            follow: follow the needle's window from frame to frame (:mod:`rcmcal.vision.live`;
                the same result as measuring every frame on its own, at about half the CPU
                time); ``False`` measures every frame on the full frame.
            spool: as :class:`RigMeasurement`'s.
        """
        cameras = {name: PlaneCamera.declared(c) for name, c in session.cameras.items()}
        return cls(session.robot, cameras, needle_length_mm, segmenter, follow=follow, spool=spool)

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
        close_robot = complete(self.robot_driver, "robot driver").close
        if close_robot is not None:
            close_robot()

    def __enter__(self) -> RigMeasurement:
        self.open()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def measure(self, plane: str, maneuver: Maneuver) -> PlaneReading:
        """Execute ``maneuver`` while the plane's camera (and the camera that measures the
        needle's depth, :meth:`side_camera`) captures it; each frame is measured as it arrives
        (spooled to disk first, when the rig spools), only its observation kept."""
        if plane not in self.plane_cameras:
            known = ", ".join(sorted(self.plane_cameras)) or "none"
            raise RcmcalError(f"no camera watches plane {plane!r} (cameras: {known})")
        camera = self.plane_cameras[plane]
        number = self._numbers[plane] = self._numbers.get(plane, 0) + 1
        self.interrupted = None
        side_name = self.side_camera(plane)
        capture = _Capture(self, camera, self._ticker(plane))
        captures = [capture]
        held = _Held(self, plane, number, maneuver, camera, capture.spool)
        stopped = False  # the camera's capture ended normally: the whole maneuver is coming
        try:
            if side_name is not None:  # it measures the needle's depth
                captures.append(_Capture(self, self.plane_cameras[side_name]))
            reached = self.robot_driver.execute(maneuver.joint_names, maneuver.times_s, maneuver.q)
            for c in captures:  # the robot driver is done; the cameras may still deliver
                c.camera.driver.stop()
            stopped = True
            for c in captures:
                c.feed.join()
        except BaseException as exc:  # Ctrl-C, SIGTERM or a driver error mid-maneuver
            self._stop_robot()
            for c in captures:
                c.abandon()
            held.keep_if(isinstance(exc, KeyboardInterrupt), complete=stopped)
            raise
        try:
            evaluation = self._evaluate(plane, captures, side_name)
        except KeyboardInterrupt:  # grabbed in full, not yet measured: keep them too
            held.keep_if(True, complete=True)
            raise
        finally:
            for c in captures:
                c.close()
        details = dict(evaluation)
        details["timestamps_s"] = list(capture.feed.timestamps_s)
        if reached is not None:
            details.update(self.tracking_error(maneuver, reached))
        return PlaneReading(evaluation["rcm_to_tip_mm"], evaluation["deviation_deg"], details)

    def tracking_error(self, maneuver: Maneuver, reached: Any) -> dict[str, float]:
        """The joint lag, reached against commanded, at its worst sample and joint:
        ``tracking_error_max_deg`` over the revolute joints (degrees) and, where the robot has
        prismatic joints, ``tracking_error_max_mm`` over those (millimetres)."""
        lag = np.abs(np.asarray(reached, dtype=float) - maneuver.q)
        prismatic = np.array(
            [self.joint_types.get(n) == "prismatic" for n in maneuver.joint_names], dtype=bool
        )
        revolute, linear = lag[..., ~prismatic], lag[..., prismatic]
        out = {
            "tracking_error_max_deg": float(np.degrees(revolute.max())) if revolute.size else 0.0
        }
        if prismatic.any():
            out["tracking_error_max_mm"] = float(linear.max() * 1e3) if linear.size else 0.0
        return out

    def side_camera(self, plane: str) -> str | None:
        """The other plane whose camera measures this plane's needle depth (None: no
        correction; :func:`~rcmcal.drivers.feed.side_camera_name`)."""
        return side_camera_name(self.plane_cameras, plane) if self.depth_from_side else None

    def _evaluate(
        self, plane: str, captures: list[_Capture], side_name: str | None
    ) -> dict[str, Any]:
        """The plane's evaluation once its frames are in; through the side camera's depth
        when there is one."""
        capture = captures[0]
        feed = capture.feed
        if not feed.delivered:
            self._stop_robot()
            _raise_camera_error(feed)  # the camera's own reason, when it gave one
            raise RcmcalError(f"the camera of plane {plane} delivered no frames")
        side = None
        if side_name is not None:
            model = self.plane_cameras[side_name].camera_model
            side = (side_name, captures[1].feed.finished(), model)
        return evaluate_with_depth(feed.finished(), capture.camera.camera_model, side)

    def _ticker(self, plane: str) -> Callable[[int], None] | None:
        """``progress(frames measured, None, plane)``, when there is a progress callback."""
        progress = self.progress
        if progress is None:
            return None
        return lambda count: progress(count, None, f"plane {plane}")

    def _evaluator(self, camera: PlaneCamera) -> FrameEvaluator:
        from rcmcal.vision.evaluate import FrameEvaluator

        return FrameEvaluator(
            pixel_size_mm=camera.pixel_size_mm,
            camera=camera.camera_model,
            needle_length_mm=self.needle_length_mm,
            segmenter=self.segmenter,
            include_observations=True,
            follow=self.follow,
        )

    def _stop_robot(self) -> None:
        """Ask the robot driver to stop (drivers that can, have ``stop()``); never raises, so
        the interrupt or error that caused it is the one reported."""
        stop = complete(self.robot_driver, "robot driver").stop
        if stop is not None:
            try:
                stop()
            except Exception:  # noqa: BLE001 - already unwinding from the first failure
                pass

    def truth(self) -> RobotModel | None:
        """The hidden physical robot, when the robot driver is a simulation or a dry run."""
        return complete(self.robot_driver, "robot driver").physical


def _raise_camera_error(feed: FrameFeed) -> None:
    """Raise the error that ended a feed without frames (a camera's), if any."""
    from rcmcal.vision.frames import VisionInputError

    try:
        feed.result()
    except VisionInputError:  # no frames and no error of the camera's: "no frames to evaluate"
        return


class _Capture:
    """One camera capturing a maneuver: started at once, each frame measured as it arrives (a
    :class:`FrameFeed`); when the rig spools, written to disk first and measured as it is read
    back."""

    def __init__(
        self,
        rig: RigMeasurement,
        camera: PlaneCamera,
        ticker: Callable[[int], None] | None = None,
    ) -> None:
        self.camera = camera
        self.evaluator = rig._evaluator(camera)
        self.spool = FrameSpool(rig.spool_dir) if rig.spool else None
        camera.driver.start()
        frames: Iterator[Frame]
        if self.spool is None:
            frames = _ticked(camera.driver.frames(), ticker)
        else:
            self.spool.take(camera.driver.frames())  # on disk as they arrive, measured as read
            frames = self.spool.replay(ticker)
        self.feed = FrameFeed(frames, self.evaluator)

    def abandon(self) -> None:
        self.feed.abandon(self.camera.driver)

    def close(self) -> None:
        self.evaluator.close()
        if self.spool is not None:
            self.spool.close()


def _ticked(frames: Iterator[Frame], ticker: Callable[[int], None] | None) -> Iterator[Frame]:
    """``frames``, calling ``ticker(count)`` as each has been handed on (as the spool's replay
    does)."""
    if ticker is None:
        yield from frames
        return
    for count, frame in enumerate(frames, 1):
        yield frame
        ticker(count)


@dataclass(frozen=True)
class _Held:
    """What an interrupt of one maneuver keeps: the frames its camera delivered, spooled (None:
    not spooled, nothing is kept)."""

    rig: RigMeasurement
    plane: str
    number: int
    maneuver: Maneuver
    camera: PlaneCamera
    spool: FrameSpool | None

    def keep_if(self, interrupted: bool, complete: bool) -> None:
        """Hand the spooled frames to ``rig.interrupted`` (an interrupt, some frames), else
        remove them."""
        if self.spool is None:
            return
        frames = self.spool.frames() if interrupted else ()
        if frames:
            self.rig.interrupted = InterruptedManeuver(
                self.plane, self.number, self.maneuver, frames, complete, self.camera
            )
        self.spool.close()
