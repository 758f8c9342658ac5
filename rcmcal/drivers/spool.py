"""The running maneuver's frames on disk, as they arrive: not in memory.

A rig's camera delivers frames faster than they may be measured (a 12-MP frame is 12 MB; a
15 fps camera fills 180 MB a second while an operator runs the robot). So each frame goes, as
it arrives, to a :class:`FrameSpool`: one uncompressed ``.npy`` file in a temporary folder,
written by the spool's own thread (:meth:`FrameSpool.take`), and the pixels are dropped. The
measuring reads the frames back one at a time, in order, as soon as each is written
(:meth:`FrameSpool.replay`), so memory holds a few frames whatever the backlog, and the backlog
waits on disk (``.npy``: writing 12 MB takes milliseconds, where PNG compression of a noisy
12-MP frame takes a large fraction of a second, too slow to keep up with the camera). A file is
dropped from the page cache once read back.

The same files serve an interrupt (``rcmcal calibrate --keep-frames``): a measured maneuver's
spool is removed at once; an interrupted one is handed over as :class:`SpooledFrames`, read back
one frame at a time, and removed when the last reference to it goes (or when the process
exits). The folder is made under ``parent``, else under the system's temporary folder, unless
that is a ``tmpfs`` (memory): then under ``/var/tmp`` (disk) when it can be written.
"""

from __future__ import annotations

import os
import tempfile
import threading
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path

import numpy as np

from rcmcal.drivers.frames import Frame
from rcmcal.errors import OutputError

#: Where the spool goes when the system's temporary folder is a tmpfs (in memory).
DISK_TEMP = "/var/tmp"
#: Longest wait, seconds, for a camera's frames to end once the spool is finished.
FINISH_TIMEOUT_S = 2.0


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
    """Frames written, as they arrive, to a temporary folder under ``parent`` (None: see the
    module docstring), made at the first frame.

    Either :meth:`add` frames from one thread, or :meth:`take` a camera's frames, written by a
    thread of the spool's own, and :meth:`replay` them in another.
    """

    def __init__(self, parent: str | os.PathLike | None = None) -> None:
        self.parent = parent
        self._folder: tempfile.TemporaryDirectory | None = None
        self._rows: list[tuple] = []  # of the frames written
        self._error: BaseException | None = None  # a write error, or the camera's
        self._closed = False
        self._ended = False  # no more frames come (take: the camera's frames have ended)
        self._intake: threading.Thread | None = None
        self._written = threading.Condition()

    def __len__(self) -> int:
        """Frames written so far."""
        return len(self._rows)

    def add(self, frame: Frame) -> None:
        """Write one frame now.

        Raises:
            OutputError: the spool folder cannot be made or written (full disk, ...).
        """
        if isinstance(self._error, OutputError):
            raise self._error
        if self._closed:
            return
        try:
            if self._folder is None:
                parent = self.parent if self.parent is not None else spool_parent()
                self._folder = tempfile.TemporaryDirectory(prefix="rcmcal-frames-", dir=parent)
            folder = Path(self._folder.name)
            np.save(_path(folder, len(self._rows)), frame.image, allow_pickle=False)
        except OSError as exc:
            where = self._folder.name if self._folder else self.parent or tempfile.gettempdir()
            self._error = _spool_error(where, exc)
            raise self._error from None
        with self._written:
            self._rows.append((frame.index, frame.host_time_s, frame.camera_time_s))
            self._written.notify_all()

    def take(self, frames: Iterator[Frame]) -> None:
        """Write ``frames`` (a camera's, between ``start()`` and their end) in a thread, each
        as it arrives. After a write error the rest are read and dropped (the camera must not
        back up); the error, or the camera's, ends :meth:`replay`."""
        self._intake = threading.Thread(
            target=self._take, args=(frames,), name="rcmcal-spool", daemon=True
        )
        self._intake.start()

    def _take(self, frames: Iterator[Frame]) -> None:
        try:
            for frame in frames:
                if self._error is None and not self._closed:
                    try:
                        self.add(frame)
                    except OutputError:
                        pass  # kept in self._error, raised by replay()
        except BaseException as exc:  # the camera's error: raised by replay()
            self._error = self._error or exc
        with self._written:
            self._ended = True
            self._written.notify_all()

    def replay(self, on_frame: Callable[[int], None] | None = None) -> Iterator[Frame]:
        """The frames :meth:`take` writes, in order, each read back as soon as it is written;
        ends with the camera's frames (raising its error or a write error, after the frames
        written before it) or when the spool is closed. ``on_frame(count)`` is called as each
        frame has been handed on and the next is asked for."""
        position = 0
        while True:
            with self._written:
                while position >= len(self._rows) and not (self._ended or self._closed):
                    self._written.wait()
                if self._closed or position >= len(self._rows):
                    break
            yield self._read(position)
            position += 1
            if on_frame is not None:
                on_frame(position)
        if self._error is not None and not self._closed:
            raise self._error

    def _read(self, position: int) -> Frame:
        index, host_time_s, camera_time_s = self._rows[position]
        path = _path(Path(self._folder.name), position)
        image = np.load(path, allow_pickle=False)
        _drop_cached(path)
        return Frame(image, index, host_time_s, camera_time_s)

    def _finish(self) -> None:
        """Wait until the camera's frames have ended and are written (at most
        :data:`FINISH_TIMEOUT_S`: a camera whose abort failed may never end them); no more are
        taken."""
        intake, self._intake = self._intake, None
        if intake is not None:
            intake.join(FINISH_TIMEOUT_S)  # still running: a daemon thread that drops the rest
        with self._written:
            self._closed = True
            self._written.notify_all()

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


def spool_parent() -> str:
    """The system's temporary folder, unless it is a tmpfs (memory) and :data:`DISK_TEMP`
    can be written."""
    temp = tempfile.gettempdir()
    if _filesystem(temp) == "tmpfs" and os.access(DISK_TEMP, os.W_OK):
        return DISK_TEMP
    return temp


def _filesystem(folder: str) -> str:
    """The type of the file system holding ``folder`` (``/proc/mounts``; "" when unknown)."""
    try:
        mounts = Path("/proc/mounts").read_text().splitlines()
    except OSError:
        return ""
    real, best, kind = os.path.realpath(folder), "", ""
    for line in mounts:
        fields = line.split()
        if len(fields) < 3:
            continue
        point = fields[1].replace("\\040", " ")
        inside = real == point or real.startswith(point.rstrip("/") + "/")
        if inside and len(point) >= len(best):
            best, kind = point, fields[2]
    return kind


def _drop_cached(path: Path) -> None:
    """Ask the kernel to drop ``path`` from the page cache (read once, it is not read again)."""
    if not hasattr(os, "posix_fadvise"):
        return
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.posix_fadvise(fd, 0, 0, os.POSIX_FADV_DONTNEED)
    finally:
        os.close(fd)


def _spool_error(where: str | os.PathLike, exc: OSError) -> OutputError:
    return OutputError(f"cannot spool frames to {where}: {exc.strerror or exc}")


def _path(folder: Path, position: int) -> Path:
    return folder / f"frame_{position:06d}.npy"
