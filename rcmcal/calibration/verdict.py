"""The calibration's verdict: each plane's verifying readings, their budget, the decision.

The loop's stop rule is the simple one (every plane's reading within the tolerance); the
verdict that a lab signs is decided afterwards on the verifying maneuvers of the software
model the loop returns, by the rule of :mod:`rcmcal.uncertainty.decision` (``guarded`` by
default: ISO 14253-1's guard band).

With ``N`` verifying repeats per plane (``--verify-repeats N``), the plane's reading is their
mean; the line fit's component is the readings' root mean square one over ``sqrt(N)``; the
robot's repeatability is the spread of the repeats beyond what the line fit explains,
``sqrt(max(s^2 - lf^2, 0))`` with ``s`` their sample standard deviation (per maneuver: the
calibrated robot pivots with it every time). The other components are systematic and stay as
one reading gives them. A source that gives no budget (the exact geometry of a study) counts
its bootstrap standard deviations when it has them, else nothing.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from rcmcal.uncertainty.budget import Budget, Component
from rcmcal.uncertainty.decision import Decision, decide_plane
from rcmcal.uncertainty.propagate import spread


@dataclass(frozen=True)
class PlaneVerification:
    """One plane's verifying readings and what they add up to (mm, degrees)."""

    plane: str
    readings: tuple[tuple[float, float], ...]  #: (position error mm, deviation deg) each
    budget: Budget
    weak: tuple[str, ...] = ()

    @property
    def position_error_mm(self) -> float:
        return sum(r[0] for r in self.readings) / len(self.readings)

    @property
    def deviation_deg(self) -> float:
        return sum(r[1] for r in self.readings) / len(self.readings)


def reading_budget(details: Mapping[str, Any]) -> Budget:
    """The budget a reading carries (``uncertainty``), else one of its bootstrap sigmas."""
    doc = details.get("uncertainty")
    if doc:
        return Budget.from_dict(doc)
    std_mm, std_deg = details.get("rcm_to_tip_std_mm"), details.get("deviation_std_deg")
    if std_mm is not None and std_deg is not None and math.isfinite(std_mm + std_deg):
        return Budget.of([Component("line_fit", float(std_mm), float(std_deg), "bootstrap")])
    return Budget.of([], ["the source gives no uncertainty (exact geometry)"])


def verify_plane(
    plane: str, readings: Sequence[tuple[float, float, Mapping[str, Any]]]
) -> PlaneVerification:
    """``readings``: (position error mm, deviation deg, details) of each verifying maneuver."""
    budgets = [reading_budget(d) for _, _, d in readings]
    n = len(readings)
    first = budgets[0]
    components: list[Component] = []
    line = [b for b in budgets if any(c.name == "line_fit" for c in b.components)]
    lf_mm = lf_deg = 0.0
    if line:
        fits = [next(c for c in b.components if c.name == "line_fit") for b in line]
        lf_mm = math.sqrt(sum(c.mm**2 for c in fits) / len(fits))
        lf_deg = math.sqrt(sum(c.deg**2 for c in fits) / len(fits))
        basis = fits[0].basis + (f", mean of {n} repeats" if n > 1 else "")
        components.append(Component("line_fit", lf_mm / math.sqrt(n), lf_deg / math.sqrt(n), basis))
    components += [c for c in first.components if c.name not in ("line_fit", "repeatability")]
    notes = list(first.notes)
    if n > 1:
        s_mm = spread([r[0] for r in readings])
        s_deg = spread([r[1] for r in readings])
        components.append(
            Component(
                "repeatability",
                math.sqrt(max(s_mm**2 - lf_mm**2, 0.0)),
                math.sqrt(max(s_deg**2 - lf_deg**2, 0.0)),
                f"spread of {n} repeats ({s_mm:.4f} mm, {s_deg:.4f} deg) beyond the line fit",
            )
        )
    else:
        notes.append("one verifying maneuver: the robot's repeatability is not counted")
    weak = tuple(
        dict.fromkeys(
            w for _, _, d in readings for w in (d.get("uncertainty") or {}).get("weak", ())
        )
    )
    return PlaneVerification(
        plane,
        tuple((float(e), float(d)) for e, d, _ in readings),
        Budget(tuple(components), first.k, tuple(notes)),
        weak,
    )


def decide_calibration(
    planes: Sequence[PlaneVerification], tolerance_mm: float, tolerance_deg: float, rule: str
) -> Decision:
    """The verdict of every plane's verification (see :mod:`rcmcal.uncertainty.decision`)."""
    return Decision(
        rule,
        tuple(
            decide_plane(
                p.plane,
                p.position_error_mm,
                p.deviation_deg,
                p.budget,
                tolerance_mm,
                tolerance_deg,
                rule,
                p.weak,
                len(p.readings),
            )
            for p in planes
        ),
    )


def mark_unconverged(urdf_text: str, reason: str) -> str:
    """``urdf_text`` with a comment after the XML declaration saying the loop did not converge."""
    safe = re.sub(r"-{2,}", "-", reason).rstrip("-")  # "--" may not appear in a comment
    comment = (
        "<!-- NOT CONVERGED: rcmcal calibrate stopped without converging (" + safe + "); "
        "kept by the keep-unconverged flag: not a calibration to use -->\n"
    )
    head, sep, rest = urdf_text.partition("?>\n")
    if sep and head.startswith("<?xml"):
        return head + sep + comment + rest
    return comment + urdf_text


def verifications(result: Any) -> list[PlaneVerification]:
    """Each plane's verification of a :class:`~rcmcal.calibration.loop.CalibrationResult`:
    the maneuvers measured with the model it returns (for a plane never measured with it, its
    ``final`` reading, without details)."""
    measured = result.verification()
    planes = []
    for plane, error in result.final.items():
        ms = measured.get(plane)
        readings = (
            [(m.error.position_error_mm, m.error.deviation_deg, m.evaluation) for m in ms]
            if ms
            else [(error.position_error_mm, error.deviation_deg, {})]
        )
        planes.append(verify_plane(plane, readings))
    return planes


def verdict_document(planes: Sequence[PlaneVerification], decision: Decision) -> dict[str, Any]:
    """The JSON keys: ``verdict``, ``decision_rule``, ``verdict_reason`` and per plane
    ``verification: {PLANE: {position_error_mm, deviation_deg, uncertainty, verdict, reasons,
    remedies, repeats: [...]}}``."""
    by_plane = decision.as_dict()
    return {
        "verdict": decision.verdict,
        "decision_rule": decision.rule,
        "verdict_reason": decision.reason(),
        "verification": {
            p.plane: {
                "position_error_mm": p.position_error_mm,
                "deviation_deg": p.deviation_deg,
                "uncertainty": p.budget.as_dict(),
                **by_plane[p.plane],
                "repeats": [{"position_error_mm": e, "deviation_deg": d} for e, d in p.readings],
            }
            for p in planes
        },
    }
