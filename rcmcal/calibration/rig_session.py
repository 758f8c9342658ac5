"""A robot driver and one camera driver per plane, composed into the loop's measurement source.

:class:`RigMeasurement` opens every camera before anything moves (a missing camera stops the
run while the robot is still), then per maneuver: the plane's camera starts capturing, the
robot driver executes the trajectory, the camera stops and hands back its frames, and the
shared vision pipeline measures them, through the plane's camera model when one is given
(:class:`~rcmcal.vision.camera_model.CameraModel`), else with the plane's pixel size.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from rcmcal.calibration.measure import PlaneReading
from rcmcal.errors import RcmcalError
from rcmcal.rcm import Maneuver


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

    def __post_init__(self) -> None:
        if self.camera_model is None and self.pixel_size_mm is None:
            raise RcmcalError("a plane camera needs a camera model or a pixel size")


class RigMeasurement:
    """The loop's measurement source on a rig (see the module docstring)."""

    def __init__(
        self,
        robot: Any,
        cameras: Mapping[str, PlaneCamera],
        needle_length_mm: float,
        segmenter: str = "opencv",
    ) -> None:
        self.robot_driver = robot
        self.plane_cameras = dict(cameras)
        self.needle_length_mm = needle_length_mm
        self.segmenter = segmenter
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
        camera.driver.start()
        try:
            reached = self.robot_driver.execute(maneuver.joint_names, maneuver.times_s, maneuver.q)
        except BaseException:  # Ctrl-C, SIGTERM or a driver error mid-maneuver: stop the robot
            self._stop_robot()
            raise
        finally:
            frames = camera.driver.stop()
        if not frames:
            raise RcmcalError(f"the camera of plane {plane} delivered no frames")
        evaluation = evaluate_frames(
            [f.image for f in frames],
            pixel_size_mm=camera.pixel_size_mm,
            camera_model=camera.camera_model,
            needle_length_mm=self.needle_length_mm,
            segmenter=self.segmenter,
            include_observations=True,
        )
        details = dict(evaluation)
        details["timestamps_s"] = [f.camera_time_s or f.host_time_s for f in frames]
        if reached is not None:
            lag = np.abs(np.asarray(reached) - maneuver.q)
            details["tracking_error_max"] = float(lag.max()) if lag.size else 0.0
        return PlaneReading(evaluation["rcm_to_tip_mm"], evaluation["deviation_deg"], details)

    def _stop_robot(self) -> None:
        """Ask the robot driver to stop (drivers that can, have ``stop()``); never raises, so
        the interrupt or error that caused it is the one reported."""
        stop = getattr(self.robot_driver, "stop", None)
        if stop is not None:
            try:
                stop()
            except Exception:  # noqa: BLE001 - already unwinding from the first failure
                pass

    def truth(self):  # noqa: ANN201 - RobotModel | None
        """The hidden physical robot, when the robot driver is a simulation or a dry run."""
        return getattr(self.robot_driver, "physical", None)


def build_rig_measurement(
    setup: Any,
    registry: Any,
    robot: Any,
    cameras: Mapping[str, Any],
    needle_length_mm: float,
    segmenter: str = "opencv",
) -> RigMeasurement:
    """A :class:`RigMeasurement` from driver choices (not yet opened).

    Args:
        setup: the :class:`~rcmcal.robot_setup.RobotSetup`.
        registry: the :class:`~rcmcal.plugins.PluginRegistry` the drivers come from.
        robot: a :class:`~rcmcal.rig.DriverChoice` (driver name, raw options).
        cameras: ``{plane: CameraChoice}``, one per plane of the protocol.
        needle_length_mm: shoulder-to-tip length, mm.

    Raises:
        RcmcalError: an unknown or unavailable driver, a bad option, a plane without a camera
            or without a scale (camera file or the driver's own pixel size).
    """
    from rcmcal.drivers.options import parse_options

    robot_spec = registry.robot_driver(robot.driver)
    robot_spec.check_available()
    robot_driver = robot_spec.factory(
        setup=setup, **parse_options(robot_spec.options, robot.options, robot_spec.name)
    )
    planes = [spec.name for spec in setup.plane_specs]
    extra = sorted(set(cameras) - set(planes))
    if extra:
        raise RcmcalError(
            f"cameras for unknown plane(s) {', '.join(extra)} (planes: {', '.join(planes)})"
        )
    built = {}
    for plane in planes:
        if plane not in cameras:
            raise RcmcalError(
                f"no camera for plane {plane} (give one per plane: {', '.join(planes)})"
            )
        built[plane] = _plane_camera(setup, registry, plane, cameras[plane], robot_driver)
    return RigMeasurement(robot_driver, built, needle_length_mm, segmenter)


def _plane_camera(setup: Any, registry: Any, plane: str, choice: Any, robot: Any) -> PlaneCamera:
    from rcmcal.drivers.options import parse_options

    spec = registry.camera_driver(choice.driver)
    spec.check_available()
    options = parse_options(spec.options, choice.options, spec.name)
    context = {"setup": setup, "plane": plane, "robot": robot}
    driver = spec.factory(**options, **{k: context[k] for k in spec.context})
    model = None
    if getattr(choice, "camera_file", None):
        from rcmcal.vision.camera_files import load_camera_model

        model = load_camera_model(choice.camera_file)
    pixel_size = getattr(driver, "pixel_size_mm", None)
    if model is None and pixel_size is None:  # a simulated lens: its own, true camera file
        model = getattr(driver, "camera_model", None)
    if model is None and pixel_size is None:
        raise RcmcalError(
            f"plane {plane}: camera {spec.name!r} gives no scale; it needs the plane's camera file (from camera-calibrate)"
        )
    return PlaneCamera(driver, model, pixel_size)
