"""The three pose file formats of :mod:`rcmcal.tracking.poses`, one reader each, and
:func:`read_poses` over any of them.

Each reader returns a :class:`~rcmcal.tracking.poses.PoseSeries` (mm) and names the file and
the line (or frame) of anything malformed, in one line.
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from rcmcal.files import read_file_bytes
from rcmcal.tracking.pose_csv import numbers as _numbers
from rcmcal.tracking.pose_csv import read_csv_bytes
from rcmcal.tracking.pose_plus import read_plus_bytes
from rcmcal.tracking.poses import (
    CSV_EXTENSIONS,
    MATRIX_EXTENSIONS,
    MAX_POSES,
    OK_STATUSES,
    PLUS_EXTENSIONS,
    ChainedLabels,
    PoseSeries,
    RowLabels,
    TrackingError,
    check_all_rigid,
    check_rigid,
    relative_poses,
)

#: Largest pose file read (bytes): a CSV of 10^6 NDI rows is about 130 MB, so this holds the
#: :data:`~rcmcal.tracking.poses.MAX_POSES` of a CSV and keeps the file and its poses within
#: 1 GB. A larger file is refused from its size, before it is read.
MAX_FILE_BYTES = 256 * 1024 * 1024
#: Largest PLUS metafile header read (bytes): about 200,000 frames (55 minutes at 60 Hz).
#: ``pivot`` on 190,000 frames (63 MiB): 2.3 s of CPU and 420 MB vectorised; 4.6 s and 412 MB
#: for a file left to the line-by-line reader.
MAX_PLUS_BYTES = 64 * 1024 * 1024
_PLUS_FRAME = re.compile(rb"^[ \t]*Seq_Frame\d+_\w+?To([A-Z]\w*?)Transform(?:Status)?[ \t]*=", re.M)
_PLUS_TIME = re.compile(r"^Seq_Frame(\d+)_Timestamp$")


def _read_bytes(path: Path) -> bytes:
    """The bytes of a pose file (a PLUS metafile: its header, the pixel data after it left
    out, a byte-order mark dropped), through rcmcal's one bounded reader (regular files only).
    A file over :data:`MAX_FILE_BYTES` is refused from its size, before a byte is read."""
    plus = path.suffix.lower() in (".mha", ".mhd")
    try:
        size = os.stat(path).st_size
    except OSError:
        size = 0  # the reader names what is wrong
    if size > MAX_FILE_BYTES:
        raise TrackingError(
            f"pose file {path} is {size / 2**20:.0f} MiB, larger than "
            f"{MAX_FILE_BYTES // 2**20} MiB (about {MAX_POSES} poses): one pivot or maneuver at "
            "a time"
        )
    data = read_file_bytes(path, "pose file", TrackingError, MAX_FILE_BYTES)
    if plus:  # the header only; pixel data may follow
        data = data.split(b"ElementDataFile", 1)[0]
        if len(data) > MAX_PLUS_BYTES:
            raise TrackingError(
                f"PLUS file {path}: its header is {len(data) / 2**20:.0f} MiB, larger than "
                f"{MAX_PLUS_BYTES // 2**20} MiB (about 200,000 frames): one pivot or maneuver "
                "at a time (or export it as CSV)"
            )
    return data.removeprefix(b"\xef\xbb\xbf")


def _read_text(path: Path, data: bytes | None = None) -> str:
    """The UTF-8 text of a pose file (see :func:`_read_bytes`; ``data``: its bytes, read)."""
    data = _read_bytes(path) if data is None else data
    if path.suffix.lower() in (".mha", ".mhd"):
        transforms = data.count(b"ToTrackerTransform") - data.count(b"ToTrackerTransformStatus")
        if transforms > MAX_POSES:
            raise TrackingError(
                f"{path}: {transforms} transforms: more than {MAX_POSES} poses; one pivot or "
                "maneuver at a time"
            )
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        raise TrackingError(f"pose file {path} is not UTF-8 text (binary data?)") from None


def read_matrix_file(path: Path) -> PoseSeries:
    """One 4x4 matrix, four rows of four numbers (``#`` comments and blank lines ignored)."""
    rows = []
    for number, line in enumerate(_read_text(path).splitlines(), start=1):
        text = line.split("#", 1)[0]
        if not text.strip():
            continue
        values = _numbers(text, f"{path}: line {number}")
        if len(values) != 4:
            raise TrackingError(f"{path}: line {number}: expected 4 numbers, got {len(values)}")
        rows.append(values)
    if len(rows) != 4:
        raise TrackingError(f"{path}: expected 4 rows of a 4x4 matrix, got {len(rows)}")
    matrix = np.array(rows)
    check_rigid(matrix, str(path))
    return PoseSeries(matrix[None], np.array([np.nan]), (str(path),), 0)


def read_csv(path: Path) -> PoseSeries:
    """NDI Track's CSV export (see :mod:`rcmcal.tracking.poses` and
    :mod:`rcmcal.tracking.pose_csv`)."""
    return read_csv_bytes(_read_bytes(path), path)


def read_plus(path: Path, tool: str | None = None, reference: str | None = None) -> PoseSeries:
    """A PLUS sequence metafile's ``<Tool>ToTrackerTransform`` frames (see the module), or
    the ``<Tool>To<Frame>Transform`` of the one other frame a file without ``ToTracker``
    transforms names. With ``reference`` (a tool's name), the tool's poses in that tool's
    frame, as PLUS pivots: its ``<Tool>To<reference>Transform`` when the file carries them,
    else ``<reference>ToTracker^-1 <Tool>ToTracker`` at each frame where both are tracked."""
    data = _read_bytes(path)
    text = _read_text(path, data)  # the limits and the UTF-8 check
    if reference is None:
        return _read_plus_frame(path, data, text, tool, _plus_frame(path, data))
    if not re.fullmatch(r"[A-Za-z]\w*", reference):
        raise TrackingError(f"--reference-tool {reference!r}: not a PLUS tool name")
    if b"To" + reference.encode("ascii") + b"Transform" in data:
        return _read_plus_frame(path, data, text, tool, reference)
    frame = _read_plus_frame(path, data, text, reference, "Tracker")
    marker = _read_plus_frame(path, data, text, tool, "Tracker", exclude=reference)
    return relative_poses(marker, frame, f"{path}: {reference}")


def _plus_frame(path: Path, data: bytes) -> str:
    """``Tracker``, or the one other frame of a file without ``...ToTrackerTransform``."""
    if b"ToTrackerTransform" in data:
        return "Tracker"
    frames = sorted({m.decode("ascii") for m in _PLUS_FRAME.findall(data)})
    if len(frames) > 1:
        raise TrackingError(
            f"{path}: no ...ToTrackerTransform; transforms to {', '.join(frames)}: name the "
            "frame to pivot in (--reference-tool)"
        )
    return frames[0] if frames else "Tracker"


def _read_plus_frame(
    path: Path, data: bytes, text: str, tool: str | None, frame: str, exclude: str | None = None
) -> PoseSeries:
    """The ``<Tool>To<frame>Transform`` frames: vectorised (:mod:`rcmcal.tracking.pose_plus`),
    else line by line, naming the line. ``exclude``: a tool never chosen (the reference)."""
    target = b"To" + frame.encode("ascii") + b"Transform"
    transforms = data.count(target) - data.count(target + b"Status")
    if transforms > MAX_POSES:
        raise TrackingError(
            f"{path}: {transforms} transforms: more than {MAX_POSES} poses; one pivot or "
            "maneuver at a time"
        )

    def pick(where: Path, tools: list[str], chosen: str | None) -> str:
        others = [t for t in tools if t != exclude]
        if not others:
            raise TrackingError(
                f"{where}: no tool besides {exclude} (its tools: {', '.join(tools)})"
            )
        return _plus_tool(where, others, chosen)

    fast = read_plus_bytes(data, path, tool, pick, frame)
    if fast is not None:
        return fast
    key = re.compile(rf"^Seq_Frame(\d+)_(\w+?)To{frame}Transform(Status)?$")
    fields: dict[tuple[int, str, bool], tuple[str, int]] = {}
    stamps: dict[int, tuple[str, int]] = {}
    for number, line in enumerate(text.splitlines(), start=1):
        name, sep, value = line.partition("=")
        if not sep:
            continue
        name = name.strip()
        match = key.match(name)
        if match:
            fields[(int(match[1]), match[2], bool(match[3]))] = (value.strip(), number)
        elif _PLUS_TIME.match(name):
            stamps[int(_PLUS_TIME.match(name)[1])] = (value.strip(), number)
    tools = sorted({t for _, t, _ in fields})
    if not tools:
        raise TrackingError(f"{path}: no Seq_Frame####_<Tool>To{frame}Transform fields")
    tool = pick(path, tools, tool)
    frames = sorted(f for f, t, status in fields if t == tool and not status)
    matrices, times, lines, numbers, skipped = [], [], [], [], 0
    for number in frames:
        status = fields.get((number, tool, True), ("OK", 0))[0]
        if status.strip().lower() not in OK_STATUSES:
            skipped += 1
            continue
        value, line = fields[(number, tool, False)]
        where = f"{path}: line {line} (frame {number})"
        values = _numbers(value, where)
        if len(values) != 16:
            raise TrackingError(f"{where}: expected 16 numbers, got {len(values)}")
        matrices.append(np.array(values).reshape(4, 4))
        stamp = stamps.get(number)
        times.append(_numbers(stamp[0], f"{path}: line {stamp[1]}")[0] if stamp else math.nan)
        lines.append(line)
        numbers.append(number)
    if not matrices:
        raise TrackingError(f"{path}: no {tool} frame has status OK ({skipped} skipped)")
    labels = RowLabels(f"{path}: line ", np.array(lines), np.array(numbers, np.int64))
    check_all_rigid(np.array(matrices), labels)
    return PoseSeries(np.array(matrices), np.array(times), labels, skipped)


def _plus_tool(path: Path, tools: list[str], tool: str | None) -> str:
    if tool is not None:
        if tool not in tools:
            raise TrackingError(f"{path}: no tool {tool!r} (its tools: {', '.join(tools)})")
        return tool
    if len(tools) > 1:
        raise TrackingError(f"{path}: several tools ({', '.join(tools)}); name one (--tool-name)")
    return tools[0]


def read_poses(
    paths: Sequence[str | os.PathLike], tool: str | None = None, reference: str | None = None
) -> PoseSeries:
    """The poses of every path, in order: a folder of matrix files, a matrix file, a CSV
    export, a PLUS metafile (``tool``: which ``<Tool>ToTrackerTransform``, when it holds
    several; ``reference``: the tool whose frame the poses are given in, PLUS files only)."""
    parts: list[PoseSeries] = []
    for path in paths:
        p = Path(path)
        name = p.name.lower()
        if reference is not None and not (p.is_file() and name.endswith(PLUS_EXTENSIONS)):
            raise TrackingError(
                f"{p}: --reference-tool reads PLUS sequence files (.mha, .mhd) only, where "
                "each frame holds every tool's transform"
            )
        if p.is_dir():
            files = sorted(
                (f for f in p.iterdir() if f.suffix.lower() in MATRIX_EXTENSIONS and f.is_file()),
                key=_natural,
            )
            if not files:
                raise TrackingError(f"{p}: no pose files ({', '.join(MATRIX_EXTENSIONS)}) in it")
            if len(files) > MAX_POSES:
                raise TrackingError(f"{p}: {len(files)} pose files: more than {MAX_POSES} poses")
            parts += [read_matrix_file(f) for f in files]
        elif not p.is_file():
            raise TrackingError(f"{p}: no such pose file or folder")
        elif name.endswith(CSV_EXTENSIONS):
            parts.append(read_csv(p))
        elif name.endswith(PLUS_EXTENSIONS):
            parts.append(read_plus(p, tool, reference))
        elif name.endswith(MATRIX_EXTENSIONS):
            parts.append(read_matrix_file(p))
        else:
            raise TrackingError(
                f"{p}: not a pose file (a folder of 4x4 matrices, .txt/.4x4, .csv, .mha)"
            )
    return concatenate(parts)


def concatenate(parts: Sequence[PoseSeries]) -> PoseSeries:
    """One series of ``parts`` in order (skipped frames summed)."""
    if not parts:
        raise TrackingError("no poses given")
    total = sum(len(p) for p in parts)
    if total > MAX_POSES:
        raise TrackingError(f"{total} poses: more than {MAX_POSES} (one maneuver, one pivot)")
    if len(parts) == 1:
        return parts[0]
    if all(isinstance(p.labels, tuple) for p in parts):  # a folder's files: one label each
        labels: Sequence[str] = tuple(label for p in parts for label in p.labels)
    else:
        labels = ChainedLabels([p.labels for p in parts])
    return PoseSeries(
        np.concatenate([p.matrices.reshape(-1, 4, 4) for p in parts]),
        np.concatenate([p.times_s for p in parts]),
        labels,
        sum(p.skipped for p in parts),
    )


def _natural(path: Path) -> list:
    """Sort key: ``pose_2`` before ``pose_10``."""
    return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", path.name)]
