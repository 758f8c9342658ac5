"""The three pose file formats of :mod:`rcmcal.tracking.poses`, one reader each, and
:func:`read_poses` over any of them.

Each reader returns a :class:`~rcmcal.tracking.poses.PoseSeries` (mm) and names the file and
the line (or frame) of anything malformed, in one line.
"""

from __future__ import annotations

import csv
import io
import math
import os
import re
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from rcmcal.files import read_file_bytes
from rcmcal.tracking.poses import (
    CSV_EXTENSIONS,
    MATRIX_EXTENSIONS,
    MAX_POSES,
    OK_STATUSES,
    PLUS_EXTENSIONS,
    PoseSeries,
    TrackingError,
    check_all_rigid,
    check_rigid,
    quaternion_matrix,
)

#: Largest pose file read (bytes): a PLUS header, a CSV of a long recording.
MAX_FILE_BYTES = 512 * 1024 * 1024
_TIME_COLUMNS = ("timestamp", "time", "time_s", "time (s)", "system time", "host time")
_STATUS_COLUMNS = ("state", "status", "transformstatus")
_QUATERNION = (("q0", "qw"), ("qx",), ("qy",), ("qz",))
_TRANSLATION = (("tx", "x"), ("ty", "y"), ("tz", "z"))
_PLUS_KEY = re.compile(r"^Seq_Frame(\d+)_(\w+?)ToTrackerTransform(Status)?$")
_PLUS_TIME = re.compile(r"^Seq_Frame(\d+)_Timestamp$")


def _read_text(path: Path) -> str:
    """The text of a pose file (a PLUS metafile: its header, the pixel data after it left out),
    through rcmcal's one bounded reader (regular files only, UTF-8)."""
    data = read_file_bytes(path, "pose file", TrackingError, MAX_FILE_BYTES)
    if path.suffix.lower() in (".mha", ".mhd"):  # the header only; pixel data may follow
        data = data.split(b"ElementDataFile", 1)[0]
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise TrackingError(f"pose file {path} is not UTF-8 text (binary data?)") from None


def _numbers(text: str, where: str) -> list[float]:
    try:
        values = [float(v) for v in text.replace(",", " ").replace(";", " ").split()]
    except ValueError:
        raise TrackingError(f"{where}: expected numbers, got {text.strip()[:40]!r}") from None
    if not all(math.isfinite(v) for v in values):
        raise TrackingError(f"{where}: holds NaN or infinite values")
    return values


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


def _column(header: list[str], names: tuple[str, ...]) -> int | None:
    for name in names:
        if name in header:
            return header.index(name)
    return None


def _csv_columns(header: list[str], path: Path) -> dict[str, int | None] | None:
    """Column indices of a header row (None: the row is data, not a header)."""
    lowered = [h.strip().lower() for h in header]
    translation = [_column(lowered, names) for names in _TRANSLATION]
    quaternion = [_column(lowered, names) for names in _QUATERNION]
    if all(i is None for i in translation + quaternion):
        return None
    if any(i is None for i in translation + quaternion):
        raise TrackingError(
            f"{path}: line 1: the header must name Tx, Ty, Tz and Q0 (or Qw), Qx, Qy, Qz"
        )
    columns: dict[str, int | None] = {f"t{i}": c for i, c in enumerate(translation)}
    columns.update({f"q{i}": c for i, c in enumerate(quaternion)})
    columns["time"] = _column(lowered, _TIME_COLUMNS)
    columns["status"] = _column(lowered, _STATUS_COLUMNS)
    return columns


#: Columns of a CSV without a header: time_s, tx, ty, tz, qw, qx, qy, qz.
_PLAIN = {"time": 0, "t0": 1, "t1": 2, "t2": 3, "q0": 4, "q1": 5, "q2": 6, "q3": 7, "status": None}


def read_csv(path: Path) -> PoseSeries:
    """NDI Track's CSV export (see :mod:`rcmcal.tracking.poses`)."""
    rows = list(csv.reader(io.StringIO(_read_text(path))))
    if not rows:
        raise TrackingError(f"{path}: empty CSV file")
    columns = _csv_columns(rows[0], path)
    start = 1 if columns is not None else 0
    columns = columns or _PLAIN
    matrices, times, labels, skipped = [], [], [], 0
    for number, row in enumerate(rows[start:], start=start + 1):
        if not any(cell.strip() for cell in row):
            continue
        where = f"{path}: line {number}"
        pose = _csv_pose(row, columns, where)
        if pose is None:
            skipped += 1
            continue
        matrices.append(pose[0])
        times.append(pose[1])
        labels.append(where.replace(": line ", ":"))
    if not matrices:
        raise TrackingError(f"{path}: no tracked poses ({skipped} rows not tracked)")
    return PoseSeries(np.array(matrices), np.array(times), tuple(labels), skipped)


def _csv_pose(
    row: list[str], columns: dict[str, int | None], where: str
) -> tuple[np.ndarray, float] | None:
    """A row's pose and time (NaN: none), or None for a row that is not tracked."""
    needed = max(i for i in columns.values() if i is not None)
    if len(row) <= needed:
        raise TrackingError(f"{where}: expected at least {needed + 1} columns, got {len(row)}")
    status = columns["status"]
    if status is not None and row[status].strip().lower() not in OK_STATUSES:
        return None
    cells = [row[columns[k]].strip() for k in ("t0", "t1", "t2", "q0", "q1", "q2", "q3")]
    if any(c.lower() in ("", "nan", "missing") for c in cells):
        return None
    values = _numbers(",".join(cells), where)
    time = math.nan
    if columns["time"] is not None and row[columns["time"]].strip():
        time = _numbers(row[columns["time"]], where)[0]
    return quaternion_matrix(values[3:], values[:3], where), time


def read_plus(path: Path, tool: str | None = None) -> PoseSeries:
    """A PLUS sequence metafile's ``<Tool>ToTrackerTransform`` frames (see the module)."""
    fields: dict[tuple[int, str, bool], tuple[str, int]] = {}
    stamps: dict[int, tuple[str, int]] = {}
    for number, line in enumerate(_read_text(path).splitlines(), start=1):
        key, sep, value = line.partition("=")
        if not sep:
            continue
        key = key.strip()
        match = _PLUS_KEY.match(key)
        if match:
            fields[(int(match[1]), match[2], bool(match[3]))] = (value.strip(), number)
        elif _PLUS_TIME.match(key):
            stamps[int(_PLUS_TIME.match(key)[1])] = (value.strip(), number)
    tools = sorted({t for _, t, _ in fields})
    if not tools:
        raise TrackingError(f"{path}: no Seq_Frame####_<Tool>ToTrackerTransform fields")
    tool = _plus_tool(path, tools, tool)
    frames = sorted(f for f, t, status in fields if t == tool and not status)
    matrices, times, labels, skipped = [], [], [], 0
    for frame in frames:
        status = fields.get((frame, tool, True), ("OK", 0))[0]
        if status.strip().lower() not in OK_STATUSES:
            skipped += 1
            continue
        text, number = fields[(frame, tool, False)]
        where = f"{path}: line {number} (frame {frame})"
        values = _numbers(text, where)
        if len(values) != 16:
            raise TrackingError(f"{where}: expected 16 numbers, got {len(values)}")
        matrices.append(np.array(values).reshape(4, 4))
        stamp = stamps.get(frame)
        times.append(_numbers(stamp[0], f"{path}: line {stamp[1]}")[0] if stamp else math.nan)
        labels.append(where)
    if not matrices:
        raise TrackingError(f"{path}: no {tool} frame has status OK ({skipped} skipped)")
    check_all_rigid(np.array(matrices), labels)
    return PoseSeries(np.array(matrices), np.array(times), tuple(labels), skipped)


def _plus_tool(path: Path, tools: list[str], tool: str | None) -> str:
    if tool is not None:
        if tool not in tools:
            raise TrackingError(f"{path}: no tool {tool!r} (its tools: {', '.join(tools)})")
        return tool
    if len(tools) > 1:
        raise TrackingError(f"{path}: several tools ({', '.join(tools)}); name one (--tool-name)")
    return tools[0]


def read_poses(paths: Sequence[str | os.PathLike], tool: str | None = None) -> PoseSeries:
    """The poses of every path, in order: a folder of matrix files, a matrix file, a CSV
    export, a PLUS metafile (``tool``: which ``<Tool>ToTrackerTransform``, when it holds
    several)."""
    parts: list[PoseSeries] = []
    for path in paths:
        p = Path(path)
        name = p.name.lower()
        if p.is_dir():
            files = sorted(
                (f for f in p.iterdir() if f.suffix.lower() in MATRIX_EXTENSIONS and f.is_file()),
                key=_natural,
            )
            if not files:
                raise TrackingError(f"{p}: no pose files ({', '.join(MATRIX_EXTENSIONS)}) in it")
            parts += [read_matrix_file(f) for f in files]
        elif not p.is_file():
            raise TrackingError(f"{p}: no such pose file or folder")
        elif name.endswith(CSV_EXTENSIONS):
            parts.append(read_csv(p))
        elif name.endswith(PLUS_EXTENSIONS):
            parts.append(read_plus(p, tool))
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
    return PoseSeries(
        np.concatenate([p.matrices.reshape(-1, 4, 4) for p in parts]),
        np.concatenate([p.times_s for p in parts]),
        tuple(label for p in parts for label in p.labels),
        sum(p.skipped for p in parts),
    )


def _natural(path: Path) -> list:
    """Sort key: ``pose_2`` before ``pose_10``."""
    return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", path.name)]
