"""The frames and the sweep amplitude that reach a wanted uncertainty, or why none can.

``rcmcal protocol --target-uncertainty-mm U``, for each plane. The predicted budget of a
maneuver (:mod:`rcmcal.uncertainty.predict`) falls with the frames ``K`` as ``1 / sqrt(K)`` and
with the amplitude ``Theta`` as ``1 / Theta``, down to the part that neither changes (the
segmentation bias common to all frames, a tracked tool's tip sigma). The order of preference:

1. the protocol's amplitude (the one its sensitivities were computed at) with the fewest
   repetitions of its pivot (each adds one cycle's frames at the same joint speeds) that reach
   ``U``, at most :data:`MAX_REPETITIONS`;
2. else the narrowest wider sweep, in steps of :data:`AMPLITUDE_STEP_DEG`, that reaches ``U``
   with at most that many repetitions (and, there, the fewest), provided the maneuver the robot
   would run at that amplitude passes the limits (``problem``: the joint limits along the
   maneuver, the joint velocities at the protocol's duration per pivot, the sample steps);
3. else no maneuver does, and the reason says which: the frame-independent part alone exceeds
   ``U`` (no frame count or amplitude helps), or the limits stop the sweep at ``X`` deg (the
   widest amplitude that passes, found by bisection to :data:`RESOLUTION_DEG`, and the
   ``u`` it reaches there), or the protocol's own bound on the amplitude.

Pure: the predictor and the limit check are callables (numpy only, the floor of the design).
Units: mm and degrees.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from rcmcal.uncertainty.budget import Budget

#: The most repetitions of the pivot a chosen maneuver holds (the protocol file's bound).
MAX_REPETITIONS = 20
#: Steps of a wider sweep, degrees.
AMPLITUDE_STEP_DEG = 0.5
#: The widest amplitude the limits allow is found to this, degrees.
RESOLUTION_DEG = 0.1
#: Frames standing for "as many as wanted": what is left is the frame-independent part.
_UNLIMITED_FRAMES = 10**12

#: The stated order of preference (in the JSON, so a reader sees the rule applied).
ORDER = (
    "the protocol's amplitude with the fewest repetitions; else the narrowest wider sweep "
    f"(steps of {AMPLITUDE_STEP_DEG:g} deg) within the joint and velocity limits, with the "
    f"fewest repetitions there; at most {MAX_REPETITIONS} repetitions"
)

#: ``predict(frames, amplitude_deg)``: the predicted budget of that maneuver.
Predictor = Callable[[int, float], Budget]
#: ``problem(amplitude_deg)``: why the maneuver at that amplitude cannot run, None when it can.
LimitCheck = Callable[[float], "str | None"]


@dataclass(frozen=True)
class Sweep:
    """One maneuver: its amplitude (deg), repetitions, frames, and predicted budget."""

    amplitude_deg: float
    repetitions: int
    frames: int
    budget: Budget

    def as_dict(self) -> dict[str, Any]:
        return {
            "amplitude_deg": self.amplitude_deg,
            "repetitions": self.repetitions,
            "frames": self.frames,
            "u_mm": self.budget.u_mm,
            "U_mm": self.budget.U_mm,
            "u_deg": self.budget.u_deg,
            "U_deg": self.budget.U_deg,
        }


@dataclass(frozen=True)
class TargetChoice:
    """The answer for one plane: the chosen ``sweep`` (None: unreachable, see ``reason``),
    ``widest_deg`` (the widest amplitude found to pass the limits, when they were searched),
    ``limit``: what stopped the sweep there ("" when nothing did)."""

    target_u_mm: float
    sweep: Sweep | None
    reason: str = ""
    widest_deg: float | None = None
    limit: str = ""
    best: Sweep | None = None  #: unreachable: the best the limits allow

    @property
    def reachable(self) -> bool:
        return self.sweep is not None

    def as_dict(self) -> dict[str, Any]:
        doc: dict[str, Any] = {"reachable": self.reachable}
        doc.update(self.sweep.as_dict() if self.sweep else _empty())
        doc["reason"] = self.reason
        doc["widest_amplitude_deg"] = self.widest_deg
        doc["limit"] = self.limit
        doc["best"] = self.best.as_dict() if self.best else None
        return doc


def _empty() -> dict[str, Any]:
    keys = ("amplitude_deg", "repetitions", "frames", "u_mm", "U_mm", "u_deg", "U_deg")
    return dict.fromkeys(keys)


def choose_sweep(
    target_u_mm: float,
    predict: Predictor,
    frames_of: Callable[[int], int],
    amplitude_deg: float,
    problem: LimitCheck,
    max_amplitude_deg: float,
    max_repetitions: int = MAX_REPETITIONS,
) -> TargetChoice:
    """The maneuver that reaches ``target_u_mm`` by the module's order of preference.

    Args:
        target_u_mm: the wanted standard uncertainty of the RCM distance, mm (> 0).
        predict: the predicted budget of ``(frames, amplitude_deg)``.
        frames_of: the frames of a maneuver of that many repetitions.
        amplitude_deg: the protocol's amplitude.
        problem: the limit check of a maneuver's amplitude (None: it can run).
        max_amplitude_deg: the protocol's bound on the amplitude.
        max_repetitions: the most repetitions allowed.
    """
    if not (math.isfinite(target_u_mm) and target_u_mm > 0):
        raise ValueError(
            f"the target uncertainty must be a positive number of mm, got {target_u_mm}"
        )
    floor = predict(_UNLIMITED_FRAMES, amplitude_deg)
    if floor.u_mm >= target_u_mm:
        part = max(floor.components, key=lambda c: c.mm, default=None)
        name = part.name if part else "the rest"
        return TargetChoice(
            target_u_mm,
            None,
            f"the {name} component alone ({floor.u_mm:.4g} mm) exceeds it: no frame count or sweep "
            "reaches it" + (" (a finer pixel size is needed)" if name == "segmentation" else ""),
        )

    def sweep(amplitude: float, repetitions: int) -> Sweep:
        frames = frames_of(repetitions)
        return Sweep(amplitude, repetitions, frames, predict(frames, amplitude))

    def fewest(amplitude: float) -> Sweep | None:
        for r in range(1, max_repetitions + 1):
            candidate = sweep(amplitude, r)
            if candidate.budget.u_mm <= target_u_mm:
                return candidate
        return None

    own = problem(amplitude_deg)
    if own is not None:
        return TargetChoice(
            target_u_mm, None, f"the protocol's own maneuver fails the limits: {own}", limit=own
        )
    chosen = fewest(amplitude_deg)
    if chosen is not None:
        return TargetChoice(target_u_mm, chosen)
    needed = _amplitude_needed(target_u_mm, sweep(amplitude_deg, max_repetitions), floor)
    if needed > max_amplitude_deg + 1e-9:
        widest, why = _widest(amplitude_deg, max_amplitude_deg, problem)
        best = sweep(widest, max_repetitions)
        stop = why or f"the protocol allows at most {max_amplitude_deg:g} deg"
        return TargetChoice(
            target_u_mm,
            None,
            f"it needs a sweep of +-{needed:.1f} deg; {_stopped(widest, stop, best)}",
            widest,
            stop,
            best,
        )
    amplitude, trouble = needed, None
    while amplitude <= max_amplitude_deg + 1e-9:
        trouble = problem(amplitude)
        if trouble is not None:
            break
        found = fewest(amplitude)
        if found is not None:
            return TargetChoice(target_u_mm, found)
        amplitude += AMPLITUDE_STEP_DEG  # rounding only: the line fit falls as 1 / Theta
    widest, why = _widest(amplitude_deg, min(amplitude, max_amplitude_deg), problem)
    best = sweep(widest, max_repetitions)
    stop = why or trouble or f"the protocol allows at most {max_amplitude_deg:g} deg"
    return TargetChoice(
        target_u_mm,
        None,
        f"it needs a sweep of +-{needed:g} deg; {_stopped(widest, stop, best)}",
        widest,
        stop,
        best,
    )


def _stopped(widest: float, why: str, best: Sweep) -> str:
    return (
        f"the limits stop the sweep at +-{widest:.1f} deg ({why}), where "
        f"{best.repetitions} repetitions ({best.frames} frames) reach u = {best.budget.u_mm:.4g} mm"
    )


def _amplitude_needed(target_u_mm: float, at_most: Sweep, floor: Budget) -> float:
    """The amplitude (on the :data:`AMPLITUDE_STEP_DEG` grid, above the protocol's) at which
    ``at_most``'s frames reach the target: the line fit falls as ``1 / Theta``."""
    line = math.sqrt(max(at_most.budget.u_mm**2 - floor.u_mm**2, 0.0))
    room = math.sqrt(target_u_mm**2 - floor.u_mm**2)
    exact = at_most.amplitude_deg * line / room
    steps = math.ceil((exact - at_most.amplitude_deg) / AMPLITUDE_STEP_DEG - 1e-9)
    return at_most.amplitude_deg + max(steps, 1) * AMPLITUDE_STEP_DEG


def _widest(low: float, high: float, problem: LimitCheck) -> tuple[float, str]:
    """The widest amplitude in ``[low, high]`` that passes (``low`` does), to
    :data:`RESOLUTION_DEG`, and the problem just beyond it ("" when ``high`` passes)."""
    why = problem(high)
    if why is None:
        return high, ""
    while high - low > RESOLUTION_DEG:
        middle = 0.5 * (low + high)
        trouble = problem(middle)
        if trouble is None:
            low = middle
        else:
            high, why = middle, trouble
    return math.floor(low / RESOLUTION_DEG + 1e-9) * RESOLUTION_DEG, why
