"""The running maneuver's frames on disk, as they arrive: kept for an interrupt, not in memory.

A rig measures each frame as it arrives and keeps only its observation. So that Ctrl-C can
still keep the frames grabbed so far (``rcmcal calibrate --keep-frames``), each frame also goes
to a :class:`FrameSpool`: one uncompressed ``.npy`` file in a temporary folder, written by a
thread of its own while the frame is measured. A measured maneuver's spool is removed at once;
an interrupted one is handed over as :class:`SpooledFrames`, read back one frame at a time, and
removed when the last reference to it goes (or when the process exits).
"""

from __future__ import annotations

import os
import queue
import tempfile
import threading
from collections.abc import Iterator, Sequence
from pathlib import Path

import numpy as np

from rcmcal.drivers.frames import Frame
from rcmcal.errors import OutputError

#: Frames waiting for the spool's writer at most (then :meth:`FrameSpool.add` waits).
SPOOL_QUEUE_FRAMES = 8


class SpooledFrames(Sequence[Frame]):
    """Spooled frames, in order; each is read from disk when asked for."""

    def __init__(self, folder: tempfile.TemporaryDirectory | None, rows: list[tuple]) -> None:
        self._folder = folder  # held: the files live as long as this sequence
        self._dir = Path(folder.name) if folder is not None else Path()
        self._rows = rows  # (index, host_time_s, camera_time_s) per frame

    def __len__(self) -> int:
        return len(self._rows)

    def __getitem__(self, position: int) -> Frame:  # type: ignore[override]
        index, host_time_s, camera_time_s = self._rows[position]
        image = np.load(_path(self._dir, position), allow_pickle=False)
        return Frame(image, index, host_time_s, camera_time_s)

    def __iter__(self) -> Iterator[Frame]:
        for position in range(len(self._rows)):
            yield self[position]


class FrameSpool:
    """Frames written, as they are added, to a temporary folder under ``parent`` (None: the
    system's), made at the first frame. Not thread-safe: one thread adds."""

    def __init__(self, parent: str | os.PathLike | None = None) -> None:
        self.parent = parent
        self._folder: tempfile.TemporaryDirectory | None = None
        self._rows: list[tuple] = []  # of the frames written
        self._queue: queue.Queue[Frame | None] = queue.Queue(SPOOL_QUEUE_FRAMES)
        self._writer: threading.Thread | None = None
        self._error: OutputError | None = None
        self._closed = False

    def __len__(self) -> int:
        """Frames written so far."""
        return len(self._rows)

    def add(self, frame: Frame) -> None:
        """Queue one frame for writing (waits while :data:`SPOOL_QUEUE_FRAMES` are queued).

        Raises:
            OutputError: the spool folder cannot be made or written (full disk, ...).
        """
        if self._error is not None:
            raise self._error
        if self._closed:
            return
        if self._folder is None:
            try:
                self._folder = tempfile.TemporaryDirectory(prefix="rcmcal-frames-", dir=self.parent)
            except OSError as exc:
                self._error = _spool_error(self.parent or tempfile.gettempdir(), exc)
                raise self._error from None
            self._writer = threading.Thread(
                target=self._write,
                args=(Path(self._folder.name),),
                name="rcmcal-spool",
                daemon=True,
            )
            self._writer.start()
        self._queue.put(frame)

    def _write(self, folder: Path) -> None:
        while (frame := self._queue.get()) is not None:
            if self._error is not None:
                continue  # drain: add() reports the error
            try:
                np.save(_path(folder, len(self._rows)), frame.image, allow_pickle=False)
            except OSError as exc:
                self._error = _spool_error(folder, exc)
                continue
            self._rows.append((frame.index, frame.host_time_s, frame.camera_time_s))

    def _finish(self) -> None:
        """Wait until every queued frame is written; no more are taken."""
        self._closed = True
        writer, self._writer = self._writer, None
        if writer is not None:
            self._queue.put(None)
            writer.join()

    def frames(self) -> SpooledFrames:
        """The frames written (the folder now lives as long as they do). Never raises: after a
        write error, the frames written before it."""
        self._finish()
        folder, self._folder = self._folder, None
        return SpooledFrames(folder, list(self._rows))

    def close(self) -> None:
        """Remove the frames (nothing happens to those handed over by :meth:`frames`)."""
        self._finish()
        folder, self._folder = self._folder, None
        if folder is not None:
            folder.cleanup()


def _spool_error(where: str | os.PathLike, exc: OSError) -> OutputError:
    return OutputError(f"cannot spool frames to {where}: {exc.strerror or exc}")


def _path(folder: Path, position: int) -> Path:
    return folder / f"frame_{position:06d}.npy"
