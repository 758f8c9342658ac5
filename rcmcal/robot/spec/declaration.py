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
