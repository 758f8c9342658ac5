"""Checks before work: what a command would otherwise find only after a calibration's last
maneuver, or after its banner. Each raises one line (exit code 2) and writes nothing.

- :func:`check_writable`: every output (a file's folder, or a folder output's nearest existing
  parent) is a folder this process may create files in (:func:`rcmcal.files.unwritable_reason`),
  on a file system with at least :data:`MIN_FREE_BYTES` free (:func:`full_reason`).
- :func:`check_camera_sizes`: each opened plane camera that tells its frame size
  (``frame_size``, optional on a :class:`~rcmcal.drivers.frames.CameraDriver`) delivers the
  size its camera file was calibrated for.
- :func:`check_frame_size`: the first frame of a recorded folder (its header, not its pixels)
  has the camera file's size.

The scheduler of ``rcmcal study --scheduler`` is checked by
:func:`rcmcal.study.executor.probe_scheduler` (a Dask handshake with a timeout).
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from rcmcal.contracts import complete
from rcmcal.errors import OutputError
from rcmcal.files import open_regular_file, output_target, unwritable_reason

if TYPE_CHECKING:
    from rcmcal.drivers.rig_session import RigMeasurement

#: Fewest bytes free on an output's file system (an HTML report with its figures is ~1 MB).
MIN_FREE_BYTES = 1 << 20
#: Bytes of an image file read to find its size in the header.
HEADER_BYTES = 1 << 16


def check_writable(outputs: Iterable[tuple[str, str | os.PathLike | None]]) -> None:
    """Refuse, naming the flag, an output that could not be written.

    Args:
        outputs: ``(flag, path)`` pairs, e.g. ``("-o", "arm.urdf")``; a None path is skipped.
            A path that exists as a folder is checked as a folder output (its own files).

    Raises:
        OutputError: the folder it would be written in is not a folder, or cannot hold a new
            file (read-only, no permission, full).
    """
    for flag, path in outputs:
        if path is None or str(path) == "":
            continue
        target = Path(os.path.expanduser(os.fspath(path)))
        if target.is_dir():  # a folder output (simulate, record, study): its own files
            reason = unwritable_reason(target) or full_reason(target)
        else:
            try:
                leads_to = output_target(target)
            except OutputError as exc:
                raise OutputError(f"{flag} {exc}") from None
            if leads_to.in_place:
                reason = None if os.access(leads_to.path, os.W_OK) else "not writable"
            else:
                reason = unwritable_reason(leads_to.path.parent)
                reason = reason or full_reason(leads_to.path.parent)
        if reason:
            raise OutputError(f"{flag} {path}: {reason}; nothing was run")


def full_reason(folder: str | os.PathLike) -> str | None:
    """Why the file system of ``folder`` (or of its nearest existing parent) cannot take an
    output: less than :data:`MIN_FREE_BYTES` free to this process. An empty file can still be
    made on a full file system, so :func:`~rcmcal.files.unwritable_reason` alone passes it, and
    the write would fail after the work."""
    path = Path(os.path.abspath(folder))
    while not path.exists() and path != path.parent:
        path = path.parent
    try:
        fs = os.statvfs(path)
    except (OSError, AttributeError):  # no statvfs (Windows) or gone: the write will tell
        return None
    free = fs.f_bavail * fs.f_frsize
    if free < MIN_FREE_BYTES:
        return (
            f"its file system is full ({free} bytes free, at least {MIN_FREE_BYTES // 2**20} MiB "
            "needed)"
        )
    return None


def check_camera_sizes(rig: RigMeasurement | Any) -> None:
    """Each opened plane camera that reports ``frame_size`` (width, height, px) matches its
    camera file's image size; a camera that does not report it is checked on its frames.

    Raises:
        CameraDeviceError: a size differs (naming the plane, the camera and the file).
    """
    from rcmcal.drivers.frames import CameraDeviceError

    for plane, camera in getattr(rig, "plane_cameras", {}).items():  # a tracker: none
        model = camera.camera_model
        size = _frame_size(camera.driver)
        if model is None or size is None or camera.camera_file is None:
            continue
        if size != (model.width, model.height):
            label = camera.label or type(camera.driver).__name__
            raise CameraDeviceError(
                f"plane {plane}: camera {label} delivers {size[0]}x{size[1]} px frames, but its "
                f"camera file {camera.camera_file} is for {model.width}x{model.height} px; give "
                "the camera file of this camera at this resolution"
            )


def connect_robot(rig: RigMeasurement | Any) -> None:
    """Connect a robot driver that can connect ahead of its first move (``connect()``, e.g.
    the ``ros`` driver's rosbridge), so that a bridge that is not there is one line before
    the banner."""
    driver = getattr(rig, "robot_driver", None)  # a tracker source has none
    connect = None if driver is None else complete(driver, "robot driver").connect
    if callable(connect):
        connect()


def _frame_size(driver: Any) -> tuple[int, int] | None:
    """A driver's ``frame_size`` as two positive ints, or None (not reported or not sane)."""
    size = complete(driver, "camera driver").frame_size
    try:
        width, height = (int(v) for v in size)
    except (TypeError, ValueError):
        return None
    return (width, height) if width > 0 and height > 0 else None


def check_frame_size(folder: str | os.PathLike, camera: Any, camera_file: str | None) -> None:
    """The first image of ``folder`` (by :func:`~rcmcal.vision.frames.list_frames`' order)
    has the size of ``camera`` (a camera model, or None: nothing to check), read from its
    header. A file whose header does not tell is left to the evaluation.

    Raises:
        VisionInputError: the sizes differ, or the folder holds no frames.
    """
    from rcmcal.vision.frames import VisionInputError, header_size, list_frames

    if camera is None:
        return
    first = list_frames(folder)[0]
    try:  # a regular file only, never blocking (a FIFO swapped in after the listing)
        fd = open_regular_file(first, "frame", VisionInputError)
        try:
            size = header_size(os.read(fd, HEADER_BYTES))
        finally:
            os.close(fd)
    except OSError:
        return  # the evaluation names an unreadable file
    if size is not None and size != (camera.width, camera.height):
        raise VisionInputError(
            f"{first.name} is {size[0]}x{size[1]} but the camera file {camera_file} is for "
            f"{camera.width}x{camera.height} images; nothing was measured"
        )


def passed() -> None:
    """Every check passed and the work begins: warnings held so far print now, later ones at
    once (:func:`rcmcal.cli.chatter.release`)."""
    from rcmcal.cli.chatter import release

    release()
