"""``calibrate --log-frames all|every:N|none``: which frames the session log keeps, and what
``rcmcal evaluate`` says of a maneuver whose frames it thinned.

- ``all`` (the default): every frame each plane's camera delivered;
- ``every:N``: each maneuver's frames of index 0, N, 2N, ... (the index counts the frames the
  plane's camera delivered in that maneuver, from 0);
- ``none``: no frame; the observations, estimates, joint states and the rest are still logged.

Each maneuver's ``rcm_estimate`` states ``log_frames`` (the setting), ``frames_delivered`` and
``frames_logged``. A maneuver re-measured from a thinned log (:func:`thinned_warning`) is
measured from the frames kept, with a warning that it is not the loop's reading (that is the
estimate beside it, ``log_estimate``); one that kept no frame is refused (:func:`refuse_unlogged`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from rcmcal.ros.bags import BagError

#: Largest N of ``every:N`` (beyond it a maneuver keeps its first frame only).
MAX_EVERY = 1_000_000


@dataclass(frozen=True)
class LogFrames:
    """Keep each maneuver's frame ``index`` when ``index % every == 0``; ``every`` None: none."""

    every: int | None = 1

    def keeps(self, index: int) -> bool:
        """Whether the frame of ``index`` (0-based, within its maneuver) is logged."""
        return self.every is not None and index % self.every == 0

    def __str__(self) -> str:
        if self.every is None:
            return "none"
        return "all" if self.every == 1 else f"every:{self.every}"


ALL = LogFrames(1)


def parse_log_frames(text: str) -> LogFrames:
    """``all``, ``every:N`` (N a whole number from 1) or ``none``; else a one-line ValueError."""
    value = text.strip().lower()
    if value == "all":
        return ALL
    if value == "none":
        return LogFrames(None)
    kind, sep, count = value.partition(":")
    if kind == "every" and sep and count.isdigit() and 1 <= int(count) <= MAX_EVERY:
        return LogFrames(int(count))
    raise ValueError(f"{text!r} is not all, every:N (N from 1 to {MAX_EVERY}) or none")


def thinned_warning(number: int, estimate: dict[str, Any] | None) -> str | None:
    """The warning for maneuver ``number`` re-measured from a log that kept only some of its
    frames (None: it kept all, or the log does not say)."""
    if not estimate:
        return None
    delivered, logged = estimate.get("frames_delivered"), estimate.get("frames_logged")
    setting = estimate.get("log_frames", "all")
    if setting == "all" and (
        not isinstance(delivered, int) or not isinstance(logged, int) or logged >= delivered
    ):
        return None
    counts = f"{logged} of {delivered} frames" if isinstance(logged, int) else "some frames"
    return (
        f"maneuver {number}: the log kept {counts} (--log-frames {setting}): this estimate is "
        "measured from those, not the loop's own reading (log_estimate)"
    )


def note_frames(result: dict[str, Any], number: int, estimate: dict[str, Any] | None) -> None:
    """Mark ``result`` (a maneuver re-measured from the log) with ``frames_complete`` where the
    log states its counts, and with :func:`thinned_warning` when it kept only some frames."""
    if not estimate or not isinstance(estimate.get("frames_logged"), int):
        return
    warning = thinned_warning(number, estimate)
    result["frames_complete"] = warning is None
    if warning is not None:
        result.setdefault("warnings", []).append(warning)


def refuse_unlogged(number: int, topic: str, estimate: dict[str, Any] | None) -> None:
    """Raise a one-line :class:`BagError` when the log kept none of maneuver ``number``'s
    frames (``--log-frames none``), naming the loop's own reading instead."""
    if not estimate or estimate.get("frames_logged") != 0:
        return
    reading = ""
    if isinstance(estimate.get("rcm_to_tip_mm"), (int, float)):
        reading = (
            f"; the loop's own reading, in {topic.rsplit('/image', 1)[0]}/rcm_estimate: "
            f"{estimate['rcm_to_tip_mm']:.4f} mm, {estimate.get('deviation_deg', 0.0):.4f} deg"
        )
    raise BagError(
        f"maneuver {number} on {topic}: the log kept none of its "
        f"{estimate.get('frames_delivered', '?')} frames (--log-frames "
        f"{estimate.get('log_frames', 'none')}), so it cannot be measured again{reading}"
    )
