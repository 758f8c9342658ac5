"""``sensor_msgs/Image`` and ``CompressedImage`` to and from the arrays rcmcal measures.

Encodings read: ``mono8``, ``mono16``, ``8UC1``, ``16UC1``, ``bgr8``, ``rgb8``, ``bgra8``,
``rgba8`` and the 8-bit Bayer patterns (``bayer_rggb8``, ``bayer_bggr8``, ``bayer_gbrg8``,
``bayer_grbg8``, demosaiced to BGR as ``cv_bridge`` does). A ``CompressedImage`` is any format
OpenCV decodes (PNG, JPEG, ...), decoded through :func:`rcmcal.vision.frames.decode_image_bytes`'s
size guard. Arrays come out ``(H, W)`` gray or ``(H, W, 3)`` BGR, uint8 or uint16, as every
camera driver delivers them. Anything else is a :class:`RosMessageError` naming the topic.
"""

from __future__ import annotations

import base64
from collections.abc import Mapping
from typing import Any

import numpy as np

from rcmcal.errors import RcmcalError

#: Encodings of one channel, and their sample type.
_MONO = {"mono8": np.uint8, "8uc1": np.uint8, "mono16": np.uint16, "16uc1": np.uint16}
#: Colour encodings of 8-bit samples: channels, and the OpenCV conversion to BGR (None: as is).
_COLOUR = {
    "bgr8": (3, None),
    "rgb8": (3, "RGB2BGR"),
    "bgra8": (4, "BGRA2BGR"),
    "rgba8": (4, "RGBA2BGR"),
}
#: ROS Bayer patterns -> OpenCV's names for them (OpenCV counts from the second row).
_BAYER = {
    "bayer_rggb8": "BayerBG2BGR",
    "bayer_bggr8": "BayerRG2BGR",
    "bayer_gbrg8": "BayerGR2BGR",
    "bayer_grbg8": "BayerGB2BGR",
}
ENCODINGS = (*_MONO, *_COLOUR, *_BAYER)
#: Largest image accepted from a message, pixels (as :data:`rcmcal.vision.frames.MAX_IMAGE_PIXELS`).
MAX_PIXELS = 64 * 2**20


class RosMessageError(RcmcalError):
    """A message rcmcal cannot use (an unknown encoding, a short buffer, ...)."""


def message_bytes(data: Any) -> bytes:
    """The bytes of a ``uint8[]`` field: rosbridge's base64 text, a list, an array, bytes."""
    if isinstance(data, str):
        return base64.b64decode(data)
    if isinstance(data, (bytes, bytearray, memoryview)):
        return bytes(data)
    return np.asarray(data, dtype=np.uint8).tobytes()


def decode_raw_image(fields: Mapping[str, Any], where: str) -> np.ndarray:
    """The array of a ``sensor_msgs/Image`` (its fields as a mapping), ``where``: the topic."""
    import cv2

    encoding = str(fields.get("encoding", "")).strip()
    height, width = int(fields.get("height", 0)), int(fields.get("width", 0))
    key = encoding.lower()
    if key not in ENCODINGS:
        raise RosMessageError(
            f"{where}: image encoding {encoding!r} is not one rcmcal reads ({', '.join(ENCODINGS)})"
        )
    if not (0 < height and 0 < width and height * width <= MAX_PIXELS):
        raise RosMessageError(f"{where}: image of {width} x {height} px is empty or too large")
    dtype = np.dtype(_MONO.get(key, np.uint8))
    channels = _COLOUR.get(key, (1, None))[0]
    row = width * channels * dtype.itemsize
    step = int(fields.get("step", 0)) or row
    data = message_bytes(fields.get("data", b""))
    if step < row or len(data) < step * height:
        raise RosMessageError(
            f"{where}: image data holds {len(data)} bytes, {encoding} {width} x {height} "
            f"(step {step}) needs {step * height}"
        )
    rows = np.frombuffer(data, np.uint8, count=step * height).reshape(height, step)[:, :row]
    big = bool(fields.get("is_bigendian", 0))
    image = np.ascontiguousarray(rows).view(dtype.newbyteorder(">" if big else "<"))
    image = image.astype(dtype, copy=False).reshape(height, width, channels)
    if key in _BAYER:
        return cv2.cvtColor(image[:, :, 0], getattr(cv2, f"COLOR_{_BAYER[key]}"))
    if channels == 1:
        return np.ascontiguousarray(image[:, :, 0])
    conversion = _COLOUR[key][1]
    return cv2.cvtColor(image, getattr(cv2, f"COLOR_{conversion}")) if conversion else image


def decode_compressed(fields: Mapping[str, Any], where: str) -> np.ndarray:
    """The array of a ``sensor_msgs/CompressedImage`` (PNG, JPEG, ... as OpenCV decodes)."""
    from rcmcal.vision.frames import VisionInputError, decode_image_bytes

    data = message_bytes(fields.get("data", b""))
    try:
        image = decode_image_bytes(data, where)
    except VisionInputError as exc:
        raise RosMessageError(str(exc)) from None
    if image is None:
        raise RosMessageError(
            f"{where}: compressed image ({fields.get('format', '?')!r}, {len(data)} bytes) "
            "does not decode"
        )
    return image


def image_fields(image: np.ndarray) -> dict[str, Any]:
    """A frame as the fields of a ``sensor_msgs/Image`` (lossless: mono8, mono16 or bgr8)."""
    arr = np.ascontiguousarray(image)
    if arr.ndim == 2:
        encoding = "mono16" if arr.dtype == np.uint16 else "mono8"
    elif arr.ndim == 3 and arr.shape[2] == 3 and arr.dtype == np.uint8:
        encoding = "bgr8"
    else:
        raise RosMessageError(f"a frame of shape {arr.shape} ({arr.dtype}) is not an image")
    if arr.dtype not in (np.uint8, np.uint16):
        raise RosMessageError(f"a frame of {arr.dtype} samples is not an image")
    little = arr.astype(arr.dtype.newbyteorder("<"), copy=False)
    return {
        "height": int(arr.shape[0]),
        "width": int(arr.shape[1]),
        "encoding": encoding,
        "is_bigendian": 0,
        "step": int(arr.shape[1] * arr.itemsize * (arr.shape[2] if arr.ndim == 3 else 1)),
        "data": np.frombuffer(little.tobytes(), np.uint8),
    }


#: The session log's PNG: zlib level 1, Huffman coding only (no LZ77 match search), each row
#: filtered by its left neighbour (PNG's Sub filter, not libpng's per-row trial of all five).
#: Measured (``python benchmarks/log_cost.py --codecs``, docs/ros.md): a third to a half of
#: the CPU time of level 1 with libpng's filters (6.5 against 20.3 ms a 1000 x 750 simulator
#: frame), and smaller (4.5 against 4.9 bits a pixel); a camera's noise leaves LZ77 little to
#: find. PNG is lossless whatever the settings.
PNG_LEVEL = 1


def png_bytes(image: np.ndarray) -> np.ndarray:
    """A frame as PNG bytes (uint8 array; lossless, its own sample depth kept: mono8, mono16,
    bgr8 or bgra8; :data:`PNG_LEVEL`): the session log's ``CompressedImage``."""
    import cv2

    params = [
        cv2.IMWRITE_PNG_COMPRESSION, PNG_LEVEL,
        cv2.IMWRITE_PNG_STRATEGY, cv2.IMWRITE_PNG_STRATEGY_HUFFMAN_ONLY,
        cv2.IMWRITE_PNG_FILTER, cv2.IMWRITE_PNG_FILTER_SUB,
    ]  # fmt: skip
    array = np.ascontiguousarray(image)
    what = f"a frame of shape {array.shape} ({array.dtype})"
    if array.dtype not in (np.uint8, np.uint16) or array.size == 0:  # PNG would round it
        raise RosMessageError(f"{what} does not encode as PNG: not 8- or 16-bit samples")
    if array.ndim not in (2, 3) or (array.ndim == 3 and array.shape[2] not in (1, 3, 4)):
        raise RosMessageError(f"{what} does not encode as PNG: not an image")
    try:
        ok, encoded = cv2.imencode(".png", array, params)
    except cv2.error:
        ok = False
    if not ok:
        raise RosMessageError(f"{what} does not encode as PNG")
    return encoded.reshape(-1)


def stamp_s(header: Any) -> float | None:
    """A ``std_msgs/Header``'s stamp in s (a mapping from rosbridge or a bag's object)."""
    stamp = header.get("stamp") if isinstance(header, Mapping) else getattr(header, "stamp", None)
    if stamp is None:
        return None
    get = stamp.get if isinstance(stamp, Mapping) else lambda k, d=None: getattr(stamp, k, d)
    sec = get("sec", get("secs", 0))
    nanosec = get("nanosec", get("nsecs", 0))
    return float(sec) + float(nanosec) * 1e-9
