"""An uncertainty budget: named components in mm and degrees, combined as the GUM says.

Every component is one standard uncertainty (one sigma) of the RCM's distance from the tip
(mm) and of the radial deviation (degrees). The components are taken as independent, so the
combined standard uncertainty is their root sum of squares, ``u = sqrt(sum u_i^2)``, and the
expanded uncertainty ``U = k u`` with the coverage factor ``k = 2`` (about 95 % for a normal
distribution).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

#: The coverage factor ``k`` of the expanded uncertainty ``U = k u``.
COVERAGE_FACTOR = 2.0
#: Relative standard uncertainty of a pixel size typed by hand (0.5 %: a ruler or a board
#: read to a few pixels over a few hundred).
DEFAULT_PIXEL_SIZE_REL_STD = 0.005
#: Focal sigma (relative) above which a camera calibration is weak: not to be signed.
WEAK_FOCAL_REL_STD = 0.01


@dataclass(frozen=True)
class Component:
    """One standard uncertainty: ``mm`` of the RCM-to-tip distance, ``deg`` of the deviation;
    ``basis`` says in a few words how it was obtained."""

    name: str
    mm: float
    deg: float
    basis: str = ""

    def __post_init__(self) -> None:
        for label, value in (("mm", self.mm), ("deg", self.deg)):
            if not math.isfinite(value) or value < 0:
                raise ValueError(
                    f"component {self.name}: {label} must be finite and >= 0, got {value}"
                )

    def as_dict(self) -> dict[str, Any]:
        return {"mm": float(self.mm), "deg": float(self.deg), "basis": self.basis}


@dataclass(frozen=True)
class Budget:
    """Components (by name, in order) and the coverage factor; ``notes``: what was not counted
    and why (shown with the budget, never silently dropped)."""

    components: tuple[Component, ...]
    k: float = COVERAGE_FACTOR
    notes: tuple[str, ...] = field(default_factory=tuple)

    @classmethod
    def of(
        cls,
        components: Iterable[Component | None],
        notes: Iterable[str] = (),
        k: float = COVERAGE_FACTOR,
    ) -> Budget:
        """A budget of the components that are not None."""
        return cls(tuple(c for c in components if c is not None), k, tuple(notes))

    @property
    def u_mm(self) -> float:
        return math.sqrt(sum(c.mm**2 for c in self.components))

    @property
    def u_deg(self) -> float:
        return math.sqrt(sum(c.deg**2 for c in self.components))

    @property
    def U_mm(self) -> float:  # noqa: N802 - the GUM's symbol
        return self.k * self.u_mm

    @property
    def U_deg(self) -> float:  # noqa: N802 - the GUM's symbol
        return self.k * self.u_deg

    def with_component(self, component: Component) -> Budget:
        """This budget with ``component`` added (or replacing the one of the same name)."""
        kept = tuple(c for c in self.components if c.name != component.name)
        return Budget(kept + (component,), self.k, self.notes)

    def dominant(self) -> Component | None:
        """The largest component, in tolerance-free terms (its share of u_mm, else of u_deg)."""
        if not self.components:
            return None
        u_mm, u_deg = self.u_mm or 1.0, self.u_deg or 1.0
        return max(self.components, key=lambda c: max(c.mm / u_mm, c.deg / u_deg))

    def as_dict(self) -> dict[str, Any]:
        """``{components: {NAME: {mm, deg, basis}}, u_mm, U_mm, u_deg, U_deg, k, notes}``."""
        return {
            "components": {c.name: c.as_dict() for c in self.components},
            "u_mm": self.u_mm,
            "U_mm": self.U_mm,
            "u_deg": self.u_deg,
            "U_deg": self.U_deg,
            "k": self.k,
            "notes": list(self.notes),
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Budget:
        """The budget of :meth:`as_dict`'s document."""
        components = tuple(
            Component(name, float(c["mm"]), float(c["deg"]), str(c.get("basis", "")))
            for name, c in data["components"].items()
        )
        return cls(components, float(data.get("k", COVERAGE_FACTOR)), tuple(data.get("notes", ())))
