"""Builtin camera driver ``opencv``: any source OpenCV's ``VideoCapture`` opens.

``source`` is a device index (``0``), a video file, an image-sequence pattern
(``frames/img_%04d.png``) or a stream URL (``rtsp://...``, ``http://...``). Each frame gets the
host's arrival time and, for files and streams that carry one, the media timestamp
(``CAP_PROP_POS_MSEC``) as its camera time. A device or a stream is live (a grab thread keeps
up with it); a file or a pattern is read as its frames are consumed, a few ahead.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from rcmcal.plugin import (
    BackgroundCapture,
    CameraDeviceError,
    CameraDriverSpec,
    DriverOption,
    Frame,
    hookimpl,
    now_s,
)

OPTIONS = (
    DriverOption("source", "str", None, help="device index, video file, image pattern or URL"),
    DriverOption("width", "int", None, "px", "requested frame width (devices only)", minimum=1),
    DriverOption("height", "int", None, "px", "requested frame height (devices only)", minimum=1),
    DriverOption("fps", "float", None, "Hz", "requested frame rate (devices only)", minimum=0.1),
    DriverOption("timeout_s", "float", 5.0, "s", "longest wait for one frame", minimum=0.01),
)


class OpenCVCamera(BackgroundCapture):
    """One ``cv2.VideoCapture`` (see the module docstring)."""

    def __init__(
        self,
        source: str | None = None,
        width: int | None = None,
        height: int | None = None,
        fps: float | None = None,
        timeout_s: float = 5.0,
    ) -> None:
        if not source:
            raise CameraDeviceError("camera driver 'opencv' needs source=DEVICE|FILE|PATTERN|URL")
        self.source = source
        self.requested = {"width": width, "height": height, "fps": fps}
        self.timeout_s = timeout_s
        self._capture = None
        self._count = 0
        #: (width, height) px of the frames, once opened (None: the source does not say)
        self.frame_size: tuple[int, int] | None = None

    @property
    def live(self) -> bool:
        """A device index or a stream URL (True), not a file or an image pattern."""
        text = self.source.strip()
        return text.isdigit() or "://" in text

    def _target(self) -> int | str:
        text = self.source.strip()
        if text.isdigit():
            return int(text)
        if "://" not in text and "%" not in text and not Path(text).exists():
            raise CameraDeviceError(f"opencv camera source {text!r}: no such file or device")
        return os.path.expanduser(text)

    def open(self) -> None:
        import cv2

        target = self._target()
        capture = cv2.VideoCapture(target)
        if not capture.isOpened():
            raise CameraDeviceError(f"opencv camera source {self.source!r} could not be opened")
        props = {"width": cv2.CAP_PROP_FRAME_WIDTH, "height": cv2.CAP_PROP_FRAME_HEIGHT}
        props["fps"] = cv2.CAP_PROP_FPS
        if isinstance(target, int):
            for key, prop in props.items():
                if self.requested[key] is not None:
                    capture.set(prop, float(self.requested[key]))
        self._capture, self._count = capture, 0
        size = (int(capture.get(props["width"])), int(capture.get(props["height"])))
        self.frame_size = size if min(size) > 0 else None  # checked against the camera file

    def close(self) -> None:
        if self._capture is not None:
            self._capture.release()
            self._capture = None

    def grab(self, count: int, timeout_s: float | None = None) -> list[Frame]:
        import cv2

        if self._capture is None:
            self.open()
        frames = []
        for _ in range(count):
            ok, image = self._capture.read()
            if not ok or image is None:
                if frames or self._count:
                    break  # the end of a file or sequence
                raise CameraDeviceError(f"opencv camera source {self.source!r} delivered no frame")
            media_ms = self._capture.get(cv2.CAP_PROP_POS_MSEC)
            camera_time = media_ms / 1e3 if media_ms and media_ms > 0 else None
            if image.ndim == 3 and _is_gray(image):
                image = image[:, :, 0].copy()
            frames.append(Frame(image, self._count, now_s(), camera_time))
            self._count += 1
        return frames


def _is_gray(image: np.ndarray) -> bool:
    """True when a 3-channel image carries one gray channel three times (most gray files)."""
    return bool(
        (image[:, :, 0] == image[:, :, 1]).all() and (image[:, :, 1] == image[:, :, 2]).all()
    )


@hookimpl
def rcmcal_camera_drivers() -> list[CameraDriverSpec]:
    return [
        CameraDriverSpec(
            name="opencv",
            description="OpenCV VideoCapture: a device index, video file, image pattern or URL",
            factory=OpenCVCamera,
            options=OPTIONS,
        )
    ]
