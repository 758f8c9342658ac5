"""Frame files: listing a recorded maneuver and decoding its images safely.

Decoding is guarded at the edge: the image size is read from the file header before any pixel
is decoded (a 30000 x 30000 PNG of a few hundred kilobytes would otherwise become gigabytes),
and the C libraries' own messages (libpng, libjpeg, OpenCV's log) are kept off stderr, so a
corrupt file is one line from the caller, not a screenful of library warnings.

Only what the segmenter needs is decoded (its ``image_need``, :data:`IMAGE_NEEDS`): ``"grey"``
asks the decoder for luma alone (a colour JPEG's Y plane: no chroma transform, no colour
conversion, no copy), ``"colour"`` for BGR, ``"stored"`` for what the file holds. Decoding
threads run at once: the stderr guard is shared, not a lock held over the decode.
"""

from __future__ import annotations

import os
import re
import threading
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from rcmcal.contracts import complete
from rcmcal.errors import RcmcalError

#: File extensions read as frames (case-insensitive); everything else in the folder is ignored.
IMAGE_EXTENSIONS = (
    ".png",
    ".jpg",
    ".jpeg",
    ".jpe",
    ".tif",
    ".tiff",
    ".bmp",
    ".dib",
    ".webp",
    ".pgm",
    ".ppm",
    ".pbm",
    ".pnm",
    ".jp2",
)
#: Largest frame decoded, pixels (64 Mpx: five times the paper's 12-MP camera).
MAX_IMAGE_PIXELS = 64 * 2**20
#: Largest frame file read, bytes.
MAX_FILE_BYTES = 1 << 30

#: What a segmenter may ask the frame reader for (its ``image_need`` attribute).
IMAGE_NEEDS = ("grey", "colour", "stored")

#: Guards the shared stderr redirection's count; never held while decoding.
_QUIET_LOCK = threading.Lock()
_QUIET: dict = {"users": 0, "saved": None}


class VisionInputError(RcmcalError):
    """Frames or settings that cannot be evaluated (empty folder, mixed sizes, ...)."""


def _natural_key(path: Path) -> list:
    return [int(tok) if tok.isdigit() else tok.lower() for tok in re.split(r"(\d+)", path.name)]


def list_frames(folder: str | os.PathLike) -> list[Path]:
    """Image files of ``folder`` in file-name order (numbers compared as numbers)."""
    root = Path(folder)
    if not root.exists():
        raise VisionInputError(f"frames folder {root} does not exist")
    if not root.is_dir():
        raise VisionInputError(f"{root} is not a folder (give the folder holding the frames)")
    files = [p for p in root.iterdir() if p.is_file() and p.suffix.lower() in IMAGE_EXTENSIONS]
    if not files:
        raise VisionInputError(
            f"no image files in {root} (looked for {', '.join(IMAGE_EXTENSIONS[:6])}, ...)"
        )
    return sorted(files, key=_natural_key)


def image_need(segmenter: object) -> str:
    """The image a segmenter asks for: its ``image_need`` (one of :data:`IMAGE_NEEDS`), else
    ``"stored"`` (the file's own channels)."""
    need = complete(segmenter, "segmenter").image_need
    if need not in IMAGE_NEEDS:
        raise VisionInputError(
            f"segmenter image_need must be one of {', '.join(IMAGE_NEEDS)}, got {need!r}"
        )
    return need


def as_needed(image: np.ndarray, need: str) -> np.ndarray:
    """An in-memory frame as a segmenter needing ``need`` gets it from a file (BGR -> luma
    with the JPEG weights for ``"grey"``, grey -> BGR for ``"colour"``), so frames in memory
    and frames read from files are measured alike."""
    import cv2

    arr = np.asarray(image)
    if arr.ndim == 3 and arr.shape[2] == 4:
        arr = arr[:, :, :3]
    if need == "grey" and arr.ndim == 3 and arr.shape[2] == 3:
        if arr.dtype in (np.uint8, np.uint16, np.float32):
            return cv2.cvtColor(np.ascontiguousarray(arr), cv2.COLOR_BGR2GRAY)
        return arr @ np.array([0.114, 0.587, 0.299])
    if arr.ndim == 3 and arr.shape[2] == 1:
        arr = arr[:, :, 0]
    if need == "colour" and arr.ndim == 2 and arr.dtype in (np.uint8, np.uint16, np.float32):
        return cv2.cvtColor(arr, cv2.COLOR_GRAY2BGR)
    return arr


@contextmanager
def quiet_stderr() -> Iterator[None]:
    """Send what C libraries write to file descriptor 2 to the null device meanwhile.

    The descriptor is process-wide, so the redirection is shared: the first thread in
    redirects, the last one out restores, and threads decode at once (nothing is held while
    they decode). Python's own ``sys.stderr`` is flushed first so nothing of ours is lost.
    """
    with _QUIET_LOCK:
        if _QUIET["users"] == 0:
            _QUIET["saved"] = _redirect_stderr()
        _QUIET["users"] += 1
    try:
        yield
    finally:
        with _QUIET_LOCK:
            _QUIET["users"] -= 1
            if _QUIET["users"] == 0 and _QUIET["saved"] is not None:
                os.dup2(_QUIET["saved"], 2)
                os.close(_QUIET["saved"])
                _QUIET["saved"] = None


def _redirect_stderr() -> int | None:
    """Point descriptor 2 at the null device; the saved descriptor (None: there was none)."""
    import sys

    try:
        sys.stderr.flush()
    except (OSError, ValueError):
        pass
    try:
        saved = os.dup(2)
    except OSError:  # no descriptor 2 (a daemon): nothing to protect
        return None
    sink = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(sink, 2)
    finally:
        os.close(sink)
    return saved


def header_size(data: bytes) -> tuple[int, int] | None:
    """(width, height) from an image file's header, without decoding pixels; None if unknown.

    Raises :class:`VisionInputError` for a header that declares a decompression bomb.
    """
    import io

    try:
        from PIL import Image
    except ImportError:  # Pillow comes with matplotlib; without it, OpenCV's own limit applies
        return None
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            with Image.open(io.BytesIO(data)) as im:
                return int(im.size[0]), int(im.size[1])
    except Image.DecompressionBombError as exc:
        pixels = re.search(r"\((\d+) pixels\)", str(exc))
        count = f"{int(pixels.group(1))} px" if pixels else "too many pixels"
        raise VisionInputError(
            f"image too large ({count}, more than the {MAX_IMAGE_PIXELS // 2**20} Mpx limit); "
            "not decoded"
        ) from None
    except Exception:  # noqa: BLE001 - any parse failure: Pillow does not know it, OpenCV decides
        return None


def _check_pixels(size: tuple[int, int] | None, name: str) -> None:
    if size is None:
        return
    w, h = size
    if w * h > MAX_IMAGE_PIXELS:
        raise VisionInputError(
            f"{name}: image of {w} x {h} px is larger than the {MAX_IMAGE_PIXELS // 2**20} Mpx "
            "limit; not decoded"
        )


def _read_flags(need: str) -> int:
    """OpenCV's read flags for a need (8 or 16 bits kept either way)."""
    import cv2

    if need == "grey":
        return cv2.IMREAD_GRAYSCALE | cv2.IMREAD_ANYDEPTH
    if need == "colour":
        return cv2.IMREAD_COLOR | cv2.IMREAD_ANYDEPTH
    return cv2.IMREAD_UNCHANGED


def decode_image_bytes(
    data: bytes | np.ndarray, name: str = "image", need: str = "stored"
) -> np.ndarray | None:
    """Decode encoded image bytes (8/16-bit) as ``need`` asks (:data:`IMAGE_NEEDS`: luma
    only, BGR, or grey or BGR as stored); None when corrupt.

    Raises :class:`VisionInputError` when the header declares more than
    :data:`MAX_IMAGE_PIXELS` pixels (checked before decoding).
    """
    import cv2

    buf = np.frombuffer(data, np.uint8) if isinstance(data, (bytes, bytearray)) else data
    if buf.size == 0:
        return None
    try:
        size = header_size(buf.tobytes())
    except VisionInputError as exc:
        raise VisionInputError(f"{name}: {exc}") from None
    _check_pixels(size, name)
    with quiet_stderr():
        try:
            image = cv2.imdecode(buf, _read_flags(need))
        except cv2.error:
            return None
    if image is None or image.ndim not in (2, 3) or image.size == 0:
        return None
    if image.ndim == 3 and image.shape[2] == 4:
        image = image[:, :, :3]
    elif image.ndim == 3 and image.shape[2] == 1:
        image = image[:, :, 0]
    elif image.ndim == 3 and image.shape[2] != 3:
        return None
    if np.issubdtype(image.dtype, np.floating) and not np.all(np.isfinite(image)):
        return None  # NaN or infinite samples (float TIFF, EXR): not a frame
    _check_pixels((image.shape[1], image.shape[0]), name)
    return image


def read_frame(path: str | os.PathLike, need: str = "stored") -> np.ndarray | None:
    """Decode an image file (8/16-bit; ``need``: luma only, BGR, or as stored, see
    :data:`IMAGE_NEEDS`); ``None`` when unreadable.

    Raises :class:`VisionInputError` for a file or image beyond the size limits.
    """
    p = Path(path)
    try:
        if p.stat().st_size > MAX_FILE_BYTES:
            raise VisionInputError(f"{p}: file larger than {MAX_FILE_BYTES >> 20} MB; not read")
        data = np.fromfile(str(p), dtype=np.uint8)
    except OSError:
        return None
    return decode_image_bytes(data, str(p), need)
