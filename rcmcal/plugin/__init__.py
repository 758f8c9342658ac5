"""rcmcal's plugin API: everything a plugin imports, from this one module.

A plugin is an ordinary Python package with functions named after rcmcal's hooks, decorated
with :data:`hookimpl`, and an entry point in the group ``rcmcal`` of its ``pyproject.toml``::

    [project.entry-points.rcmcal]
    myarm = "myarm_plugin"

Each hook takes no arguments and returns a list of descriptors (frozen dataclasses); names are
unique across every installed plugin::

    rcmcal_robots()          -> list[RobotSpec]         robots (ROBOT), planes as PlaneSpec
    rcmcal_segmenters()      -> list[SegmenterSpec]     --segmenter NAME
    rcmcal_robot_drivers()   -> list[RobotDriverSpec]   --robot-driver NAME
    rcmcal_camera_drivers()  -> list[CameraDriverSpec]  --camera-driver NAME, one per plane
    rcmcal_tracker_drivers() -> list[TrackerDriverSpec] --tracker-driver NAME

For example::

    from rcmcal.plugin import DriverOption, RobotDriverSpec, hookimpl

    @hookimpl
    def rcmcal_robot_drivers() -> list[RobotDriverSpec]:
        return [RobotDriverSpec(name="labarm", description="my lab's arm over TCP",
                                factory=LabArm,
                                options=(DriverOption("host", "str", "10.0.0.2"),))]

A factory returns what its protocol describes (methods required; annotated attributes
optional, looked up and done without when absent or ``None``):

- :class:`Segmenter`: ``segment(image) -> Segmentation`` (coarse needle and shoulder masks);
- :class:`RobotDriver`: ``execute(joint_names, times_s, q) -> q_reached``; optionally
  ``stop()``, ``close()``, ``joint_limits``, and for simulated robots ``physical`` and
  ``reached``; built as ``factory(setup=RobotSetup, **options)``;
- :class:`CameraDriver`: ``open()``, ``close()``, ``grab(count, timeout_s) -> [Frame]``,
  ``start()``, ``stop() -> [Frame]``; optionally ``abort()``, ``pixel_size_mm``,
  ``camera_model``; :class:`BackgroundCapture` gives ``start``/``stop``/``abort`` from
  ``grab(1)``, :func:`now_s` is the host clock of :attr:`Frame.host_time_s`;
- :class:`TrackerDriver`: ``open()``, ``close()``, ``start()``, ``stop()``,
  ``poses() -> PoseSeries`` (4x4 marker poses, mm); optionally ``tool``.

Driver options are declared as :class:`DriverOption` (name, type, default, unit, help, range):
values arrive typed and checked. A robot driver re-checks each trajectory with
:func:`check_trajectory` before it moves. rcmcal's own robots find their URDFs with
:func:`shipped_urdf`; a plugin ships its URDF as package data. Bad input is an
:class:`RcmcalError` (or one of its subclasses here): one line for the user, exit code 2.

Units: SI in every descriptor and protocol (m, rad, s; joint values in rad or m), as URDF and
Pinocchio; driver options in the unit they declare. Test a plugin with :mod:`rcmcal.testing`;
docs/plugins.md walks through each hook.
"""

from __future__ import annotations

from rcmcal.drivers.frames import BackgroundCapture, CameraDeviceError, CameraDriver, Frame, now_s
from rcmcal.drivers.options import DriverOption, DriverOptionError
from rcmcal.errors import ManeuverError, RcmcalError
from rcmcal.geometry.plane import PlaneSpec
from rcmcal.plugin.hookspecs import hookimpl
from rcmcal.plugin.robot_driver import RobotDriver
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
from rcmcal.robot.spec import RobotSpec
from rcmcal.tracking.driver import TrackerDriver
from rcmcal.tracking.poses import PoseSeries
from rcmcal.vision.segment import Segmentation, SegmentationError, Segmenter

__all__ = [
    "BackgroundCapture",
    "CameraDeviceError",
    "CameraDriver",
    "CameraDriverSpec",
    "DriverOption",
    "DriverOptionError",
    "Frame",
    "JointLimits",
    "ManeuverError",
    "PlaneSpec",
    "PoseSeries",
    "RcmcalError",
    "RobotDriver",
    "RobotDriverSpec",
    "RobotSetup",
    "RobotSpec",
    "Segmentation",
    "SegmentationError",
    "Segmenter",
    "SegmenterSpec",
    "TrackerDriver",
    "TrackerDriverSpec",
    "check_trajectory",
    "hookimpl",
    "now_s",
    "shipped_urdf",
]
