"""The tracker driver contract explained (declared in :mod:`rcmcal.contracts`, re-exported
here), and the driver of recorded pose files.

A tracker driver (a plugin's ``TrackerDriverSpec.factory(**options)``) provides:

- ``open()`` / ``close()``: connect to the tracker and let it go;
- ``start()``: begin tracking (the robot is about to move);
- ``stop()``: end tracking (the robot's motion is over);
- ``poses() -> PoseSeries``: the marker's poses tracked between them (mm; frames the tracker
  did not see are counted in ``skipped``);
- optionally ``tool`` (default None, as :class:`~rcmcal.contracts.TrackerDriverBase` declares
  it): the :class:`~rcmcal.contracts.ToolDefinition` it knows to be true (a simulated
  tracker), used when no ``--tool`` file is given.

:class:`RecordedTracker` replays pose files, one recording per maneuver.
"""

from __future__ import annotations

import os
from pathlib import Path

from rcmcal.contracts import TrackerDriver, TrackerDriverBase
from rcmcal.tracking.pose_files import read_poses
from rcmcal.tracking.poses import (
    CSV_EXTENSIONS,
    MATRIX_EXTENSIONS,
    PLUS_EXTENSIONS,
    PoseSeries,
    TrackingError,
)
from rcmcal.tracking.tool import ToolDefinition

__all__ = ["RecordedTracker", "TrackerDriver", "recordings"]


def recordings(source: str | os.PathLike) -> list[Path]:
    """The recordings of ``source``, in name order: the file or folder itself when it is one
    recording (a pose file, a folder of matrix files), else each recording inside it (pose
    files and folders of matrix files)."""
    path = Path(source)
    if not path.exists():
        raise TrackingError(f"recorded tracker: {path} not found")
    if path.is_file() or _is_matrix_folder(path):
        return [path]
    found = sorted(
        p
        for p in path.iterdir()
        if (p.is_file() and p.name.lower().endswith(CSV_EXTENSIONS + PLUS_EXTENSIONS))
        or (p.is_dir() and _is_matrix_folder(p))
    )
    if not found:
        raise TrackingError(f"recorded tracker: {path} holds no pose recordings")
    return found


def _is_matrix_folder(path: Path) -> bool:
    return path.is_dir() and any(
        p.suffix.lower() in MATRIX_EXTENSIONS and p.is_file() for p in path.iterdir()
    )


class RecordedTracker(TrackerDriverBase):
    """Replays recorded pose files: maneuver ``k`` gets the ``k``-th recording of ``source``
    (:func:`recordings`); a single recording is replayed for every maneuver."""

    def __init__(self, source: str, tool_name: str | None = None) -> None:
        self.files = recordings(source)
        self.tool_name = tool_name
        self.tool: ToolDefinition | None = None
        self._next = 0
        self._current: PoseSeries | None = None

    def open(self) -> None:
        pass

    def close(self) -> None:
        pass

    def start(self) -> None:
        if len(self.files) > 1 and self._next >= len(self.files):
            raise TrackingError(
                f"recorded tracker: all {len(self.files)} recordings are used; record more"
            )
        path = self.files[min(self._next, len(self.files) - 1)]
        self._next += 1
        self._current = read_poses([path], self.tool_name)

    def stop(self) -> None:
        pass

    def poses(self) -> PoseSeries:
        if self._current is None:
            raise TrackingError("recorded tracker: poses() before start()")
        return self._current
