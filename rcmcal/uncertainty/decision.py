"""The guard-banded conformity decision of ISO 14253-1, and today's simple rule beside it.

For one quantity with reading ``e`` (its error against the target), expanded uncertainty
``U`` and tolerance ``T`` (``|e| <= T`` is wanted):

- **within** when ``|e| + U <= T``: within even at the edge of the uncertainty;
- **out** when ``|e| - U > T``: outside even at the edge;
- otherwise **undecided**: this measurement cannot tell.

A plane is out when either of its quantities (position mm, deviation deg) is out, undecided
when either is undecided, else within; several planes combine the same way. The ``simple``
rule (the loop's stop rule: ``|e| < T`` for both) ignores ``U``.

A measurement that is "within" but flagged weak (a camera file whose focal sigma exceeds 1 %)
is undecided: its own budget may be too optimistic to sign.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

from rcmcal.uncertainty.budget import Budget

WITHIN, OUT, UNDECIDED = "within", "out", "undecided"
#: The decision rules (``--decision``): the guard band, or the reading alone.
DECISION_RULES = ("guarded", "simple")
#: What shrinks each component, for the "what would decide it" line.
REMEDIES = {
    "line_fit": "more frames or a wider sweep",
    "segmentation": "a finer pixel size at the needle (a closer camera or more pixels)",
    "camera_intrinsics": "a better camera calibration (more board views, `rcmcal camera-calibrate`)",
    "needle_depth": "the other camera's depth (camera files sharing a rig frame) or the board "
    "in the needle's plane",
    "pixel_size": "a calibrated camera file instead of a hand-given pixel size",
    "repeatability": "more repeats (--verify-repeats N)",
    "tracker": "a better pivot calibration of the tool",
}


def decide(error: float, expanded: float, tolerance: float, rule: str = "guarded") -> str:
    """``within``, ``out`` or ``undecided`` for one quantity (any unit, the same for all)."""
    if rule == "simple":
        return WITHIN if abs(error) < tolerance else OUT
    if rule != "guarded":
        raise ValueError(f"unknown decision rule {rule!r} ({' or '.join(DECISION_RULES)})")
    if abs(error) + expanded <= tolerance:
        return WITHIN
    if abs(error) - expanded > tolerance:
        return OUT
    return UNDECIDED


def worst(verdicts: Iterable[str]) -> str:
    """out beats undecided beats within (no verdicts: within)."""
    seen = set(verdicts)
    return OUT if OUT in seen else UNDECIDED if UNDECIDED in seen else WITHIN


@dataclass(frozen=True)
class PlaneDecision:
    """One plane's verdict and, when undecided, why and what would decide it."""

    plane: str
    verdict: str
    reasons: tuple[str, ...] = ()
    remedies: tuple[str, ...] = ()


def decide_plane(
    plane: str,
    error_mm: float,
    error_deg: float,
    budget: Budget,
    tolerance_mm: float,
    tolerance_deg: float,
    rule: str = "guarded",
    weak: Sequence[str] = (),
    repeats: int = 1,
) -> PlaneDecision:
    """The verdict of one plane's reading (mm, degrees) with its budget; ``weak``: reasons the
    measurement is not to be signed however small its budget; ``repeats``: how many readings
    the budget's repeatability came from."""
    mm = decide(error_mm, budget.U_mm, tolerance_mm, rule)
    deg = decide(error_deg, budget.U_deg, tolerance_deg, rule)
    verdict = worst((mm, deg))
    reasons: list[str] = []
    if rule == "guarded":
        for name, v, e, big_u, t in (
            ("position", mm, error_mm, budget.U_mm, tolerance_mm),
            ("deviation", deg, error_deg, budget.U_deg, tolerance_deg),
        ):
            unit = "mm" if name == "position" else "deg"
            if v == UNDECIDED:
                reasons.append(
                    f"{name} {e:+.3f} +- {big_u:.3f} {unit} (k = {budget.k:g}) straddles the "
                    f"tolerance {t:g} {unit}"
                )
        if verdict == WITHIN and weak:
            verdict = UNDECIDED
            reasons.extend(weak)
    remedies: list[str] = []
    if verdict == UNDECIDED:
        dominant = budget.dominant()
        if weak:
            remedies.append(REMEDIES["camera_intrinsics"])
        if dominant is not None and dominant.name in REMEDIES:
            remedies.append(REMEDIES[dominant.name])
        if repeats < 2:
            remedies.append("repeats (--verify-repeats N)")
        remedies = list(dict.fromkeys(remedies))
    return PlaneDecision(plane, verdict, tuple(reasons), tuple(remedies))


@dataclass(frozen=True)
class Decision:
    """Every plane's decision and the overall verdict (the worst of them)."""

    rule: str
    planes: tuple[PlaneDecision, ...] = field(default_factory=tuple)

    @property
    def verdict(self) -> str:
        return worst(p.verdict for p in self.planes)

    def reason(self) -> str:
        """One line: why undecided and what would decide it (empty unless undecided)."""
        undecided = [p for p in self.planes if p.verdict == UNDECIDED]
        if not undecided:
            return ""
        why = "; ".join(f"plane {p.plane}: {', '.join(p.reasons)}" for p in undecided)
        what = list(dict.fromkeys(r for p in undecided for r in p.remedies))
        return f"undecided: this measurement cannot tell ({why}); what would decide it: " + (
            ", or ".join(what) or "a more certain measurement"
        )

    def as_dict(self) -> dict:
        return {
            p.plane: {
                "verdict": p.verdict,
                "reasons": list(p.reasons),
                "remedies": list(p.remedies),
            }
            for p in self.planes
        }
