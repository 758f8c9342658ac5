"""rcmcal's plugin API: everything a plugin imports, from this one module.

A plugin is an ordinary Python package with functions named after rcmcal's hooks, decorated
with :data:`hookimpl`, and an entry point in the group ``rcmcal`` of its ``pyproject.toml``::

    [project.entry-points.rcmcal]
    myarm = "myarm_plugin"

Each hook takes no arguments and returns a list of descriptors (frozen dataclasses)::

    rcmcal_robots()          -> list[RobotSpec]         robots (ROBOT), planes as PlaneSpec
    rcmcal_robot_drivers()   -> list[RobotDriverSpec]   --robot-driver NAME
    rcmcal_camera_drivers()  -> list[CameraDriverSpec]  --camera-driver NAME, one per plane
    rcmcal_tracker_drivers() -> list[TrackerDriverSpec] --tracker-driver NAME
    rcmcal_segmenters()      -> list[SegmenterSpec]     --segmenter NAME

A name belongs to the first plugin that registers it for its kind (rcmcal's builtins first);
a later entry of that name is refused, named by ``rcmcal plugins``, and the rest of its plugin
loads. For example::

    from rcmcal.plugin import DriverOption, RobotDriverBase, RobotDriverSpec, hookimpl

    class LabArm(RobotDriverBase):
        def __init__(self, setup, host):
            ...
        def execute(self, joint_names, times_s, q):
            ...

    @hookimpl
    def rcmcal_robot_drivers() -> list[RobotDriverSpec]:
        return [RobotDriverSpec(name="labarm", description="my lab's arm over TCP",
                                factory=LabArm,
                                options=(DriverOption("host", "str", "10.0.0.2"),))]

Each factory returns what its protocol (in :mod:`rcmcal.contracts`) requires; the optional
members are declared once, with their defaults, in :data:`OPTIONAL` (a base class gives them
all; rcmcal gives an object that lacks one the default):

- :class:`RobotDriver`, built as ``factory(setup=RobotSetup, **options)``: requires
  ``execute(joint_names, times_s, q) -> q_reached | None`` (rad or m, s); optional ``stop``,
  ``close``, ``connect`` (ahead of the first move), ``joint_limits``, ``rehearsal``, and for simulated robots ``physical`` and
  ``reached`` (:class:`RobotDriverBase`);
- :class:`CameraDriver`, built as ``factory(**options)``: requires ``open()``, ``close()``,
  ``start()``, ``frames() -> Iterator[Frame]`` (pulled as they arrive), ``stop()``; optional
  ``abort()`` (default: ``stop()``), ``pixel_size_mm``, ``camera_model``, ``frame_size``,
  ``serial`` (:class:`CameraDriverBase`). :class:`BackgroundCapture` gives ``start``/``frames``/``stop``/
  ``abort`` to a driver that can ``grab(count, timeout_s) -> [Frame]``; :func:`now_s` is the
  host clock of :attr:`Frame.host_time_s`;
- :class:`TrackerDriver`, built as ``factory(**options)``: requires ``open()``, ``close()``,
  ``start()``, ``stop()``, ``poses() -> PoseSeries`` ((N, 4, 4) marker poses, mm); optional
  ``tool`` (a :class:`ToolDefinition`), ``serial`` (:class:`TrackerDriverBase`);
- :class:`Segmenter`, built as ``factory()``: requires ``segment(image) -> Segmentation``
  (coarse needle and shoulder masks); optional ``image_need``, ``thread_safe``,
  ``segment_window`` (:class:`SegmenterBase`).

Every factory goes through one build path (:func:`rcmcal.plugin.build.build`): a factory that
raises or returns the wrong object is one line naming the kind, the name and the plugin (exit
code 2). Driver options are declared as :class:`DriverOption` (name, type, default, unit, help,
range): values arrive typed and checked. A robot driver re-checks each trajectory with
:func:`check_trajectory` before it moves. rcmcal's own robots find their URDFs with
:func:`shipped_urdf`; a plugin ships its URDF as package data. Bad input is an
:class:`RcmcalError` (or one of its subclasses here): one line for the user, exit code 2.

Units: SI in every descriptor and the robot driver (m, rad, s; joint values in rad or m), as
URDF and Pinocchio; mm in a tracker's poses and tool; driver options in the unit they declare.
Test a plugin with :mod:`rcmcal.testing` (``check_plugin`` checks every kind); ``rcmcal
new-plugin --kind KIND`` scaffolds one; docs/plugins.md walks through each hook.
"""

from __future__ import annotations

from rcmcal.contracts import (
    OPTIONAL,
    REQUIRED,
    CameraDeviceError,
    CameraDriver,
    CameraDriverBase,
    Frame,
    PoseSeries,
    RobotDriver,
    RobotDriverBase,
    Segmentation,
    SegmentationError,
    Segmenter,
    SegmenterBase,
    ToolDefinition,
    TrackerDriver,
    TrackerDriverBase,
    TrackingError,
)
from rcmcal.drivers.frames import BackgroundCapture, now_s
from rcmcal.drivers.options import DriverOption, DriverOptionError
from rcmcal.errors import ManeuverError, RcmcalError
from rcmcal.geometry.plane import PlaneSpec
from rcmcal.plugin.hookspecs import hookimpl
from rcmcal.plugin.specs import (
    CameraDriverSpec,
    RobotDriverSpec,
    SegmenterSpec,
    TrackerDriverSpec,
)
from rcmcal.robot.limits import JointLimits
from rcmcal.robot.model import shipped_urdf
from rcmcal.robot.rcm import check_trajectory
from rcmcal.robot.setup import RobotSetup
from rcmcal.robot.spec import ArmAccuracy, RobotSpec

__all__ = [
    "ArmAccuracy",
    "BackgroundCapture",
    "CameraDeviceError",
    "CameraDriver",
    "CameraDriverBase",
    "CameraDriverSpec",
    "DriverOption",
    "DriverOptionError",
    "Frame",
    "JointLimits",
    "ManeuverError",
    "OPTIONAL",
    "PlaneSpec",
    "PoseSeries",
    "REQUIRED",
    "RcmcalError",
    "RobotDriver",
    "RobotDriverBase",
    "RobotDriverSpec",
    "RobotSetup",
    "RobotSpec",
    "Segmentation",
    "SegmentationError",
    "Segmenter",
    "SegmenterBase",
    "SegmenterSpec",
    "ToolDefinition",
    "TrackerDriver",
    "TrackerDriverBase",
    "TrackerDriverSpec",
    "TrackingError",
    "check_trajectory",
    "hookimpl",
    "now_s",
    "shipped_urdf",
]
