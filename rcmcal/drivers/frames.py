"""Camera frames with timestamps, the camera-driver interface, and a background grabber.

A camera driver (a plugin's ``factory(**options)``) returns an object with:

- ``open()`` / ``close()``: acquire and release the device (``close`` is safe to call twice);
- ``grab(count, timeout_s) -> list[Frame]``: ``count`` frames now, in order;
- ``start()`` / ``stop() -> list[Frame]``: capture in the background while the robot moves;
- optionally ``abort() -> list[Frame]``: after an interrupt, stop capturing at once without
  waiting for the rest of the maneuver; the frames captured so far.

:class:`BackgroundCapture` gives ``start``/``stop`` to any driver that can ``grab(1)``.
Timestamps: ``host_time_s`` is :func:`time.monotonic` when the frame arrived;
``camera_time_s`` is the device's own clock when it has one (``None`` otherwise).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import numpy as np

from rcmcal.errors import RcmcalError

if TYPE_CHECKING:
    from rcmcal.vision.camera_model import CameraModel

#: Frames one background capture keeps at most (a 15 fps camera for about 18 minutes) ...
MAX_BACKGROUND_FRAMES = 16384
#: ... and bytes (about 330 frames of 12 MP): a maneuver that runs longer is an error.
MAX_BACKGROUND_BYTES = 4 * 2**30
#: Longest wait (s) of :meth:`BackgroundCapture.abort` for the grab under way to return.
ABORT_WAIT_S = 1.0


class CameraDeviceError(RcmcalError):
    """A camera that is absent, unreachable, times out or delivers no image."""


@dataclass(frozen=True)
class Frame:
    """One image from a camera.

    Attributes:
        image: ``(H, W)`` gray or ``(H, W, 3)`` BGR, uint8 or uint16.
        index: position in the capture (0, 1, ...).
        host_time_s: :func:`time.monotonic` when the frame reached rcmcal, s.
        camera_time_s: the camera's own timestamp in s, when the device gives one.
    """

    image: np.ndarray
    index: int
    host_time_s: float
    camera_time_s: float | None = None

    def metadata(self) -> dict:
        """The JSON row of ``frames.json``."""
        return {
            "index": self.index,
            "host_time_s": self.host_time_s,
            "camera_time_s": self.camera_time_s,
            "shape": list(self.image.shape),
            "dtype": str(self.image.dtype),
        }


class CameraDriver(Protocol):
    """What a camera-driver factory returns (see the module docstring).

    Methods are required. Annotated attributes are optional: rcmcal looks each one up and does
    without it when it is absent or ``None``.
    """

    #: Optional. After an interrupt: stop capturing at once, without waiting for the rest of
    #: the maneuver, and return the frames captured so far. Without it rcmcal calls ``stop()``
    #: (unless ``stop()`` is what was interrupted).
    abort: Callable[[], list[Frame]] | None
    #: Optional. mm per pixel at the needle's plane, when the camera knows its own scale; used
    #: for a plane without a camera file.
    pixel_size_mm: float | None
    #: Optional. The camera's own calibrated model (a simulated lens knows its true one), used
    #: for a plane with neither a camera file nor ``pixel_size_mm``.
    camera_model: CameraModel | None

    def open(self) -> None: ...

    def close(self) -> None: ...

    def grab(self, count: int, timeout_s: float = 5.0) -> list[Frame]: ...

    def start(self) -> None: ...

    def stop(self) -> list[Frame]: ...


class BackgroundCapture:
    """``start``/``stop`` on top of ``grab(1)``: a thread grabs until stopped.

    Subclasses implement ``grab``; an error in the thread is raised again by :meth:`stop`.
    """

    def grab(self, count: int, timeout_s: float = 5.0) -> list[Frame]:  # pragma: no cover
        raise NotImplementedError

    def start(self) -> None:
        self._frames: list[Frame] = []
        self._error: BaseException | None = None
        self._stopping = threading.Event()
        self._thread = threading.Thread(target=self._run, name="rcmcal-capture", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        held = 0
        try:
            while not self._stopping.is_set():
                if len(self._frames) >= MAX_BACKGROUND_FRAMES or held >= MAX_BACKGROUND_BYTES:
                    raise CameraDeviceError(
                        f"the capture holds {len(self._frames)} frames ({held / 2**30:.1f} GiB) "
                        "and the motion has not ended; stopped capturing (a hardware trigger "
                        "captures only while the robot moves)"
                    )
                frames = self.grab(1)
                if not frames:
                    break
                index = len(self._frames)
                frame = frames[0]
                self._frames.append(
                    Frame(frame.image, index, frame.host_time_s, frame.camera_time_s)
                )
                held += frame.image.nbytes
        except BaseException as exc:  # handed to the caller by stop()
            self._error = exc

    def stop(self) -> list[Frame]:
        self._stopping.set()
        self._thread.join()
        if self._error is not None:
            raise self._error
        return list(self._frames)

    def abort(self) -> list[Frame]:
        """Stop capturing after an interrupt; the frames so far (never raises the thread's
        error). Waits at most :data:`ABORT_WAIT_S` for a grab under way."""
        stopping = getattr(self, "_stopping", None)
        if stopping is None:  # never started
            return []
        stopping.set()
        self._thread.join(ABORT_WAIT_S)
        return list(self._frames)


def now_s() -> float:
    """The host clock of :attr:`Frame.host_time_s`."""
    return time.monotonic()
