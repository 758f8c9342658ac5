"""The ``sensor_msgs/JointState`` stream a robot driver reads back, held per message.

Each message is kept as (header stamp in s, ``{controller joint: position}``), rad or m;
:meth:`JointStates.since` gives those after a mark, :func:`resample` puts them on a
trajectory's samples.
"""

from __future__ import annotations

import threading
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from rcmcal.ros.images import stamp_s

#: Messages kept at most (a 500 Hz controller for about a minute).
MAX_STATES = 30000


class JointStates:
    """A thread-safe buffer of one ``JointState`` topic (fed by roslibpy's thread)."""

    def __init__(self) -> None:
        self._states: list[tuple[float, dict[str, float]]] = []
        self._dropped = 0
        self._arrived = threading.Condition()
        self.latest = threading.Event()  #: set once a message has arrived

    def add(self, msg: Mapping[str, Any]) -> None:
        names = [str(n) for n in msg.get("name", [])]
        positions = [float(p) for p in msg.get("position", [])]
        stamp = stamp_s(msg.get("header", {})) or 0.0
        with self._arrived:
            self._states.append((stamp, dict(zip(names, positions))))
            if len(self._states) > MAX_STATES:
                del self._states[: MAX_STATES // 2]
                self._dropped += MAX_STATES // 2
            self._arrived.notify_all()
        self.latest.set()

    def mark(self) -> int:
        """A position in the stream: :meth:`since` returns what arrives after it."""
        with self._arrived:
            return self._dropped + len(self._states)

    def since(self, mark: int) -> list[tuple[float, dict[str, float]]]:
        with self._arrived:
            return list(self._states[max(0, mark - self._dropped) :])

    def last(self) -> dict[str, float] | None:
        with self._arrived:
            return dict(self._states[-1][1]) if self._states else None


def resample(
    states: Sequence[tuple[float, Mapping[str, float]]], names: Sequence[str], times_s: np.ndarray
) -> np.ndarray | None:
    """The joint states at a trajectory's sample times (rad or m, one row per sample): each
    joint interpolated over the messages' stamps, counted from the first message; None when
    no message holds every joint."""
    rows = [(t, [m[n] for n in names]) for t, m in states if all(n in m for n in names)]
    if not rows:
        return None
    stamps = np.array([t for t, _ in rows]) - rows[0][0]
    values = np.array([v for _, v in rows], float)
    times = np.asarray(times_s, float) - float(times_s[0])
    if len(rows) == 1 or not np.all(np.diff(stamps) > 0):
        index = np.minimum(np.arange(len(times)), len(rows) - 1)  # one message per sample
        return values[index]
    return np.stack([np.interp(times, stamps, values[:, j]) for j in range(len(names))], axis=1)
