"""Plugin names resolved through a registry into instances: a segmenter, and a rig's robot
driver and camera drivers (or its tracker driver) composed into its measurement source.

A command (``rcmcal calibrate``, ``evaluate``, ``study``) calls these once, at its edge, and
hands the instances down; nothing below the command looks a name up.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from rcmcal.drivers.rig_session import PlaneCamera, RigMeasurement
from rcmcal.errors import PluginError, RcmcalError
from rcmcal.plugin.build import build
from rcmcal.plugin.manager import PluginRegistry, default_registry

if TYPE_CHECKING:
    from rcmcal.calibration.tracked import TrackerMeasurement
    from rcmcal.contracts import CameraDriver, RobotDriver, Segmenter
    from rcmcal.drivers.rig import CameraChoice, RobotChoice, TrackerChoice
    from rcmcal.plugin.specs import CameraDriverSpec
    from rcmcal.robot.limits import JointLimits
    from rcmcal.robot.setup import RobotSetup


def make_segmenter(name: str, registry: PluginRegistry | None = None) -> Segmenter:
    """The segmenter registered as ``name`` (default registry: every installed plugin).

    Raises:
        RcmcalError: an unknown name, a backend whose requirements are missing, or a factory
            that raised or returned no ``segment()`` method (:func:`~rcmcal.plugin.build.build`).
    """
    registry = default_registry() if registry is None else registry
    spec = registry.segmenter(name)
    spec.check_available()
    return build(spec, {}, registry.plugin_of("segmenter", name))


def build_rig_measurement(
    setup: RobotSetup,
    registry: PluginRegistry,
    robot: RobotChoice,
    cameras: Mapping[str, CameraChoice],
    segmenter: Segmenter,
    follow: bool = True,
) -> RigMeasurement:
    """A :class:`~rcmcal.drivers.rig_session.RigMeasurement` from driver choices (not yet
    opened).

    Args:
        setup: the robot; its planes each need a camera, its needle length (mm) is measured.
        registry: where the drivers come from.
        robot: the robot driver's name, raw options and joint limits file.
        cameras: ``{plane: CameraChoice}``, one per plane of the robot.
        segmenter, follow: how frames are measured (:func:`rcmcal.vision.evaluate.evaluate_frames`).

    The joint limits are the file's (checked against the robot's joints) and what the robot
    driver declares (its ``joint_limits`` attribute), per joint the smaller.

    Raises:
        RcmcalError: an unknown or unavailable driver, a bad option, a bad joint limits file,
            a plane without a camera or without a scale (camera file or the driver's own pixel
            size).
    """
    robot_driver, limits, label = _robot_driver(setup, registry, robot)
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
    needle_length_mm = setup.needle_length_m * 1e3
    model = setup.model
    types = {j.name: j.type for j in model.all_joints if j.movable}
    return RigMeasurement(
        robot_driver,
        built,
        needle_length_mm,
        segmenter,
        limits,
        follow,
        robot_label=label,
        joint_types=types,
    )


def _robot_driver(
    setup: RobotSetup, registry: PluginRegistry, robot: RobotChoice
) -> tuple[RobotDriver, JointLimits | None, str]:
    """The robot driver built from its options, the joint limits (the file's, tightened by what
    the driver declares) and the banner's label."""
    from rcmcal.drivers.options import parse_options
    from rcmcal.robot.limits import load_joint_limits, parse_joint_limits

    spec = registry.robot_driver(robot.driver)
    spec.check_available()
    limits = None
    if robot.joint_limits:
        limits = load_joint_limits(robot.joint_limits).check(setup.model)
    context = {"joint_limits": limits}
    options = parse_options(spec.options, robot.options, spec.name)
    needed = {k: context[k] for k in spec.context}
    plugin = registry.plugin_of("robot driver", spec.name)
    robot_driver = build(spec, {"setup": setup, **options, **needed}, plugin)
    declared = robot_driver.joint_limits  # optional: None unless the driver declares limits
    if declared is not None and declared is not limits:
        where = f"robot driver {spec.name!r}"
        limits = parse_joint_limits(declared, where).check(setup.model).tightest(limits)
    return robot_driver, limits, robot.label


def _plane_camera(
    setup: RobotSetup,
    registry: PluginRegistry,
    plane: str,
    choice: CameraChoice,
    robot: RobotDriver,
) -> PlaneCamera:
    """A plane's camera driver built from its options, and its scale: the camera file's model,
    else the driver's own pixel size, else (a simulated lens) the driver's true camera model."""
    from rcmcal.drivers.options import parse_options

    spec = registry.camera_driver(choice.driver)
    spec.check_available()
    options = parse_options(spec.options, choice.options, spec.name)
    context = {"setup": setup, "plane": plane, "robot": robot}
    driver = make_camera_driver(
        spec, options, context, registry.plugin_of("camera driver", spec.name)
    )
    model = None
    if choice.camera_file:
        from rcmcal.vision.camera_files import load_camera_model, weak_camera_warning

        model = load_camera_model(choice.camera_file)
        weak = weak_camera_warning(model)
        if weak:
            import sys

            print(f"warning: plane {plane}: {weak}", file=sys.stderr)
    pixel_size = driver.pixel_size_mm
    if model is None and pixel_size is None:  # a simulated lens: its own, true camera file
        model = driver.camera_model
    if model is None and pixel_size is None:
        raise RcmcalError(
            f"plane {plane}: camera {spec.name!r} gives no scale; it needs the plane's camera "
            "file (from camera-calibrate)"
        )
    return PlaneCamera(driver, model, pixel_size, choice.camera_file, choice.label)


def build_tracker_measurement(
    setup: RobotSetup, registry: PluginRegistry, robot: RobotChoice, tracker: TrackerChoice
) -> TrackerMeasurement:
    """A :class:`~rcmcal.calibration.tracked.TrackerMeasurement` from driver choices (not yet
    opened): the robot driver as for cameras, the tracker driver and its tool (the tool file,
    else the tracker's own true tool, a simulation's).

    Raises:
        RcmcalError: an unknown or unavailable driver, a bad option, a bad tool file, no tool.
    """
    from rcmcal.calibration.tracked import TrackerMeasurement
    from rcmcal.drivers.options import parse_options
    from rcmcal.tracking.tool import load_tool

    robot_driver, limits, label = _robot_driver(setup, registry, robot)
    spec = registry.tracker_driver(tracker.driver)
    spec.check_available()
    options = parse_options(spec.options, tracker.options, spec.name)
    context = {"setup": setup, "robot": robot_driver}
    needed = {k: context[k] for k in spec.context}
    device = build(spec, {**options, **needed}, registry.plugin_of("tracker driver", spec.name))
    tool = load_tool(tracker.tool_file) if tracker.tool_file else None
    return TrackerMeasurement(robot_driver, device, tool, limits, label, tracker.label)


def make_camera_driver(
    spec: CameraDriverSpec,
    options: Mapping[str, Any],
    context: Mapping[str, Any] | None = None,
    plugin: str | None = None,
) -> CameraDriver:
    """The camera driver of ``spec``'s factory called with ``options`` and the ``context``
    entries it declares (a simulated camera's setup, plane and robot).

    Raises:
        PluginError: a context entry it needs is not given (``rcmcal record`` has no rig), the
            factory raised, or it returned something without a camera driver's methods.
    """
    context = context or {}
    missing = [key for key in spec.context if key not in context]
    if missing:
        raise PluginError(
            f"camera driver {spec.name!r} captures only inside `rcmcal calibrate` (it needs "
            f"the {', '.join(missing)} of a rig); record from a real camera"
        )
    needed = {k: context[k] for k in spec.context}
    return build(spec, {**options, **needed}, plugin)
