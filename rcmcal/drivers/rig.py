"""The rig file: which robot driver, which camera per plane, their options, the loop's settings.

``rcmcal calibrate ROBOT --rig rig.yaml`` says in one file what the flags say one by one::

    robot:
      driver: pybullet              # a registered robot driver (`rcmcal plugins`)
      options: {seed: 3}
      joint_limits: joint_limits.yaml   # optional: MoveIt-style acceleration limits
    cameras:                        # one per working plane, by plane name
      xz: {driver: basler, options: {serial: "40012345", pfs: xz.pfs}, camera_file: xz.yaml}
      xy: {driver: basler, options: {serial: "40012346"}, camera_file: xy.yaml}
    tracker:                        # optional: an optical tracker measures instead of the cameras
      driver: ndi
      options: {rom: needle.rom, serial_port: /dev/ttyUSB0}
      tool: tool.yaml               # the needle in the marker frame (rcmcal pivot -o)
    tolerance: {position_mm: 0.5, deviation_deg: 1.0}
    method: gauss-newton
    max_iterations: 6
    segmenter: opencv

Relative paths (``camera_file``, ``robot.joint_limits``, ``tracker.tool``, and options named ``pfs``, ``urdf``
or ``source`` that name an existing file beside the rig) are taken relative to the rig file.
Everything is validated on load (the joint limits file too, :mod:`rcmcal.robot.limits`); an
error names the file and the key.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rcmcal.documents import At, Field, Schema, mapping, quote, read_yaml_file
from rcmcal.errors import RcmcalError

#: Options whose value is a path, resolved relative to the rig file.
PATH_OPTIONS = ("pfs", "urdf", "source", "rom")
#: Largest rig file read, bytes (a rig is a few hundred).
RIG_FILE_BYTES = 1 << 20
#: Options that identify a device, named in the banner (the first one given).
IDENTITY_OPTIONS = ("serial", "topic", "source", "device", "url")

_DRIVER = Field("driver", "text", nonempty=True, hint="(a driver name, see `rcmcal plugins`)")
_OPTIONS = Field("options", "mapping", default={}, null_is_absent=True)


def _file(key: str) -> Field:
    """A path beside the rig (None: not given)."""
    return Field(key, "text", default=None, null_is_absent=True)


#: The rig file's keys, one schema per mapping (units: mm, degrees).
TOP = Schema(
    (
        Field("robot", default=None),
        Field("cameras", "mapping", default={}, means="(plane: camera)"),
        Field("tracker", default=None),
        Field("tolerance", "mapping", default={}),
        Field("method", "text", default=None, null_is_absent=True),
        Field("max_iterations", "integer", low=1, high=1000, default=None, null_is_absent=True),
        Field("segmenter", "text", default=None, null_is_absent=True),
    ),
    what="the rig",
)
ROBOT = Schema((_DRIVER, _OPTIONS, _file("joint_limits")))
CAMERA = Schema((_DRIVER, _OPTIONS, _file("camera_file")))
TRACKER = Schema((_DRIVER, _OPTIONS, _file("tool")))
#: Plausible tolerances (beyond them, a typo).
TOLERANCE = Schema(
    tuple(
        Field(key, "number", unit, low=1e-6, high=high, default=None, null_is_absent=True)
        for key, high, unit in (("position_mm", 1e3, "mm"), ("deviation_deg", 180.0, "deg"))
    )
)
TOP_KEYS, ROBOT_KEYS, CAMERA_KEYS = TOP.keys, ROBOT.keys, CAMERA.keys
TRACKER_KEYS, TOLERANCE_KEYS = TRACKER.keys, TOLERANCE.keys


class RigError(RcmcalError):
    """A rig file that cannot be used."""


@dataclass(frozen=True)
class DriverChoice:
    """A driver by name and its raw options (typed later against the driver's declaration)."""

    driver: str
    options: Mapping[str, Any] = field(default_factory=dict)

    @property
    def label(self) -> str:
        """The driver's name and what identifies its device (``basler (serial 40012345)``)."""
        for key in IDENTITY_OPTIONS:
            if self.options.get(key) not in (None, ""):
                return f"{self.driver} ({key} {self.options[key]})"
        return self.driver


@dataclass(frozen=True)
class RobotChoice(DriverChoice):
    """The robot driver, its options, and a joint limits file (None: the URDF's limits only)."""

    joint_limits: str | None = None


@dataclass(frozen=True)
class CameraChoice(DriverChoice):
    """A plane's camera: driver, options, and the camera file (None: the pixel-size fallback)."""

    camera_file: str | None = None


@dataclass(frozen=True)
class TrackerChoice(DriverChoice):
    """The optical tracker: driver, options, and the tool file (None: the tracker's own tool,
    a simulation's)."""

    tool_file: str | None = None


@dataclass(frozen=True)
class Rig:
    """A validated rig file. ``None`` fields were not given (the command's defaults apply)."""

    source: str
    robot: RobotChoice | None = None
    cameras: Mapping[str, CameraChoice] = field(default_factory=dict)
    tracker: TrackerChoice | None = None
    tolerance_mm: float | None = None
    tolerance_deg: float | None = None
    method: str | None = None
    max_iterations: int | None = None
    segmenter: str | None = None


def load_rig(path: str | os.PathLike) -> Rig:
    """Read and validate a rig file (YAML)."""
    source = str(path)
    document = read_yaml_file(path, "rig file", RigError, limit=RIG_FILE_BYTES)
    return parse_rig(document, source, Path(path).resolve().parent)


def parse_rig(document: Any, source: str, base: Path) -> Rig:
    """A :class:`Rig` from a parsed YAML document; relative paths are taken from ``base``."""
    at = At(source, RigError)
    top = TOP.read(document, at)
    robot = _robot(top["robot"], at, base) if "robot" in document else None
    cameras = {
        plane: _camera(entry, at.child(f"cameras.{plane}"), base)
        for plane, entry in top["cameras"].items()
    }
    tolerance = TOLERANCE.read(top["tolerance"], at.child("tolerance"))
    tracker = _tracker(top["tracker"], at, base) if "tracker" in document else None
    return Rig(
        source=source,
        robot=robot,
        cameras=cameras,
        tracker=tracker,
        tolerance_mm=tolerance["position_mm"],
        tolerance_deg=tolerance["deviation_deg"],
        method=top["method"],
        max_iterations=top["max_iterations"],
        segmenter=top["segmenter"],
    )


def _robot(entry: Any, at: At, base: Path) -> RobotChoice:
    at = at.child("robot")
    values = ROBOT.read(entry, at)
    limits = _beside(values["joint_limits"], at, "joint_limits", base)
    if limits is not None:
        from rcmcal.robot.limits import JointLimitsError, load_joint_limits

        try:
            load_joint_limits(limits)
        except JointLimitsError as exc:
            at.fail(f"robot.joint_limits: {exc}")
    return RobotChoice(values["driver"], _options(values["options"], at, base), limits)


def _camera(entry: Any, at: At, base: Path) -> CameraChoice:
    values = CAMERA.read(entry, at)
    camera_file = _beside(values["camera_file"], at, "camera_file", base)
    return CameraChoice(values["driver"], _options(values["options"], at, base), camera_file)


def _tracker(entry: Any, at: At, base: Path) -> TrackerChoice:
    at = at.child("tracker")
    values = TRACKER.read(entry, at)
    tool = _beside(values["tool"], at, "tool", base)
    return TrackerChoice(values["driver"], _options(values["options"], at, base), tool)


def _beside(path: str | None, at: At, key: str, base: Path) -> str | None:
    """``path`` taken from the rig's folder, which must exist (None: not given)."""
    if path is None:
        return None
    found = str(_relative(path, base))
    if not Path(found).is_file():
        at.fail(f"{at.name(key)}: {found} not found")
    return found


def _options(given: Mapping[str, Any], at: At, base: Path) -> dict[str, Any]:
    options = dict(mapping(given, at, at.name("options")))
    for name, value in options.items():
        if isinstance(value, Mapping | list) or value is None:
            at.fail(f"{at.name('options')}.{name}: expected a single value, got {quote(value)}")
        if name in PATH_OPTIONS and isinstance(value, str) and (base / value).exists():
            options[name] = str(_relative(value, base))
    return options


def _relative(path: str, base: Path) -> Path:
    candidate = Path(os.path.expanduser(path))
    return candidate if candidate.is_absolute() else base / candidate
