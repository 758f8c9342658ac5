"""The ``ros`` camera driver: a ``sensor_msgs/Image`` or ``CompressedImage`` topic through
rosbridge, one camera per plane.

``topic`` (default ``/cam_{plane}/image_raw``, ``{plane}`` the plane's name) is subscribed
from :meth:`RosCamera.start` to :meth:`RosCamera.stop`; a topic ending in ``/compressed`` is a
``CompressedImage``. Each message becomes a :class:`~rcmcal.drivers.frames.Frame` with its
header stamp as the camera time; ``stop()`` waits for the frames still on the way: it ends
the capture once none has arrived for ``settle_s`` (a camera that publishes all the time: after
``timeout_s``, its last frames at the maneuver's final pose). ``camera_info_topic`` (default: ``camera_info`` beside the image
topic; empty: none) gives K and the distortion when the plane has no camera file, with
``pixel_size_mm`` the scale (a ``CameraInfo`` has no plane pose); without it,
``pixel_size_mm`` alone scales the pixels. A frame that does not decode (an unknown encoding),
no frame at all between ``start()`` and ``stop()`` or within ``timeout_s`` of ``start()``, and a
lost connection end the capture with one line naming the topic (a watchdog thread ends it
while a consumer waits for frames that will not come: ``rcmcal record`` against a silent or
hostile server). ``timeout_s`` lies within (0, 600] s and ``settle_s`` within [0, 600] s.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator, Mapping
from typing import TYPE_CHECKING, Any

from rcmcal.drivers.frames import CameraDeviceError, Frame, FrameQueue, now_s
from rcmcal.ros.bridge import MAX_TIMEOUT_S, POLL_S, Bridge, BridgeError, guarded
from rcmcal.ros.images import decode_compressed, decode_raw_image, stamp_s

if TYPE_CHECKING:
    from rcmcal.vision.camera_model import CameraModel

DEFAULT_TOPIC = "/cam_{plane}/image_raw"
IMAGE_TYPE = "sensor_msgs/msg/Image"
COMPRESSED_TYPE = "sensor_msgs/msg/CompressedImage"


def info_topic_of(topic: str, option: str) -> str | None:
    """The ``CameraInfo`` topic: ``option``, or ``camera_info`` beside ``topic`` (``auto``)."""
    if option != "auto":
        return option or None
    base = topic.removesuffix("/compressed").rsplit("/", 1)[0]
    return f"{base}/camera_info"


class RosCamera:
    """The ``ros`` camera driver (see the module docstring)."""

    def __init__(
        self,
        plane: str,
        url: str = "ws://localhost:9090",
        topic: str = DEFAULT_TOPIC,
        camera_info_topic: str = "auto",
        pixel_size_mm: float | None = None,
        timeout_s: float = 5.0,
        settle_s: float = 0.5,
    ) -> None:
        if "{plane}" in topic and not plane:  # rcmcal record: no plane to name the topic
            raise CameraDeviceError(f"camera driver 'ros': give topic=/NAME/image_raw ({topic})")
        self.plane = plane
        self.topic = topic.replace("{plane}", plane)
        self.info_topic = info_topic_of(self.topic, camera_info_topic.replace("{plane}", plane))
        self.compressed = self.topic.endswith("/compressed")
        self.bridge = Bridge(url, f"camera driver 'ros' ({self.topic})", timeout_s)
        self.timeout_s, self.settle_s = self.bridge.timeout_s, float(settle_s)
        if not 0.0 <= self.settle_s <= MAX_TIMEOUT_S:
            raise CameraDeviceError(
                f"camera driver 'ros': settle_s {settle_s!r} must lie within 0 and "
                f"{MAX_TIMEOUT_S:g} s"
            )
        self._pixel_size_mm = pixel_size_mm
        self._model: CameraModel | None = None
        self._subscriber: Any = None
        self._queue = FrameQueue(live=True)
        self._queue.end()
        self._count = 0
        self._last_arrival = 0.0

    @property
    def label(self) -> str:
        return f"ros {self.topic}"

    @property
    def pixel_size_mm(self) -> float | None:
        """The option, when no ``CameraInfo`` is read (else the camera model carries it)."""
        return None if self.info_topic else self._pixel_size_mm

    @property
    def camera_model(self) -> CameraModel | None:
        """K and the distortion of the first ``CameraInfo`` (connecting to read it)."""
        if self.info_topic is None:
            return None
        if self._model is None:
            if self._pixel_size_mm is None:
                raise CameraDeviceError(
                    f"camera driver 'ros' ({self.topic}): give pixel_size_mm=MM (CameraInfo has "
                    "no plane pose) or the plane's camera file (--camera PLANE=CAMERA.yaml)"
                )
            self._model = self._read_camera_info()
        return self._model

    def _read_camera_info(self) -> CameraModel:
        import roslibpy

        from rcmcal.ros.camera_info import camera_model_from_info

        ros = self.bridge.connect()
        got: dict[str, Any] = {}
        arrived = threading.Event()

        def keep(msg: Mapping[str, Any]) -> None:
            got.setdefault("msg", msg)
            arrived.set()

        listener = roslibpy.Topic(ros, self.info_topic, "sensor_msgs/msg/CameraInfo")
        listener.subscribe(keep)
        try:
            if not self.bridge.wait(arrived, self.timeout_s, f"the wait for {self.info_topic}"):
                raise BridgeError(
                    f"camera driver 'ros': no CameraInfo on {self.info_topic} within "
                    f"{self.timeout_s:g} s; give the plane's camera file, or camera_info_topic="
                )
        finally:
            listener.unsubscribe()
        return camera_model_from_info(got["msg"], f"topic {self.info_topic}", self._pixel_size_mm)

    # -- the camera contract ----------------------------------------------------------------

    def open(self) -> None:
        self.bridge.connect()

    def close(self) -> None:
        self._unsubscribe()
        self.bridge.close()

    def start(self) -> None:
        import roslibpy

        ros = self.bridge.connect()
        self._queue = FrameQueue(live=True)
        self._count, self._last_arrival = 0, time.monotonic()
        kind = COMPRESSED_TYPE if self.compressed else IMAGE_TYPE
        self._subscriber = roslibpy.Topic(ros, self.topic, kind, queue_length=0)
        self._subscriber.subscribe(guarded(self._on_image, self._fail))
        self._watching = threading.Event()
        self._watching.set()
        threading.Thread(target=self._watch, args=(self._watching,), daemon=True).start()

    def _watch(self, watching: threading.Event) -> None:
        """End the capture when the connection is lost, or when no frame at all has come
        within ``timeout_s`` of :meth:`start`, while it runs."""
        started = time.monotonic()
        while watching.is_set():
            time.sleep(POLL_S)
            if not watching.is_set():
                return
            if self.bridge.lost.is_set():
                self._fail(self.bridge.lost_error(f"the capture on {self.topic}"))
                return
            if self._count == 0 and time.monotonic() - started > self.timeout_s:
                self._fail(
                    CameraDeviceError(
                        f"camera driver 'ros': no frame on {self.topic} within "
                        f"{self.timeout_s:g} s of the start (does the camera publish? check with "
                        "ros2 topic hz)"
                    )
                )
                return

    def _on_image(self, msg: Mapping[str, Any]) -> None:
        where = f"camera driver 'ros' topic {self.topic}"
        image = decode_compressed(msg, where) if self.compressed else decode_raw_image(msg, where)
        self._last_arrival = time.monotonic()
        self._queue.put(Frame(image, self._count, now_s(), stamp_s(msg.get("header", {}))))
        self._count += 1

    def _fail(self, exc: BaseException) -> None:
        self._stop_watching()
        self._unsubscribe()
        self._queue.end(exc)

    def _stop_watching(self) -> None:
        watching = getattr(self, "_watching", None)
        if watching is not None:
            watching.clear()

    def frames(self) -> Iterator[Frame]:
        return self._queue.frames()

    def stop(self) -> None:
        """End the capture once the frames on the way have arrived: when none has come for
        ``settle_s`` (at most ``timeout_s`` after the motion)."""
        deadline = time.monotonic() + self.timeout_s
        while not self.bridge.lost.is_set() and time.monotonic() < deadline:
            if time.monotonic() - self._last_arrival >= self.settle_s:
                break
            time.sleep(0.01)
        if self._count == 0 and self._subscriber is not None:
            self._fail(
                CameraDeviceError(
                    f"camera driver 'ros': no frame on {self.topic} during the maneuver (does "
                    "the camera publish? check with ros2 topic hz)"
                )
            )
        elif self.bridge.lost.is_set():
            self._fail(self.bridge.lost_error(f"the capture on {self.topic}"))
        self._stop_watching()
        self._unsubscribe()
        self._queue.end()

    def abort(self) -> None:
        self._stop_watching()
        self._unsubscribe()
        self._queue.end()

    def _unsubscribe(self) -> None:
        subscriber, self._subscriber = self._subscriber, None
        if subscriber is not None and not self.bridge.lost.is_set():
            try:
                subscriber.unsubscribe()
            except Exception:  # noqa: BLE001 - the capture is over either way
                pass
