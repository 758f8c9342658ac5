"""Every plugin contract, on the lowest floor: what a driver's or segmenter's factory returns.

Four kinds of object come from plugins (a robot is a descriptor, :class:`~rcmcal.plugin.RobotSpec`):

==================  =====================================================  ======================
kind                required members                                        base class (defaults)
==================  =====================================================  ======================
robot driver        ``execute(joint_names, times_s, q) -> q_reached``        :class:`RobotDriverBase`
camera driver       ``open close start frames stop``                        :class:`CameraDriverBase`
tracker driver      ``open close start stop poses``                         :class:`TrackerDriverBase`
segmenter           ``segment(image) -> Segmentation``                      :class:`SegmenterBase`
==================  =====================================================  ======================

Each protocol below holds the **required** members only, so ``isinstance`` and a type checker
agree with the docs. The **optional** members are declared once, in :data:`OPTIONAL`, each with
its default: an object built by rcmcal (:mod:`rcmcal.plugin.build`) that lacks one is given the
default (:func:`complete`), so no caller looks a member up with ``getattr``. Subclassing the
kind's base class gives every default at once. ``rcmcal.testing.check_plugin`` and
docs/plugins.md read the same two tables, :data:`REQUIRED` and :data:`OPTIONAL`.

The plain data the protocols exchange lives here too: :class:`Frame` (a camera's image),
:class:`PoseSeries` (a tracker's 4x4 marker poses, mm), :class:`Segmentation` (coarse masks),
:class:`ToolDefinition` (the needle in the marker frame, mm). Units: SI in the robot driver
(rad or m per joint, s); mm in the tracker's poses and tool; px in images.

This module imports only :mod:`rcmcal.errors`, numpy and the standard library: every floor may
import it. Types from higher floors (``RobotModel``, ``CameraModel``, ``JointLimits``) are
named in the docs and typed ``Any`` here.
"""

from __future__ import annotations

import bisect
import inspect
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np

from rcmcal.errors import PluginError, RcmcalError

# -- errors a driver or segmenter raises -------------------------------------------------------


class CameraDeviceError(RcmcalError):
    """A camera that is absent, unreachable, times out or delivers no image."""


class SegmentationError(RcmcalError):
    """A frame cannot be segmented at all (unsupported image type)."""


class TrackingError(RcmcalError):
    """Tracked poses that cannot be used: a malformed file, non-rigid or degenerate data."""


# -- the data the protocols exchange -----------------------------------------------------------


@dataclass(frozen=True)
class Frame:
    """One image from a camera.

    Attributes:
        image: ``(H, W)`` gray or ``(H, W, 3)`` BGR, uint8 or uint16.
        index: position in the capture (0, 1, ...).
        host_time_s: :func:`time.monotonic` when the frame reached rcmcal, s.
        camera_time_s: the camera's own timestamp in s, when the device gives one.
    """

    image: np.ndarray
    index: int
    host_time_s: float
    camera_time_s: float | None = None

    def metadata(self) -> dict:
        """The JSON row of ``frames.json``."""
        return {
            "index": self.index,
            "host_time_s": self.host_time_s,
            "camera_time_s": self.camera_time_s,
            "shape": list(self.image.shape),
            "dtype": str(self.image.dtype),
        }


class RowLabels(Sequence[str]):
    """Pose labels ``{prefix}{line}`` (or ``{prefix}{line} (frame {frame})``) held as arrays of
    line (and frame) numbers: a million poses' labels without a million strings."""

    def __init__(self, prefix: str, lines: np.ndarray, frames: np.ndarray | None = None) -> None:
        self.prefix, self.lines, self.frames = prefix, np.asarray(lines, np.int64), frames

    def __len__(self) -> int:
        return len(self.lines)

    def __getitem__(self, key):  # noqa: ANN001, ANN204 - an int gives a str, else RowLabels
        if isinstance(key, int | np.integer):
            text = f"{self.prefix}{self.lines[key]}"
            return text if self.frames is None else f"{text} (frame {self.frames[key]})"
        frames = None if self.frames is None else self.frames[key]
        return RowLabels(self.prefix, self.lines[key], frames)


class ChainedLabels(Sequence[str]):
    """The labels of several series, one after the other (no copy of any)."""

    def __init__(self, parts: Sequence[Sequence[str]]) -> None:
        self.parts = list(parts)
        self.starts = np.cumsum([0] + [len(p) for p in self.parts])

    def __len__(self) -> int:
        return int(self.starts[-1])

    def __getitem__(self, key):  # noqa: ANN001, ANN204 - an int gives a str, else a tuple
        if isinstance(key, int | np.integer):
            key = int(key) + len(self) if key < 0 else int(key)
            if not 0 <= key < len(self):
                raise IndexError(key)
            part = bisect.bisect_right(self.starts, key) - 1
            return self.parts[part][key - int(self.starts[part])]
        return tuple(self[int(i)] for i in np.arange(len(self))[key])

    def __iter__(self) -> Iterator[str]:
        for part in self.parts:
            yield from part


def labels_subset(labels: Sequence[str], index: np.ndarray) -> Sequence[str]:
    """The labels at ``index`` (integer indices), lazily where ``labels`` allows."""
    if isinstance(labels, RowLabels):
        return labels[index]
    return tuple(labels[int(i)] for i in index)


@dataclass(frozen=True)
class PoseSeries:
    """Tracked poses of one marker: ``matrices`` (N, 4, 4) marker-to-tracker (mm), ``times_s``
    (N,; NaN where the source gives none), a label per pose (file and line or frame, for
    messages), and how many frames were skipped (not tracked)."""

    matrices: np.ndarray
    times_s: np.ndarray
    labels: Sequence[str]
    skipped: int = 0

    def __len__(self) -> int:
        return len(self.matrices)

    @property
    def rotations(self) -> np.ndarray:
        """(N, 3, 3) rotation blocks."""
        return self.matrices[:, :3, :3]

    @property
    def translations(self) -> np.ndarray:
        """(N, 3) translations (mm)."""
        return self.matrices[:, :3, 3]

    def subset(self, keep: np.ndarray) -> PoseSeries:
        """The poses where ``keep`` (a boolean mask or indices) selects them."""
        index = np.arange(len(self))[keep]
        return PoseSeries(
            self.matrices[index],
            self.times_s[index],
            labels_subset(self.labels, index),
            self.skipped,
        )


@dataclass
class Segmentation:
    """Needle and shoulder masks of one frame; ``image = mask * scale + offset`` (px).

    Attributes:
        needle_mask: boolean mask of the needle shaft (without the hub).
        shoulder_mask: boolean mask of the plastic shoulder (hub).
        scale: image pixels per mask pixel.
        offset: image coordinate of the centre of mask pixel (0, 0), per axis.
        reason: set when the backend rejects the frame (``"blank frame"`` ...): why.
        info: backend-specific extras (e.g. ``needle_radius_px``), for diagnostics.
    """

    needle_mask: np.ndarray
    shoulder_mask: np.ndarray
    scale: float = 1.0
    offset: float = 0.0
    reason: str | None = None
    info: dict[str, Any] = field(default_factory=dict)

    def to_image(self, rows_cols: np.ndarray) -> np.ndarray:
        """Image pixel coordinates (u, v) of mask pixel indices (row, col), shape (N, 2)."""
        rc = np.asarray(rows_cols, float).reshape(-1, 2)
        return np.stack([rc[:, 1], rc[:, 0]], axis=1) * self.scale + self.offset

    @classmethod
    def rejected(cls, reason: str, shape: tuple[int, int] = (1, 1)) -> Segmentation:
        empty = np.zeros(shape, bool)
        return cls(empty, empty.copy(), reason=reason)


#: Largest tool coordinate or needle length accepted (mm): beyond it, metres for millimetres.
TOOL_MAX_MM = 10_000.0


@dataclass(frozen=True)
class ToolDefinition:
    """A tracked needle: its tip (mm) and unit axis (hub -> tip) in the marker frame, and its
    shoulder-to-tip length (mm). The tool file's keys: ``tool`` (the name),
    ``tip_in_marker_mm``, ``axis_in_marker`` (normalised), ``needle_length_mm``."""

    tip_mm: np.ndarray
    axis: np.ndarray
    needle_length_mm: float
    name: str = "tool"

    def __post_init__(self) -> None:
        axis = np.asarray(self.axis, dtype=float)
        norm = float(np.linalg.norm(axis))
        if axis.shape != (3,) or not np.isfinite(norm) or norm < 1e-9:
            raise TrackingError(f"tool {self.name}: the needle axis must be a non-zero 3-vector")
        object.__setattr__(self, "axis", axis / norm)
        object.__setattr__(self, "tip_mm", np.asarray(self.tip_mm, dtype=float).reshape(3))
        length = self.needle_length_mm
        if not (np.isfinite(length) and 0 < length < TOOL_MAX_MM):
            raise TrackingError(
                f"tool {self.name}: needle_length_mm must be within (0, {TOOL_MAX_MM:g}), "
                f"got {length}"
            )

    def lines(self, matrices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Tips (N, 3, mm) and unit directions (N, 3) in the tracker frame of marker poses."""
        rotations, translations = matrices[:, :3, :3], matrices[:, :3, 3]
        tips = np.einsum("nij,j->ni", rotations, self.tip_mm) + translations
        return tips, np.einsum("nij,j->ni", rotations, self.axis)

    def to_dict(self) -> dict[str, Any]:
        return {
            "tool": self.name,
            "tip_in_marker_mm": [float(v) for v in self.tip_mm],
            "axis_in_marker": [float(v) for v in self.axis],
            "needle_length_mm": float(self.needle_length_mm),
        }


# -- the protocols: required members only ------------------------------------------------------


@runtime_checkable
class RobotDriver(Protocol):
    """A robot that executes joint trajectories; built as ``factory(setup=RobotSetup,
    **options)`` (plus the spec's ``context``)."""

    def execute(
        self, joint_names: Sequence[str], times_s: np.ndarray, q: np.ndarray
    ) -> np.ndarray | None:
        """Move along the trajectory and return once the motion is done.

        Args:
            joint_names: the joints of ``q``'s columns (the robot's movable joints).
            times_s: shape ``(N,)``, increasing, s from the start of the motion.
            q: shape ``(N, len(joint_names))``, rad or m: ``q[k]`` is the pose at ``times_s[k]``.
                rcmcal has checked it against the joint limits and for jumps; refuse anyway
                (raise :class:`~rcmcal.errors.ManeuverError`) what the robot cannot do safely.

        Returns:
            The joint states reached, shape and units of ``q``, or ``None`` when the robot
            reports none.
        """
        ...


@runtime_checkable
class CameraDriver(Protocol):
    """The one camera contract, pulled by its consumer (see :mod:`rcmcal.drivers.frames`):
    ``open``/``close`` the device; ``start`` capturing; ``frames()`` yields what arrived since
    ``start``, in order, and ends once ``stop`` (or ``abort``) was called and the frames before
    were delivered, raising a device error after the frames before it; ``stop``: the motion is
    over."""

    def open(self) -> None: ...

    def close(self) -> None: ...

    def start(self) -> None: ...

    def frames(self) -> Iterator[Frame]: ...

    def stop(self) -> None: ...


@runtime_checkable
class TrackerDriver(Protocol):
    """An optical tracker: ``open``/``close`` the connection, ``start`` before the robot moves,
    ``stop`` after, ``poses()`` the marker's poses tracked between them (a :class:`PoseSeries`,
    (N, 4, 4), mm; frames not seen counted in ``skipped``)."""

    def open(self) -> None: ...

    def close(self) -> None: ...

    def start(self) -> None: ...

    def stop(self) -> None: ...

    def poses(self) -> PoseSeries: ...


@runtime_checkable
class Segmenter(Protocol):
    """A segmentation backend: finds the needle and its shoulder (hub) coarsely; rcmcal then
    measures the edges at full resolution in the image itself."""

    def segment(self, image: np.ndarray) -> Segmentation:
        """Segment one frame: (H, W) grey or (H, W, 3) BGR, uint8, uint16 or float."""
        ...


# -- the two tables: what each kind must have, and what it may have ----------------------------


@dataclass(frozen=True)
class OptionalMember:
    """An optional member: its name, the default an object without it gets, and what it is.
    ``like``: the default is the object's own member of that name (a camera's ``abort`` is
    its ``stop``)."""

    name: str
    default: Any
    doc: str
    like: str | None = None


#: The kinds of object a plugin's factory returns (robots are descriptors, not built objects).
KINDS = ("robot driver", "camera driver", "tracker driver", "segmenter")

#: The methods each kind must have (callable): the protocol's members.
REQUIRED: Mapping[str, tuple[str, ...]] = {
    "robot driver": ("execute",),
    "camera driver": ("open", "close", "start", "frames", "stop"),
    "tracker driver": ("open", "close", "start", "stop", "poses"),
    "segmenter": ("segment",),
}

SERIAL = OptionalMember("serial", None, "its device's serial number, for the provenance")
#: The members each kind may have, with their defaults (the docs and the checks read this).
OPTIONAL: Mapping[str, tuple[OptionalMember, ...]] = {
    "robot driver": (
        OptionalMember(
            "stop", None, "stop now (Ctrl-C, SIGTERM, an error); its errors are ignored"
        ),
        OptionalMember("close", None, "release the robot when the run ends, after an error too"),
        OptionalMember(
            "connect",
            None,
            "connect ahead of the first move (e.g. a rosbridge), so that a robot that is not "
            "there is one line before the banner",
        ),
        OptionalMember(
            "joint_limits",
            None,
            "limits the robot declares: a JointLimits or the inner mapping of a MoveIt "
            "joint_limits.yaml (rad/s, m/s, rad/s^2, m/s^2); the tightest of all sources applies",
        ),
        OptionalMember(
            "physical", None, "simulated robots: the hidden physical RobotModel it moves"
        ),
        OptionalMember("reached", None, "simulated robots: the joint states of the last motion"),
        OptionalMember(
            "rehearsal", None, "a dry run's mapping (driver, assembly_seed, perfect, ...)"
        ),
    ),
    "camera driver": (
        OptionalMember(
            "abort",
            None,
            "after an interrupt: end capturing at once (default: its stop())",
            like="stop",
        ),
        OptionalMember("pixel_size_mm", None, "mm per pixel at the needle's plane, if it knows"),
        OptionalMember("camera_model", None, "its own calibrated CameraModel (a simulated lens)"),
        OptionalMember("frame_size", None, "(width, height) px once opened, checked before moving"),
        SERIAL,
    ),
    "tracker driver": (
        OptionalMember(
            "tool", None, "the ToolDefinition it knows to be true (a simulated tracker)"
        ),
        SERIAL,
    ),
    "segmenter": (
        OptionalMember("image_need", "stored", 'the image it wants: "grey", "colour" or "stored"'),
        OptionalMember("thread_safe", False, "True: one instance may segment in several threads"),
        OptionalMember(
            "segment_window",
            None,
            "segment_window(image, box) -> Segmentation: a window around the last needle",
        ),
    ),
}

#: Values an ``image_need`` may take.
IMAGE_NEEDS = ("grey", "colour", "stored")


def missing_methods(obj: Any, kind: str) -> list[str]:
    """The required methods of ``kind`` that ``obj`` lacks (not callable or absent)."""
    return [name for name in REQUIRED[kind] if not callable(getattr(obj, name, None))]


def _has(obj: Any, name: str) -> bool:
    """Whether ``obj`` has ``name``, found without running it: a property that works only once
    the device is open (a camera's ``pixel_size_mm``) is there, and is not called here."""
    try:
        inspect.getattr_static(obj, name)
        return True
    except AttributeError:
        pass
    if inspect.getattr_static(type(obj), "__getattr__", None) is None:
        return False
    try:
        return hasattr(obj, name)  # a proxy that makes its members on demand
    except Exception:  # noqa: BLE001 - it is there, it just cannot be read yet
        return True


def complete(obj: Any, kind: str) -> Any:
    """``obj`` with every optional member of ``kind`` present: each one it lacks is set to its
    default (the one place that looks them up). Idempotent; returns ``obj`` itself.

    Raises:
        PluginError: ``obj`` lacks a member and refuses attributes (``__slots__``): subclass
            the kind's base class instead.
    """
    for member in OPTIONAL[kind]:
        if _has(obj, member.name):
            continue
        value = getattr(obj, member.like) if member.like else member.default
        try:
            setattr(obj, member.name, value)
        except (AttributeError, TypeError):
            base = BASES[kind].__name__
            raise PluginError(
                f"{kind} {type(obj).__name__} has no {member.name} and takes no attribute; "
                f"define it (default {member.default!r}) or subclass rcmcal.plugin.{base}"
            ) from None
    return obj


# -- base classes: every optional member with its default --------------------------------------


class RobotDriverBase:
    """Defaults of a robot driver's optional members (:data:`OPTIONAL`): none of them."""

    stop: Any = None
    close: Any = None
    connect: Any = None
    joint_limits: Any = None
    physical: Any = None
    reached: np.ndarray | None = None
    rehearsal: Mapping[str, Any] | None = None


class CameraDriverBase:
    """Defaults of a camera driver's optional members: ``abort`` is ``stop``, no scale."""

    pixel_size_mm: float | None = None
    camera_model: Any = None
    frame_size: tuple[int, int] | None = None
    serial: str | None = None

    def abort(self) -> None:
        """End capturing after an interrupt; by default as the subclass's ``stop()`` does."""
        self.stop()  # type: ignore[attr-defined]


class TrackerDriverBase:
    """Defaults of a tracker driver's optional members: no true tool."""

    tool: ToolDefinition | None = None
    serial: str | None = None


class SegmenterBase:
    """Defaults of a segmenter's optional members: the stored image, one thread, no window."""

    image_need: str = "stored"
    thread_safe: bool = False
    segment_window: Any = None


#: The base class of each kind.
BASES: Mapping[str, type] = {
    "robot driver": RobotDriverBase,
    "camera driver": CameraDriverBase,
    "tracker driver": TrackerDriverBase,
    "segmenter": SegmenterBase,
}
