"""The session log's writing, off the measuring thread: frames encoded in parallel, every
message written in log-time order, memory bounded.

:class:`OrderedLog` takes two kinds of messages, from any thread:

- :meth:`OrderedLog.message`: one already built (``messages.*``: joint states, estimates, text);
- :meth:`OrderedLog.frame`: a camera frame, encoded as PNG (lossless, the camera's own
  sample depth: :func:`rcmcal.ros.images.png_bytes`) by a pool of :data:`WORKERS` threads
  (OpenCV's encoder releases the GIL, so the measuring goes on meanwhile).

Each is given its log time (ns, the host's wall clock, made strictly increasing) and its place
in one queue under the same lock, so a single writer thread writes them in log-time order,
each frame once its encoding is done. Back-pressure: at most ``max_pending`` frames
(:data:`MAX_PENDING`) are held, queued or being encoded; :meth:`OrderedLog.frame` waits for a
place, so the memory held is at most ``max_pending`` frames' bytes (raw) plus their PNGs (at
12 MP mono8: 8 x 12 MB = 96 MB raw). An encoder or write error is kept (the first one) and
raised by the next :meth:`OrderedLog.frame` (in the camera's thread: the maneuver fails with
it) and by :meth:`OrderedLog.close`; the messages after it are still written, so the log keeps
what ended the run. :meth:`OrderedLog.close` writes what is queued (at most ``max_pending``
frames to encode) and ends the writer; messages given after it are dropped, as
:class:`~rcmcal.ros.bag_write.BagWriter` drops them.
"""

from __future__ import annotations

import collections
import os
import threading
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import numpy as np

from rcmcal.errors import OutputError

#: Encoding threads: one core left to the measuring thread, at most 4. On 2 cores one encoder
#: keeps up: 6.5 ms of CPU a 1000 x 750 frame (``benchmarks/log_cost.py --codecs``) against
#: 7.5 s for the 484 frames of the run without the log; a second one gained nothing there
#: (``--workers 2``: 1.26 times the run without the log, against 1.19; docs/ros.md).
WORKERS = max(1, min(4, (os.cpu_count() or 2) - 1))
#: Frames held at most (queued or being encoded) before :meth:`OrderedLog.frame` waits.
MAX_PENDING = 8
#: A writer: ``(topic, msgtype, message, log time ns)``.
Write = Callable[[str, str, Any, int], None]
#: A frame's message builder: ``(PNG bytes) -> (msgtype, message)``.
Build = Callable[[np.ndarray], tuple[str, Any]]


class LogWriteError(OutputError):
    """A frame that did not encode, or a message that could not be written (one line)."""


class OrderedLog:
    """Messages to ``write`` in log-time order, frames encoded by a pool (module docstring)."""

    def __init__(
        self,
        write: Write,
        workers: int | None = None,
        max_pending: int | None = None,
        encode: Callable[[np.ndarray], np.ndarray] | None = None,
    ) -> None:
        workers = WORKERS if workers is None else workers
        max_pending = MAX_PENDING if max_pending is None else max_pending
        if workers < 1 or max_pending < 1:
            raise ValueError("workers and max_pending must be at least 1")
        if encode is None:
            from rcmcal.ros.images import png_bytes as encode
        self._write, self._encode = write, encode
        self.max_pending = max_pending
        self._pool = ThreadPoolExecutor(workers, thread_name_prefix="rcmcal-log-encode")
        self._lock = threading.Condition()
        self._queue: collections.deque[tuple[str, Any, int, bool]] = collections.deque()
        self._places = threading.Semaphore(max_pending)
        self._last_ns = 0
        self.first_ns: int | None = None  #: the log time of the first message (ns)
        self._closing = False
        self.error: BaseException | None = None  #: the first encode or write error
        self._raised = False
        self._busy = False  #: the writer holds a message it has not yet written
        self.frames_written = 0  #: frames written to the log
        self.frame_bytes = 0  #: their PNG bytes
        self._writer = threading.Thread(target=self._run, name="rcmcal-log-write", daemon=True)
        self._writer.start()

    def _stamp(self, time_ns: int | None) -> int:
        """A log time (ns) after every one given before (the caller holds the lock)."""
        stamp = time.time_ns() if time_ns is None else int(time_ns)
        stamp = max(stamp, self._last_ns + 1)
        self._last_ns = stamp
        if self.first_ns is None:
            self.first_ns = stamp
        return stamp

    def message(self, topic: str, built: tuple[str, Any], time_ns: int | None = None) -> int:
        """Queue one built message; its log time (ns). After :meth:`close`: dropped."""
        with self._lock:
            stamp = self._stamp(time_ns)
            if not self._closing:
                self._queue.append((topic, built, stamp, False))
                self._lock.notify_all()
        return stamp

    def frame(self, topic: str, image: np.ndarray, build: Build) -> int:
        """Queue a frame to encode (``build`` makes its message from the PNG bytes, in the
        pool); its log time (ns). Waits while :attr:`max_pending` frames are held; raises the
        first encode or write error. ``image`` must not change until it is written."""
        self.raise_error()
        self._places.acquire()
        try:
            self.raise_error()
            with self._lock:
                stamp = self._stamp(None)
                if self._closing:
                    self._places.release()
                    return stamp
                job = self._pool.submit(self._encode_frame, image, build)
                self._queue.append((topic, job, stamp, True))
                self._lock.notify_all()
        except BaseException:
            self._places.release()
            raise
        return stamp

    def _encode_frame(self, image: np.ndarray, build: Build) -> tuple[tuple[str, Any], int]:
        data = self._encode(image)
        return build(data), int(data.size)

    def raise_error(self) -> None:
        """Raise the first encode or write error, once (a :class:`LogWriteError`)."""
        error = self.error
        if error is not None and not self._raised:
            self._raised = True
            raise LogWriteError(f"the session log: {error}") from None

    def _run(self) -> None:
        while True:
            with self._lock:
                self._busy = False
                self._lock.notify_all()
                while not self._queue and not self._closing:
                    self._lock.wait()
                if not self._queue:
                    return
                topic, item, stamp, is_frame = self._queue.popleft()
                self._busy = True
            try:
                if is_frame:
                    built, size = item.result()
                else:
                    built, size = item, 0
                self._write(topic, built[0], built[1], stamp)
                if is_frame:
                    self.frames_written += 1
                    self.frame_bytes += size
            except BaseException as exc:  # noqa: BLE001 - kept, raised in the caller's thread
                if self.error is None:
                    self.error = exc
            finally:
                if is_frame:
                    self._places.release()

    def flush(self) -> None:
        """Wait until everything queued is written; raise the first error not yet raised."""
        with self._lock:
            while (self._queue or self._busy) and self._writer.is_alive():
                self._lock.wait(0.1)
        self.raise_error()

    def pending(self) -> int:
        """Messages queued, not yet written."""
        with self._lock:
            return len(self._queue)

    def close(self, raise_error: bool = True) -> None:
        """Write what is queued, end the writer and the pool; then raise the first error not
        yet raised (unless ``raise_error`` is False: the run already failed)."""
        with self._lock:
            self._closing = True
            self._lock.notify_all()
        try:
            self._writer.join()
        finally:
            self._pool.shutdown(wait=True)
        if raise_error:
            self.raise_error()
