"""The running maneuver's frames on disk, as they arrive: kept for an interrupt, not in memory.

A rig measures each frame as it arrives and keeps only its observation. So that Ctrl-C can
still keep the frames grabbed so far (``rcmcal calibrate --keep-frames``), each frame also goes
to a :class:`FrameSpool`: one uncompressed ``.npy`` file (about as fast as copying the frame)
in a temporary folder. A measured maneuver's spool is removed at once; an interrupted one is
handed over as :class:`SpooledFrames`, read back one frame at a time, and removed when the last
reference to it goes (or when the process exits).
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator, Sequence
from pathlib import Path

import numpy as np

from rcmcal.drivers.frames import Frame
from rcmcal.errors import OutputError


class SpooledFrames(Sequence[Frame]):
    """Spooled frames, in order; each is read from disk when asked for."""

    def __init__(self, folder: tempfile.TemporaryDirectory | None, rows: list[tuple]) -> None:
        self._folder = folder  # held: the files live as long as this sequence
        self._rows = rows  # (index, host_time_s, camera_time_s) per frame

    def __len__(self) -> int:
        return len(self._rows)

    def __getitem__(self, position: int) -> Frame:  # type: ignore[override]
        index, host_time_s, camera_time_s = self._rows[position]
        image = np.load(_path(self._folder, position), allow_pickle=False)
        return Frame(image, index, host_time_s, camera_time_s)

    def __iter__(self) -> Iterator[Frame]:
        for position in range(len(self._rows)):
            yield self[position]


class FrameSpool:
    """Frames written to a temporary folder under ``parent`` (None: the system's) as they are
    added; the folder is made at the first frame."""

    def __init__(self, parent: str | os.PathLike | None = None) -> None:
        self.parent = parent
        self._folder: tempfile.TemporaryDirectory | None = None
        self._rows: list[tuple] = []

    def __len__(self) -> int:
        return len(self._rows)

    def add(self, frame: Frame) -> None:
        """Write one frame.

        Raises:
            OutputError: the spool folder cannot be made or written (full disk, ...).
        """
        try:
            if self._folder is None:
                self._folder = tempfile.TemporaryDirectory(prefix="rcmcal-frames-", dir=self.parent)
            np.save(_path(self._folder, len(self._rows)), frame.image, allow_pickle=False)
        except OSError as exc:
            where = self._folder.name if self._folder else self.parent or tempfile.gettempdir()
            raise OutputError(f"cannot spool frames to {where}: {exc.strerror or exc}") from None
        self._rows.append((frame.index, frame.host_time_s, frame.camera_time_s))

    def frames(self) -> SpooledFrames:
        """The frames spooled so far (the folder now lives as long as they do)."""
        folder, self._folder = self._folder, None
        return SpooledFrames(folder, list(self._rows))

    def close(self) -> None:
        """Remove the frames (nothing happens to those handed over by :meth:`frames`)."""
        folder, self._folder = self._folder, None
        if folder is not None:
            folder.cleanup()


def _path(folder: tempfile.TemporaryDirectory | None, position: int) -> Path:
    return Path(folder.name) / f"frame_{position:06d}.npy"
