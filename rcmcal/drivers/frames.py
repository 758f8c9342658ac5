"""The one camera contract explained, and the queue and grabber behind it.

Every camera rcmcal reads (a camera-driver plugin's ``factory(**options)``, the simulator's
cameras, a driver session's cameras) is a :class:`~rcmcal.contracts.CameraDriver` (declared in
:mod:`rcmcal.contracts`, with :class:`~rcmcal.contracts.Frame`; re-exported here). Required:
``open``, ``close``, ``start``, ``frames``, ``stop``; optional, with the defaults of
``rcmcal.contracts.OPTIONAL["camera driver"]``: ``abort`` (default ``stop``),
``pixel_size_mm``, ``camera_model``, ``frame_size`` (None):

- ``open()`` / ``close()``: acquire and release the device (``close`` is safe to call twice);
- ``start()``: begin capturing (a maneuver's frames, or a recording's);
- ``frames() -> Iterator[Frame]``: the frames captured since ``start()``, in order, each one
  as soon as it has arrived; it ends once ``stop()`` or ``abort()`` has been called and the
  frames captured before have been delivered. A device error is raised by the iterator, after
  the frames that came before it. One iterator per ``start()``;
- ``stop()``: the motion is over; end capturing (the grab under way may still deliver; a
  camera triggered by the robot controller may wait here for the maneuver's last frames);
- ``abort()`` (optional): after an interrupt or an error: end capturing at once, without waiting for the
  rest of the maneuver; ``frames()`` still delivers what had arrived, then ends;
- ``pixel_size_mm`` (optional): mm per pixel at the needle's plane, or None (the plane's camera file,
  from ``rcmcal camera-calibrate``, gives the scale);
- ``camera_model`` (optional): the camera's own :class:`~rcmcal.vision.camera_model.CameraModel` (a
  simulated lens knows it), or None;
- ``frame_size`` (optional): ``(width, height)`` px of the frames once opened, checked against
  the plane's camera file before anything moves (absent or None: checked on the frames).

Why an iterator, pulled by the consumer, rather than a callback pushed by the driver: the
consumer sets the pace and the thread. Each frame is measured or written and dropped as it
comes, so no command holds a maneuver's frames; a recorded source (a video file, a ROS 2 bag)
is read only as fast as it is consumed; a device error arrives in the consumer's thread as an
exception, in order after the frames before it; and Ctrl-C, which Python raises in the main
thread only, never lands inside a driver's callback. A source that pushes (a ROS 2
subscription's callback, a grab loop) hands its frames over through a :class:`FrameQueue`.

:class:`BackgroundCapture` gives the contract to any driver that can ``grab(1)``: a thread
grabs into a :class:`FrameQueue`. Timestamps: ``host_time_s`` is :func:`time.monotonic` when
the frame arrived; ``camera_time_s`` is the device's own clock when it has one (``None``
otherwise).
"""

from __future__ import annotations

import dataclasses
import threading
import time
from collections import deque
from collections.abc import Iterator
from typing import Any

from rcmcal.contracts import CameraDeviceError, CameraDriver, CameraDriverBase, Frame

__all__ = [
    "BackgroundCapture",
    "CameraDeviceError",
    "CameraDriver",
    "Frame",
    "FrameQueue",
    "now_s",
]

#: Frames a live camera's queue holds at most, not yet consumed (a 15 fps camera for about 18
#: minutes) ...
MAX_BACKGROUND_FRAMES = 16384
#: ... and bytes (about 330 frames of 12 MP): a consumer that far behind is an error.
MAX_BACKGROUND_BYTES = 4 * 2**30
#: Frames a recorded source (a file: nothing is lost by waiting) reads ahead of its consumer.
READ_AHEAD_FRAMES = 8
#: Longest wait (s) of :meth:`BackgroundCapture.abort` for the grab under way to return.
ABORT_WAIT_S = 1.0
#: How often (s) a recorded source waiting for its consumer checks that it should stop.
_POLL_S = 0.05


class FrameQueue:
    """Hands frames from the thread that receives them to one consumer's :meth:`frames`.

    Each frame is re-indexed by its position in the capture. ``live`` (a camera that cannot
    wait): :meth:`put` never blocks, and a consumer more than :data:`MAX_BACKGROUND_FRAMES`
    frames or :data:`MAX_BACKGROUND_BYTES` behind fails the capture. Not live (a file, a bag):
    :meth:`put` waits while :data:`READ_AHEAD_FRAMES` are held, until ``stopping`` is set.
    """

    def __init__(self, live: bool = True, stopping: threading.Event | None = None) -> None:
        self.live = live
        self._stopping = stopping or threading.Event()
        self._items: deque[Frame] = deque()
        self._bytes = 0
        self._count = 0
        self._ended = False
        self._error: BaseException | None = None
        self._ready = threading.Condition()

    def put(self, frame: Frame) -> None:
        """Queue one frame (dropped once the queue has ended).

        Raises:
            CameraDeviceError: a live queue holds too much (its consumer is too far behind).
        """
        with self._ready:
            while not self.live and len(self._items) >= READ_AHEAD_FRAMES:
                if self._ended or self._stopping.is_set():
                    return
                self._ready.wait(_POLL_S)
            if self._ended:
                return
            held = len(self._items)
            if held >= MAX_BACKGROUND_FRAMES or self._bytes >= MAX_BACKGROUND_BYTES:
                raise CameraDeviceError(
                    f"the capture holds {held} frames ({self._bytes / 2**30:.1f} GiB) "
                    "and the motion has not ended; stopped capturing (a hardware trigger "
                    "captures only while the robot moves)"
                )
            self._items.append(dataclasses.replace(frame, index=self._count))
            self._count += 1
            self._bytes += frame.image.nbytes
            self._ready.notify_all()

    def end(self, error: BaseException | None = None) -> None:
        """No more frames: :meth:`frames` ends after those held (raising ``error``, if any).
        Only the first call counts."""
        with self._ready:
            if not self._ended:
                self._ended, self._error = True, error
            self._ready.notify_all()

    def frames(self) -> Iterator[Frame]:
        """The queued frames in order, each as soon as it is there, until :meth:`end`."""
        while True:
            with self._ready:
                while not self._items and not self._ended:
                    self._ready.wait()
                if not self._items:
                    if self._error is not None:
                        raise self._error
                    return
                frame = self._items.popleft()
                self._bytes -= frame.image.nbytes
                self._ready.notify_all()
            yield frame


class BackgroundCapture(CameraDriverBase):
    """The camera contract on top of ``grab(1)``: from :meth:`start` a thread grabs into a
    :class:`FrameQueue` until :meth:`stop` or :meth:`abort`.

    Subclasses implement ``open()``, ``close()`` and ``grab(count, timeout_s) -> list[Frame]``
    (an empty list: the source has ended), set :attr:`pixel_size_mm` when they know their
    scale, and :attr:`live` False for a recorded source (read on demand, a few frames ahead).
    An error in the thread is raised by :meth:`frames` after the frames grabbed before it.
    """

    #: mm per pixel at the needle's plane (None: the plane's camera file gives the scale).
    pixel_size_mm: float | None = None
    #: the camera's own calibrated model, when it has one.
    camera_model: Any = None
    #: True: a device that cannot wait for rcmcal; False: a recording, read as consumed.
    live: bool = True

    def grab(self, count: int, timeout_s: float | None = None) -> list[Frame]:  # pragma: no cover
        raise NotImplementedError

    def start(self) -> None:
        self._stopping = threading.Event()
        self._queue = FrameQueue(self.live, self._stopping)
        self._thread = threading.Thread(target=self._run, name="rcmcal-capture", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        error: BaseException | None = None
        try:
            while not self._stopping.is_set():
                frames = self.grab(1)
                if not frames:
                    break
                self._queue.put(frames[0])
        except BaseException as exc:  # handed to the consumer by frames()
            error = exc
        self._queue.end(error)

    def frames(self) -> Iterator[Frame]:
        return self._queue.frames()

    def stop(self) -> None:
        """End capturing; waits for the grab under way (its frame is still delivered)."""
        self._stopping.set()
        self._thread.join()

    def abort(self) -> None:
        """End capturing after an interrupt: waits at most :data:`ABORT_WAIT_S` for the grab
        under way; :meth:`frames` then delivers what had arrived and ends."""
        stopping = getattr(self, "_stopping", None)
        if stopping is None:  # never started
            return
        stopping.set()
        self._thread.join(ABORT_WAIT_S)
        self._queue.end()


def now_s() -> float:
    """The host clock of :attr:`Frame.host_time_s`."""
    return time.monotonic()
