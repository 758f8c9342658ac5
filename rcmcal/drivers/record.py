"""Record a camera's frames into a folder that ``rcmcal evaluate`` reads.

Each frame is written as it arrives (the camera contract, :class:`~rcmcal.drivers.frames.
CameraDriver`), so only the frames not yet written are in memory. They go to a temporary
sibling folder first and are moved into place only when all of them are written, so an
interrupted or failed recording leaves nothing behind. ``frames.json`` beside them holds each
frame's timestamps. :func:`write_frames` writes frames already grabbed (an interrupted
maneuver's, read back from the rig's spool one at a time) the same way. :func:`capture_frames`
is the capture-and-abort loop itself, which ``record --format mcap`` (:mod:`rcmcal.ros.recording`)
shares.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable, Iterable
from pathlib import Path

import numpy as np

from rcmcal.documents import to_json_text
from rcmcal.drivers.frames import CameraDeviceError, CameraDriver, Frame
from rcmcal.errors import OutputError
from rcmcal.files import staged_folder

#: Frames one recording may hold at most (a 15 fps camera for about 18 minutes).
MAX_RECORD_FRAMES = 16384


def record(
    camera: CameraDriver,
    frames: int,
    output: str | os.PathLike,
    progress: Callable[[int, int], None] | None = None,
    describe: dict | None = None,
) -> dict:
    """Record the first ``frames`` frames of ``camera`` (opened and closed here) into ``output``.

    Args:
        frames: how many frames (1 to :data:`MAX_RECORD_FRAMES`).
        output: a folder that does not exist yet, or an empty one.
        progress: called as ``progress(done, total)`` after each frame.
        describe: extra keys for ``frames.json`` (driver name, options).
    Returns:
        The ``frames.json`` document.
    """
    if not 1 <= frames <= MAX_RECORD_FRAMES:
        raise CameraDeviceError(f"frames must lie between 1 and {MAX_RECORD_FRAMES}, got {frames}")
    target = Path(output)
    _check_target(target)
    camera.open()  # a camera that cannot open fails before anything is written
    try:
        with staged_folder(target) as staging:
            grabbed = _record_into(camera, frames, staging, progress)
            document = {**(describe or {}), "frames": grabbed}
            (staging / "frames.json").write_text(to_json_text(document), encoding="utf-8")
    finally:
        camera.close()
    return document


def write_frames(
    frames: Iterable[Frame], output: str | os.PathLike, describe: dict | None = None
) -> dict:
    """Write grabbed ``frames`` into ``output`` (absent or empty) as :func:`record` does:
    ``frame_0000.png`` ... and ``frames.json`` (``describe``'s keys and each frame's row),
    all or nothing. Returns the ``frames.json`` document."""
    target = Path(output)
    _check_target(target)
    with staged_folder(target) as staging:
        rows = [_write_frame(staging, index, frame) for index, frame in enumerate(frames)]
        document = {**(describe or {}), "frames": rows}
        (staging / "frames.json").write_text(to_json_text(document), encoding="utf-8")
    return document


def _write_frame(folder: Path, index: int, frame: Frame) -> dict:
    """Write one frame as ``frame_NNNN.png``; its ``frames.json`` row."""
    import cv2

    _check_image(frame, index)
    name = folder / f"frame_{index:04d}.png"
    if not cv2.imwrite(str(name), np.ascontiguousarray(frame.image)):
        raise OutputError(f"cannot write {name}")
    return {**frame.metadata(), "index": index, "file": name.name}


def _check_image(frame: Frame, index: int) -> None:
    """Refuse a frame that is not an image (a plugin's bug): not an array, empty, not gray or
    BGR, not numbers, or with NaN or infinite pixels (which a PNG would silently clip)."""
    image = getattr(frame, "image", None)
    why = None
    if not isinstance(image, np.ndarray):
        why = f"a {type(image).__name__}, not an array"
    elif image.ndim not in (2, 3) or (image.ndim == 3 and image.shape[2] not in (1, 3, 4)):
        why = f"shape {image.shape}, not (H, W) gray or (H, W, 3) BGR"
    elif image.size == 0:
        why = "empty"
    elif image.dtype.kind not in "uif":
        why = f"{image.dtype} pixels, not numbers"
    elif image.dtype.kind == "f" and not np.isfinite(image).all():
        why = f"{image.dtype} pixels with NaN or infinite values"
    if why:
        raise CameraDeviceError(
            f"camera frame {index} is not an image: {why} (a Frame holds uint8 or uint16 pixels)"
        )


def _record_into(
    camera: CameraDriver,
    frames: int,
    folder: Path,
    progress: Callable[[int, int], None] | None,
) -> list[dict]:
    """Write the frames of the opened ``camera`` one by one as they arrive (only their metadata
    stays in memory)."""

    def write(index: int, frame: Frame) -> dict:
        return _write_frame(folder, index, frame)

    return capture_frames(camera, frames, write, progress)


def capture_frames(
    camera: CameraDriver,
    frames: int,
    keep: Callable[[int, Frame], dict],
    progress: Callable[[int, int], None] | None = None,
) -> list[dict]:
    """The capture loop of every recording: start the opened ``camera``, hand its first
    ``frames`` frames to ``keep(index, frame)`` as they arrive (each frame is then dropped;
    ``keep`` returns its row), call ``progress(done, frames)`` after each, and stop it.

    Any failure (``keep``'s, the camera's, an interrupt) aborts the camera and is raised: the
    first failure is the one reported, never one of the abort. Returns the rows, in order.

    Raises:
        CameraDeviceError: the camera stopped before ``frames`` frames.
    """
    rows: list[dict] = []
    camera.start()
    try:
        for frame in camera.frames():
            rows.append(keep(len(rows), frame))
            if progress:
                progress(len(rows), frames)
            if len(rows) == frames:
                break
    except BaseException:
        with contextlib.suppress(Exception):  # the first failure is the one reported
            camera.abort()
        raise
    camera.stop()
    if len(rows) < frames:
        raise CameraDeviceError(f"the camera stopped after {len(rows)} of {frames} frames")
    return rows


def _check_target(target: Path) -> None:
    if target.exists() and not target.is_dir():
        raise OutputError(f"output {target} exists and is not a folder")
    if target.is_dir() and any(target.iterdir()):
        raise OutputError(f"output folder {target} is not empty; give a new or empty folder")
