"""What marks a dry run's outputs as a rehearsal (``rcmcal calibrate --dry-run``).

A robot driver that rehearses (the ``pybullet`` dry run) says what it rehearses in its
``rehearsal`` attribute: ``{driver, assembly_seed, perfect, physical_urdf}``. The calibrated
URDF then carries a comment saying it is a rehearsal's, the report's title says so, the banner
names the rehearsed assembly, and the JSON document has it under ``rehearsal``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from rcmcal.contracts import complete


@dataclass(frozen=True)
class Rehearsal:
    """What a dry run rehearses (see the module docstring)."""

    driver: str
    assembly_seed: int | None
    perfect: bool
    physical_urdf: str | None

    @property
    def assembly(self) -> str:
        """The rehearsed physical robot, in words (with the flag that chose it)."""
        if self.physical_urdf:
            return f"the physical robot of {self.physical_urdf}"
        if self.perfect or self.assembly_seed is None:
            return "the nominal robot (--perfect: no assembly errors)"
        return f"a random instrument assembly (--assembly-seed {self.assembly_seed})"

    @property
    def _assembly_words(self) -> str:
        """:attr:`assembly` without flags (an XML comment may not hold ``--``)."""
        if self.physical_urdf or self.perfect or self.assembly_seed is None:
            return self.assembly.split(" (")[0]
        return f"a random instrument assembly of seed {self.assembly_seed}"

    def line(self) -> str:
        """The banner's line."""
        return (
            f"rehearsal ({self.driver} dry run, nothing moves): {self.assembly}; its outputs "
            "are marked as a rehearsal's"
        )

    def title(self, robot: str) -> str:
        """The report's title."""
        return f"REHEARSAL (dry run) of the RCM calibration of {robot}: {self.assembly}"

    def mark(self, urdf_text: str) -> str:
        """``urdf_text`` with a comment after the XML declaration saying it is a rehearsal's."""
        comment = (
            f"<!-- REHEARSAL: written by a dry run of rcmcal calibrate ({self.driver}) "
            f"of {self._assembly_words}; not a calibration of the real robot -->\n"
        )
        head, sep, rest = urdf_text.partition("?>\n")
        if sep and head.startswith("<?xml"):
            return head + sep + comment + rest
        return comment + urdf_text

    def document(self) -> dict[str, Any]:
        return {
            "driver": self.driver,
            "assembly_seed": self.assembly_seed,
            "perfect": self.perfect,
            "physical_urdf": self.physical_urdf,
        }


def rehearsal_of(robot_driver: Any) -> Rehearsal | None:
    """The rehearsal a robot driver runs, or None (a real robot, the ``sim`` robot)."""
    info = complete(robot_driver, "robot driver").rehearsal if robot_driver is not None else None
    if not isinstance(info, Mapping):
        return None
    return Rehearsal(
        str(info.get("driver", type(robot_driver).__name__)),
        info.get("assembly_seed"),
        bool(info.get("perfect", False)),
        info.get("physical_urdf"),
    )
