"""The maneuvers a bag holds on one image topic, each with its window (s from the first message).

Found, in this order of preference:

1. from rcmcal's own log topics (``calibrate --log``): each ``/rcmcal/PLANE/rcm_estimate``
   (``std_msgs/String``, JSON) names its ``image_topic`` and the window ``start_s``, ``end_s``
   of its frames, and holds the loop's own reading of it;
2. from pauses in the image stream: a gap between two frames longer than
   :data:`PAUSE_MIN_S` and :data:`PAUSE_FACTOR` times the median frame interval ends a maneuver;
3. from pauses in the joint states (every ``sensor_msgs/JointState`` topic), the same way:
   each run of joint states opens a maneuver that lasts until the next one opens.

A bag with none of these is one maneuver: all its frames.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from rcmcal.ros.bags import Bag

#: A pause between two messages ends a maneuver when longer than this (s) ...
PAUSE_MIN_S = 0.5
#: ... and than this many median message intervals.
PAUSE_FACTOR = 10.0
JOINT_STATE = "sensor_msgs/msg/JointState"
STRING = "std_msgs/msg/String"


@dataclass(frozen=True)
class ManeuverWindow:
    """One maneuver: its number (1-based, in time order), window ``[start_s, end_s)`` (s from
    the bag's first message), how it was found, and the log's own estimate (or None)."""

    number: int
    start_s: float
    end_s: float
    found_by: str
    estimate: dict[str, Any] | None = None

    def to_json(self) -> dict[str, Any]:
        return {
            "maneuver": self.number,
            "start_s": self.start_s,
            "end_s": self.end_s,
            "found_by": self.found_by,
        }

    def overlaps(self, start_s: float | None, end_s: float | None) -> bool:
        """Whether any of ``[start_s, end_s)`` (None: open) lies in this window."""
        lo = -np.inf if start_s is None else start_s
        hi = np.inf if end_s is None else end_s
        return lo < self.end_s and self.start_s < hi


#: At most this many maneuvers are listed in a message.
LISTED = 20


def describe(windows: list[ManeuverWindow]) -> str:
    """``1 [0.280, 2.831) s, 2 [7.322, 9.458) s`` for messages (the first :data:`LISTED`)."""
    text = ", ".join(f"{w.number} [{w.start_s:.3f}, {w.end_s:.3f}) s" for w in windows[:LISTED])
    return text + (f", ... ({len(windows)} in all)" if len(windows) > LISTED else "")


def find_maneuvers(bag: Bag, image_topic: str) -> list[ManeuverWindow]:
    """The maneuvers of ``image_topic`` (see the module docstring), in time order."""
    logged = _from_estimates(bag, image_topic)
    if logged:
        return logged
    start = bag.start_ns
    frames = bag.log_times_ns([image_topic])
    runs = _runs(frames)
    if len(runs) > 1:
        return [
            ManeuverWindow(i, (a - start) / 1e9, (b + 1 - start) / 1e9, "pauses in the images")
            for i, (a, b) in enumerate(runs, 1)
        ]
    joints = bag.log_times_ns([t for t, kind in bag.topics.items() if kind == JOINT_STATE])
    joint_runs = _runs(joints)
    if len(joint_runs) > 1 and frames:
        return _windows_from_joint_runs(joint_runs, frames, start)
    if not frames:
        return []
    return [
        ManeuverWindow(1, (frames[0] - start) / 1e9, (frames[-1] + 1 - start) / 1e9, "all frames")
    ]


def _from_estimates(bag: Bag, image_topic: str) -> list[ManeuverWindow]:
    """The windows rcmcal's session log states for ``image_topic``."""
    topics = [t for t, kind in bag.topics.items() if kind == STRING and t.endswith("/rcm_estimate")]
    found = []
    for message in bag.messages(topics):
        try:
            doc = json.loads(str(getattr(message.msg, "data", "")))
        except ValueError:
            continue
        if not isinstance(doc, dict) or doc.get("image_topic") != image_topic:
            continue
        start_s, end_s = doc.get("start_s"), doc.get("end_s")
        if _seconds(start_s) and _seconds(end_s) and start_s < end_s:
            found.append((float(start_s), float(end_s), doc))
    found.sort(key=lambda f: f[0])
    return [
        ManeuverWindow(i, a, b, "the log's rcm_estimate", doc)
        for i, (a, b, doc) in enumerate(found, 1)
    ]


def _seconds(value: Any) -> bool:
    """A finite number of seconds within a century (not a boolean)."""
    return (
        isinstance(value, (int, float))
        and not isinstance(value, bool)
        and math.isfinite(value)
        and abs(value) < 3.2e9
    )


def _runs(times_ns: list[int]) -> list[tuple[int, int]]:
    """(first, last) log time (ns) of each run of messages between pauses."""
    if not times_ns:
        return []
    t = np.asarray(times_ns, np.int64)
    gaps = np.diff(t)
    if gaps.size == 0:
        return [(int(t[0]), int(t[-1]))]
    limit = max(PAUSE_MIN_S * 1e9, PAUSE_FACTOR * float(np.median(gaps)))
    cuts = np.nonzero(gaps > limit)[0]
    starts = [0, *(cuts + 1).tolist()]
    ends = [*cuts.tolist(), t.size - 1]
    return [(int(t[a]), int(t[b])) for a, b in zip(starts, ends)]


def _windows_from_joint_runs(
    runs: list[tuple[int, int]], frames: list[int], start: int
) -> list[ManeuverWindow]:
    """Each joint-state run opens a maneuver that lasts until the next opens; the windows
    holding no frame are left out."""
    f = np.asarray(frames, np.int64)
    out: list[ManeuverWindow] = []
    for i, (a, _) in enumerate(runs):
        b = runs[i + 1][0] if i + 1 < len(runs) else int(f[-1]) + 1
        inside = f[(f >= a) & (f < b)]
        if inside.size:
            lo, hi = min(a, int(inside[0])), max(int(inside[-1]) + 1, a + 1)
            out.append(ManeuverWindow(len(out) + 1, (lo - start) / 1e9, (hi - start) / 1e9,
                                      "pauses in the joint states"))  # fmt: skip
    return out
