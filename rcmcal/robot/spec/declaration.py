"""The robot spec as a plugin or a YAML file declares it: :class:`RobotSpec` (SI units),
its error, the spec file's keys and defaults (see :mod:`rcmcal.robot.spec`)."""

from __future__ import annotations

import difflib
from collections.abc import Mapping
from dataclasses import dataclass, field

from rcmcal.documents import quote
from rcmcal.errors import RcmcalError
from rcmcal.geometry.plane import PlaneSpec

#: A software RCM needs at least this many movable joints (tip position and needle direction).
MIN_MOVABLE_JOINTS = 5
#: Largest robot spec read, bytes (a spec is a few hundred).
SPEC_FILE_BYTES = 1 << 20


#: Default arm accuracy class of a vendor arm: a joint's zero offset, degrees, and a link's
#: length, mm. A conservative assumption, not a vendor figure: industrial arms state a
#: repeatability of 0.02-0.05 mm (ISO 9283) but no absolute kinematic accuracy; an arm that is
#: not kinematically calibrated commonly deviates from its nominal model by a few hundredths of
#: a degree per joint and about 0.1 mm per link (the figure the issue 32 study used).
DEFAULT_JOINT_OFFSET_DEG = 0.05
DEFAULT_LINK_LENGTH_MM = 0.1
#: Largest class a spec may declare: beyond, a unit mistake (a radian for a degree).
MAX_JOINT_OFFSET_DEG = 10.0
MAX_LINK_LENGTH_MM = 50.0


@dataclass(frozen=True)
class ArmAccuracy:
    """The arm's accuracy class: how far its joints' zero offsets (degrees) and its links'
    lengths (the translations of its joint origins, mm) may differ from the URDF, as a
    half-width (the arm is within +- these of its model). The instrument's parameters are
    calibrated; these are not, so their effect must stay well within the tolerance."""

    joint_offset_deg: float = DEFAULT_JOINT_OFFSET_DEG
    link_length_mm: float = DEFAULT_LINK_LENGTH_MM

    @property
    def is_default(self) -> bool:
        return (self.joint_offset_deg, self.link_length_mm) == (
            DEFAULT_JOINT_OFFSET_DEG,
            DEFAULT_LINK_LENGTH_MM,
        )

    def describe(self) -> str:
        """``0.05 deg joint offsets, 0.1 mm link lengths``."""
        return (
            f"{self.joint_offset_deg:g} deg joint offsets, {self.link_length_mm:g} mm link lengths"
        )


@dataclass(frozen=True)
class RobotSpec:
    """A robot as a plugin registers it.

    Attributes:
        name: registered name, used as ``ROBOT`` on the command line.
        description: one line shown by ``rcmcal robots``.
        urdf: path of the URDF file (use :func:`rcmcal.robot.model.shipped_urdf` for package data).
        tip_frame: name of the frame at the needle tip.
        needle_axis: needle direction hub -> tip, in the tip frame (unit vector).
        home: joint positions of the home pose, by joint name (m or rad); missing joints are 0.
        aliases: paper-style names for parameters, ``{"d5": "d5.x"}``.
        instrument_parameters: parameter names (aliases allowed) that change when an
            instrument is assembled: the ones a calibration adjusts.
        planes: optional fixed working planes (exactly two); derived when empty.
        needle_length_m: shoulder-to-tip needle length.
        rcm_distance_m: RCM distance from the tip.
        arm_accuracy: the arm's accuracy class (:class:`ArmAccuracy`; default: a vendor
            arm's, :data:`DEFAULT_JOINT_OFFSET_DEG` and :data:`DEFAULT_LINK_LENGTH_MM`).
    """

    name: str
    description: str
    urdf: str
    tip_frame: str
    needle_axis: tuple[float, float, float] = (0.0, 0.0, 1.0)
    home: Mapping[str, float] = field(default_factory=dict)
    aliases: Mapping[str, str] = field(default_factory=dict)
    instrument_parameters: tuple[str, ...] = ()
    planes: tuple[PlaneSpec, ...] = ()
    needle_length_m: float = 0.035
    rcm_distance_m: float = 0.020
    arm_accuracy: ArmAccuracy = field(default_factory=ArmAccuracy)


FORMAT_VERSION = 1
REQUIRED_KEYS = ("name", "urdf", "tip_frame")
OPTIONAL_KEYS = (
    "format_version",
    "description",
    "needle_axis",
    "home",
    "aliases",
    "instrument_parameters",
    "planes",
    "needle_length_mm",
    "rcm_distance_mm",
    "arm_accuracy",
)
KNOWN_KEYS = REQUIRED_KEYS + OPTIONAL_KEYS
DEFAULT_NEEDLE_LENGTH_MM = 35.0
DEFAULT_RCM_DISTANCE_MM = 20.0
#: Longest needle (shoulder to tip) a spec may declare, m: longer is a unit mistake.
MAX_NEEDLE_LENGTH_M = 1.0


class RobotSpecError(RcmcalError):
    """A YAML robot spec is malformed or does not match its URDF."""


def suggest(word: str, choices: list[str] | tuple[str, ...]) -> str:
    """`` (did you mean 'CLOSE'?)`` for the choice closest to ``word``, or nothing."""
    close = difflib.get_close_matches(word, list(choices), n=1)
    return f" (did you mean {quote(close[0])}?)" if close else ""
