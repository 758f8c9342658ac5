"""The ``ros`` camera driver's time per frame: rosbridge JSON (base64 ``sensor_msgs/Image``, or a
PNG ``CompressedImage``) over a loopback WebSocket, decoded into frames. Prints one JSON
document.

Run: ``python benchmarks/ros_camera.py [--frames 30]``. A small server on 127.0.0.1 (port 0)
publishes the same pre-encoded frame ``--frames`` times as fast as it can once the driver
subscribes; the time per frame is from ``start()`` until the driver's ``frames()`` has
delivered the last one, divided by the count (the server's own JSON encoding is done before
the clock starts). Frames are the simulator's needle images at each size.
"""

from __future__ import annotations

import argparse
import asyncio
import base64
import json
import platform
import threading
import time
from typing import Any

import cv2
import numpy as np

from rcmcal.ros.camera import RosCamera

SIZES = ((640, 480), (2000, 1500), (4024, 3036))


def needle_image(width: int, height: int) -> np.ndarray:
    image = np.full((height, width), 180, np.uint8)
    cv2.line(
        image, (width // 4, height // 2), (3 * width // 4, height // 3), 30, max(2, width // 200)
    )
    noise = np.random.default_rng(0).integers(0, 12, image.shape, dtype=np.uint8)
    return cv2.add(image, noise)


def message(image: np.ndarray, compressed: bool, topic: str) -> str:
    header = {"stamp": {"sec": 1, "nanosec": 0}, "frame_id": "cam"}
    if compressed:
        data = cv2.imencode(".png", image, [cv2.IMWRITE_PNG_COMPRESSION, 1])[1].tobytes()
        msg = {"header": header, "format": "png", "data": base64.b64encode(data).decode()}
    else:
        h, w = image.shape
        msg = {
            "header": header,
            "height": h,
            "width": w,
            "encoding": "mono8",
            "is_bigendian": 0,
            "step": w,
            "data": base64.b64encode(image.tobytes()).decode(),
        }
    return json.dumps({"op": "publish", "topic": topic, "msg": msg})


class Server:
    """Publishes ``text`` ``count`` times to whoever subscribes to ``topic``."""

    def __init__(self, text: str, count: int, topic: str) -> None:
        self.text, self.count, self.topic = text, count, topic
        self.ready, self.port = threading.Event(), 0
        threading.Thread(target=lambda: asyncio.run(self._serve()), daemon=True).start()
        self.ready.wait(10)

    async def _serve(self) -> None:
        from websockets.asyncio.server import serve

        self._stop = asyncio.Event()
        async with serve(self._client, "127.0.0.1", 0, max_size=None, compression=None) as server:
            self.port = server.sockets[0].getsockname()[1]
            self.loop = asyncio.get_running_loop()
            self.ready.set()
            await self._stop.wait()

    async def _client(self, ws: Any) -> None:
        async for raw in ws:
            if json.loads(raw).get("op") == "subscribe" and json.loads(raw)["topic"] == self.topic:
                for _ in range(self.count):
                    await ws.send(self.text)

    def close(self) -> None:
        self.loop.call_soon_threadsafe(self._stop.set)


def measure(width: int, height: int, compressed: bool, count: int) -> dict:
    topic = "/cam_xz/image_raw" + ("/compressed" if compressed else "")
    text = message(needle_image(width, height), compressed, topic)
    server = Server(text, count, topic)
    camera = RosCamera(
        "xz",
        url=f"ws://127.0.0.1:{server.port}",
        topic=topic,
        camera_info_topic="",
        pixel_size_mm=0.1,
        settle_s=0.3,
    )
    camera.open()
    try:
        start = time.perf_counter()
        camera.start()
        frames = camera.frames()
        received = 0
        for _ in frames:
            received += 1
            if received == count:
                last = time.perf_counter()
                camera.stop()
                break
    finally:
        camera.close()
        server.close()
    return {
        "size": f"{width}x{height}",
        "message": "CompressedImage png" if compressed else "Image mono8",
        "message_mb": round(len(text) / 1e6, 2),
        "frames": received,
        "ms_per_frame": round((last - start) / count * 1e3, 2),
    }


def reference_s() -> float:
    """The time of ``sum(range(10**7))``: about 0.2 s on an idle core; a shared machine's
    load shows here, and scales every other number alike."""
    start = time.perf_counter()
    sum(range(10**7))
    return round(time.perf_counter() - start, 3)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--frames", type=int, default=30)
    args = parser.parse_args()
    before = reference_s()
    rows = [measure(w, h, c, args.frames) for w, h in SIZES for c in (False, True)]
    document = {
        "machine": platform.node(),
        "python": platform.python_version(),
        "reference_s": [before, reference_s()],
        "results": rows,
    }
    print(json.dumps(document, indent=1))


if __name__ == "__main__":
    main()
