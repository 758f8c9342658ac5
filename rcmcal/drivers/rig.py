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

import difflib
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rcmcal.errors import RcmcalError
from rcmcal.io import out_of_range, quote, read_yaml_file

TOP_KEYS = ("robot", "cameras", "tracker", "tolerance", "method", "max_iterations", "segmenter")
ROBOT_KEYS = ("driver", "options", "joint_limits")
CAMERA_KEYS = ("driver", "options", "camera_file")
TRACKER_KEYS = ("driver", "options", "tool")
TOLERANCE_KEYS = ("position_mm", "deviation_deg")
#: Options whose value is a path, resolved relative to the rig file.
PATH_OPTIONS = ("pfs", "urdf", "source", "rom")
#: Largest rig file read, bytes (a rig is a few hundred).
RIG_FILE_BYTES = 1 << 20
#: Plausible tolerances: (low, high, unit) by key (beyond them, a typo).
TOLERANCE_RANGES = {"position_mm": (1e-6, 1e3, "mm"), "deviation_deg": (1e-6, 180.0, "deg")}
#: Options that identify a device, named in the banner (the first one given).
IDENTITY_OPTIONS = ("serial", "topic", "source", "device", "url")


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
    mapping = _mapping(document, source, "the rig")
    _known_keys(mapping, TOP_KEYS, source, "")
    robot = _robot(mapping["robot"], source, base) if "robot" in mapping else None
    cameras = {}
    for plane, entry in _mapping(mapping.get("cameras", {}), source, "cameras").items():
        if not isinstance(plane, str) or not plane:
            raise RigError(f"{source}: cameras: plane names must be text, got {quote(plane)}")
        cameras[plane] = _camera(entry, source, f"cameras.{plane}", base)
    tolerance = _mapping(mapping.get("tolerance", {}), source, "tolerance")
    _known_keys(tolerance, TOLERANCE_KEYS, source, "tolerance.")
    tracker = _tracker(mapping["tracker"], source, base) if "tracker" in mapping else None
    return Rig(
        source=source,
        robot=robot,
        cameras=cameras,
        tracker=tracker,
        tolerance_mm=_tolerance(tolerance, "position_mm", source),
        tolerance_deg=_tolerance(tolerance, "deviation_deg", source),
        method=_text(mapping.get("method"), source, "method"),
        max_iterations=_count(mapping.get("max_iterations"), source, "max_iterations"),
        segmenter=_text(mapping.get("segmenter"), source, "segmenter"),
    )


def _robot(entry: Any, source: str, base: Path) -> RobotChoice:
    mapping = _mapping(entry, source, "robot")
    _known_keys(mapping, ROBOT_KEYS, source, "robot.")
    limits = _text(mapping.get("joint_limits"), source, "robot.joint_limits")
    if limits is not None:
        from rcmcal.robot.limits import JointLimitsError, load_joint_limits

        limits = str(_relative(limits, base))
        if not Path(limits).is_file():
            raise RigError(f"{source}: robot.joint_limits: {limits} not found")
        try:
            load_joint_limits(limits)
        except JointLimitsError as exc:
            raise RigError(f"{source}: robot.joint_limits: {exc}") from None
    return RobotChoice(
        _name(mapping, source, "robot"), _options(mapping, source, "robot", base), limits
    )


def _camera(entry: Any, source: str, key: str, base: Path) -> CameraChoice:
    mapping = _mapping(entry, source, key)
    _known_keys(mapping, CAMERA_KEYS, source, f"{key}.")
    camera_file = _text(mapping.get("camera_file"), source, f"{key}.camera_file")
    if camera_file is not None:
        camera_file = str(_relative(camera_file, base))
        if not Path(camera_file).is_file():
            raise RigError(f"{source}: {key}.camera_file: {camera_file} not found")
    return CameraChoice(
        _name(mapping, source, key), _options(mapping, source, key, base), camera_file
    )


def _tracker(entry: Any, source: str, base: Path) -> TrackerChoice:
    mapping = _mapping(entry, source, "tracker")
    _known_keys(mapping, TRACKER_KEYS, source, "tracker.")
    tool = _text(mapping.get("tool"), source, "tracker.tool")
    if tool is not None:
        tool = str(_relative(tool, base))
        if not Path(tool).is_file():
            raise RigError(f"{source}: tracker.tool: {tool} not found")
    return TrackerChoice(
        _name(mapping, source, "tracker"), _options(mapping, source, "tracker", base), tool
    )


def _name(mapping: Mapping, source: str, key: str) -> str:
    if "driver" not in mapping:
        raise RigError(f"{source}: {key}.driver is missing (a driver name, see `rcmcal plugins`)")
    name = _text(mapping["driver"], source, f"{key}.driver")
    if not name:
        raise RigError(f"{source}: {key}.driver must not be empty")
    return name


def _options(mapping: Mapping, source: str, key: str, base: Path) -> dict[str, Any]:
    options = dict(_mapping(mapping.get("options", {}) or {}, source, f"{key}.options"))
    for name, value in options.items():
        if not isinstance(name, str):
            raise RigError(f"{source}: {key}.options: option names must be text, got {quote(name)}")
        if isinstance(value, Mapping | list) or value is None:
            raise RigError(
                f"{source}: {key}.options.{name}: expected a single value, got {quote(value)}"
            )
        if name in PATH_OPTIONS and isinstance(value, str) and (base / value).exists():
            options[name] = str(_relative(value, base))
    return options


def _relative(path: str, base: Path) -> Path:
    candidate = Path(os.path.expanduser(path))
    return candidate if candidate.is_absolute() else base / candidate


def _mapping(value: Any, source: str, key: str) -> Mapping:
    if not isinstance(value, Mapping):
        raise RigError(f"{source}: {key} must be a mapping, got {type(value).__name__}")
    return value


def _known_keys(mapping: Mapping, known: tuple[str, ...], source: str, prefix: str) -> None:
    for key in mapping:
        if key not in known:
            close = difflib.get_close_matches(str(key), known, n=1)
            hint = f"; did you mean {prefix}{close[0]}?" if close else ""
            raise RigError(f"{source}: unknown key {prefix}{key} (known: {', '.join(known)}){hint}")


def _text(value: Any, source: str, key: str) -> str | None:
    if value is None:
        return None
    if not isinstance(value, str):
        raise RigError(f"{source}: {key} must be text, got {quote(value)}")
    return value


def _tolerance(tolerance: Mapping, key: str, source: str) -> float | None:
    value = tolerance.get(key)
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise RigError(f"{source}: tolerance.{key} must be a number, got {quote(value)}")
    problem = out_of_range(value, *TOLERANCE_RANGES[key])
    if problem:
        raise RigError(f"{source}: tolerance.{key} must be a finite number > 0: {problem}")
    return float(value)


def _count(value: Any, source: str, key: str) -> int | None:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= 1000:
        raise RigError(f"{source}: {key} must be an integer from 1 to 1000, got {quote(value)}")
    return value
