"""Every hook of rcmcal's plugin system (pluggy project name ``rcmcal``).

A plugin is a module (or object) with functions named like the hooks below, decorated with
:data:`hookimpl` (imported from :mod:`rcmcal.plugin`), and registered through the entry-point
group ``rcmcal``::

    [project.entry-points.rcmcal]
    myrobot = "myrobot_plugin"

Each hook returns a list of typed descriptors (:mod:`rcmcal.plugin.specs`); names must be unique
across all installed plugins. This module is the one list of hooks: :func:`rcmcal.plugin.manager.hooks`
reads each hook's name (``rcmcal_<kind>s``, filling the registry table ``<kind>s``) and its
descriptor type (the return annotation) from the functions below. See docs/plugins.md.
"""

from __future__ import annotations

import pluggy

from rcmcal.plugin.specs import (
    CameraDriverSpec,
    RobotDriverSpec,
    SegmenterSpec,
    TrackerDriverSpec,
)
from rcmcal.robot.spec import RobotSpec

#: Marks the functions below as rcmcal's hooks (project name ``rcmcal``).
hookspec = pluggy.HookspecMarker("rcmcal")
#: Marks a plugin's function as the implementation of the hook of its name (``@hookimpl``).
hookimpl = pluggy.HookimplMarker("rcmcal")


@hookspec
def rcmcal_robots() -> list[RobotSpec]:
    """Register robots.

    Returns:
        A list of :class:`~rcmcal.robot.spec.RobotSpec`, one per robot.

    Example::

        @hookimpl
        def rcmcal_robots():
            return [RobotSpec(name="myarm", description="6-DoF arm with a needle",
                              urdf=str(Path(__file__).with_name("myarm.urdf")),
                              tip_frame="needle_tip", instrument_parameters=("tool.z",))]
    """


@hookspec
def rcmcal_segmenters() -> list[SegmenterSpec]:
    """Register segmentation backends that find the needle and its shoulder in a frame.

    Returns:
        A list of :class:`~rcmcal.plugin.specs.SegmenterSpec`. ``factory()`` returns a
        :class:`~rcmcal.vision.segment.Segmenter`: ``segment(image) -> Segmentation``.

    Example::

        @hookimpl
        def rcmcal_segmenters():
            return [SegmenterSpec(name="mynet", description="my network",
                                  factory=MyNetSegmenter, requires=("onnxruntime",))]
    """


@hookspec
def rcmcal_camera_drivers() -> list[CameraDriverSpec]:
    """Register camera drivers (one camera per working plane).

    Returns:
        A list of :class:`~rcmcal.plugin.specs.CameraDriverSpec`. ``factory(**options)``
        returns a :class:`~rcmcal.drivers.frames.CameraDriver`: ``open()``, ``close()``,
        ``start()``, ``frames() -> Iterator[Frame]`` (as they arrive), ``stop()``, ``abort()``,
        ``pixel_size_mm``, ``camera_model``
        (:class:`~rcmcal.drivers.frames.BackgroundCapture` gives them to a ``grab(1)``). Declare
        every option (:class:`~rcmcal.drivers.options.DriverOption`); values arrive typed.

    Example::

        @hookimpl
        def rcmcal_camera_drivers():
            return [CameraDriverSpec(name="mycam", description="my lab's camera",
                                     factory=MyCamera,
                                     options=(DriverOption("ip", "str", help="address"),))]
    """


@hookspec
def rcmcal_robot_drivers() -> list[RobotDriverSpec]:
    """Register robot drivers that execute joint trajectories.

    Returns:
        A list of :class:`~rcmcal.plugin.specs.RobotDriverSpec`. ``factory(setup=RobotSetup,
        **options)`` returns a :class:`~rcmcal.plugin.robot_driver.RobotDriver`:
        ``execute(joint_names, times_s, q) -> q_reached`` (rad or m per joint, one row per
        sample), optionally ``stop()``, ``close()`` and ``joint_limits``; it must refuse what it
        cannot do safely.

    Example::

        @hookimpl
        def rcmcal_robot_drivers():
            return [RobotDriverSpec(name="myrobot", description="my robot over TCP",
                                    factory=MyRobot,
                                    options=(DriverOption("host", "str", help="controller"),))]
    """


@hookspec
def rcmcal_tracker_drivers() -> list[TrackerDriverSpec]:
    """Register optical tracker drivers (the loop's measurement instead of the cameras).

    Returns:
        A list of :class:`~rcmcal.plugin.specs.TrackerDriverSpec`. ``factory(**options)``
        returns a :class:`~rcmcal.tracking.driver.TrackerDriver`: ``open()``, ``close()``,
        ``start()``, ``stop()``, ``poses() -> PoseSeries`` (the marker's 4x4 poses in mm,
        tracked between start and stop), optionally ``tool`` (a true tool definition).
        Declare every option (:class:`~rcmcal.drivers.options.DriverOption`).

    Example::

        @hookimpl
        def rcmcal_tracker_drivers():
            return [TrackerDriverSpec(name="labtracker", description="my lab's tracker",
                                      factory=LabTracker,
                                      options=(DriverOption("host", "str", help="address"),))]
    """
