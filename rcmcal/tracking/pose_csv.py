"""NDI Track's CSV export (see :mod:`rcmcal.tracking.poses`) read at scale: a million rows in
about a second, with memory for the file and the poses only (no Python object per row).

The file is cut into chunks of whole lines (:data:`CHUNK_BYTES`). A chunk whose lines all hold
the same number of fields, unquoted and numeric where numbers are meant, is parsed with numpy
at once (fields gathered into a fixed-width table, converted by one ``np.fromstring``); any
other chunk (blank or ragged lines, text in a number's column, a quaternion that is not unit,
non-finite values) is read row by row by the reference reader below, which names the file and
the line of what is wrong. Both give the same poses; a file holding quotes is read by the
reference reader whole (a quoted field may hold a newline).
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

import numpy as np

from rcmcal.tracking.poses import (
    MAX_POSES,
    OK_STATUSES,
    RIGID_TOLERANCE,
    PoseSeries,
    RowLabels,
    TrackingError,
    check_translations,
    quaternion_matrix,
)

#: Bytes parsed at once (whole lines): large enough for numpy to pay, small enough that the
#: per-chunk tables (a few times the chunk) stay small.
CHUNK_BYTES = 1 << 22
#: Longest field the vectorised path gathers (bytes); a longer one is read row by row.
MAX_FIELD_BYTES = 64
_TIME_COLUMNS = ("timestamp", "time", "time_s", "time (s)", "system time", "host time")
_STATUS_COLUMNS = ("state", "status", "transformstatus")
_QUATERNION = (("q0", "qw"), ("qx",), ("qy",), ("qz",))
_TRANSLATION = (("tx", "x"), ("ty", "y"), ("tz", "z"))
#: The pose's columns in the order the values are used: translation, then quaternion (w first).
_POSE_KEYS = ("t0", "t1", "t2", "q0", "q1", "q2", "q3")
#: Columns of a CSV without a header: time_s, tx, ty, tz, qw, qx, qy, qz.
_PLAIN = {"time": 0, "t0": 1, "t1": 2, "t2": 3, "q0": 4, "q1": 5, "q2": 6, "q3": 7, "status": None}


def numbers(text: str, where: str) -> list[float]:
    """The finite numbers of ``text`` (separated by blanks, commas or semicolons)."""
    try:
        values = [float(v) for v in text.replace(",", " ").replace(";", " ").split()]
    except ValueError:
        raise TrackingError(f"{where}: expected numbers, got {text.strip()[:40]!r}") from None
    if not all(math.isfinite(v) for v in values):
        raise TrackingError(f"{where}: holds NaN or infinite values")
    return values


def count_lines(data: bytes) -> int:
    """Lines of ``data`` (a last line without a newline counts)."""
    return data.count(b"\n") + (1 if data and not data.endswith(b"\n") else 0)


def read_csv_bytes(data: bytes, path: Path) -> PoseSeries:
    """The poses of a CSV export's bytes (``path`` names it in messages). A file of more lines
    than :data:`MAX_POSES` (and a header) is refused from its line count, before parsing."""
    lines = count_lines(data)
    if lines > MAX_POSES + 1:
        raise TrackingError(
            f"{path}: {lines} lines: more than {MAX_POSES} poses (one a line); "
            "one pivot or maneuver at a time"
        )
    if not data or data.isspace():
        raise TrackingError(f"{path}: empty CSV file")
    end = data.find(b"\n")
    end = len(data) if end < 0 else end
    header = next(csv.reader([_text(data[:end], path)]), [])
    columns = _csv_columns(header, path)
    start, first_line = (end + 1, 2) if columns is not None else (0, 1)
    columns = columns or _PLAIN
    if b'"' in data:  # quoted fields: only the csv module knows where their rows end
        return _finish(path, *_slow(_text(data[start:], path), columns, path, first_line))
    matrices = np.empty((lines, 4, 4))
    times, rows = np.empty(lines), np.empty(lines, np.int64)
    count, skipped, line = 0, 0, first_line
    while start < len(data):
        stop = data.rfind(b"\n", start, start + CHUNK_BYTES) + 1
        if stop <= start:  # one line longer than a chunk
            stop = data.find(b"\n", start) + 1 or len(data)
        chunk = data[start:stop]
        parsed = _fast(chunk, columns) if chunk.isascii() else None
        if parsed is None:
            parsed = _slow(_text(chunk, path), columns, path, line)
            parsed = (parsed[0], parsed[1], parsed[2] - line, parsed[3])
        got, stamps, offsets, dropped = parsed
        matrices[count : count + len(got)] = got
        times[count : count + len(got)] = stamps
        rows[count : count + len(got)] = offsets + line
        count, skipped, line = count + len(got), skipped + dropped, line + count_lines(chunk)
        start = stop
    return _finish(path, matrices[:count], times[:count], rows[:count], skipped)


def _finish(
    path: Path, matrices: np.ndarray, times: np.ndarray, rows: np.ndarray, skipped: int
) -> PoseSeries:
    if not len(matrices):
        raise TrackingError(f"{path}: no tracked poses ({skipped} rows not tracked)")
    labels = RowLabels(f"{path}:", rows)
    check_translations(matrices[:, :3, 3], labels)
    return PoseSeries(matrices, times, labels, skipped)


def _text(data: bytes, path: Path) -> str:
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        raise TrackingError(f"pose file {path} is not UTF-8 text (binary data?)") from None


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


# -- the reference reader: row by row, naming the line of what is wrong ------------------------


def _slow(
    text: str, columns: dict[str, int | None], path: Path, first_line: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """Poses (K, 4, 4), times (K,), line numbers (K,) and the rows skipped, of ``text``."""
    matrices, times, lines, skipped = [], [], [], 0
    for number, row in enumerate(csv.reader(io.StringIO(text)), start=first_line):
        if not any(cell.strip() for cell in row):
            continue
        pose = _csv_pose(row, columns, f"{path}: line {number}")
        if pose is None:
            skipped += 1
            continue
        matrices.append(pose[0])
        times.append(pose[1])
        lines.append(number)
    return (
        np.array(matrices).reshape(-1, 4, 4),
        np.array(times, float),
        np.array(lines, np.int64),
        skipped,
    )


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
    cells = [row[columns[k]].strip() for k in _POSE_KEYS]
    if any(c.lower() in ("", "nan", "missing") for c in cells):
        return None
    values = numbers(",".join(cells), where)
    time = math.nan
    if columns["time"] is not None and row[columns["time"]].strip():
        time = numbers(row[columns["time"]], where)[0]
    return quaternion_matrix(values[3:], values[:3], where), time


# -- the vectorised reader ---------------------------------------------------------------------


def _fast(
    chunk: bytes, columns: dict[str, int | None]
) -> tuple[np.ndarray, np.ndarray, np.ndarray, int] | None:
    """:func:`_slow`'s result for an ASCII chunk of whole lines (line numbers from 0), or None
    where the chunk needs the reference reader."""
    a = np.frombuffer(chunk if chunk.endswith(b"\n") else chunk + b"\n", np.uint8)
    newlines = np.flatnonzero(a == 10)
    commas = np.flatnonzero(a == 44)
    lines = len(newlines)
    per_line = np.diff(np.searchsorted(commas, newlines), prepend=0)
    fields = int(per_line[0])
    needed = max(i for i in columns.values() if i is not None)
    if fields < needed or np.any(per_line != fields):
        return None  # blank or ragged lines, too few columns: the reference reader names them
    starts = np.empty(lines, np.int64)
    starts[0], starts[1:] = 0, newlines[:-1] + 1
    table = commas.reshape(lines, fields)
    bounds = [starts, *(table[:, j] + 1 for j in range(fields))]
    ends = [*(table[:, j] for j in range(fields)), newlines]

    def cells(column: int, at_least: int = 1) -> np.ndarray | None:
        """(lines, width) bytes of one column, blank-padded; None for an over-long field."""
        first, length = bounds[column], ends[column] - bounds[column]
        width = max(int(length.max()), at_least)
        if width > MAX_FIELD_BYTES:
            return None
        offsets = np.arange(width)
        gathered = a[np.minimum(first[:, None] + offsets, len(a) - 1)]
        return np.where(offsets < length[:, None], gathered, np.uint8(32))

    tracked = np.ones(lines, bool)
    if columns["status"] is not None:
        status = cells(columns["status"])
        if status is None:
            return None
        kinds, inverse = np.unique(
            np.ascontiguousarray(status).view(f"V{status.shape[1]}")[:, 0], return_inverse=True
        )
        ok = [bytes(k).decode("ascii").strip().lower() in OK_STATUSES for k in kinds]
        tracked = np.asarray(ok, bool)[inverse.reshape(-1)]
    keys = _POSE_KEYS + (("time",) if columns["time"] is not None else ())
    gathered, empty = [], np.zeros((lines, len(keys)), bool)
    for k, key in enumerate(keys):
        field = cells(columns[key], at_least=3)  # room for the "nan" of an empty cell
        if field is None:
            return None
        empty[:, k] = ((field == 32) | (field == 9) | (field == 13)).all(axis=1)  # blanks
        field[empty[:, k], :3] = np.frombuffer(b"nan", np.uint8)
        gathered += [field, np.full((lines, 1), 32, np.uint8)]
    try:
        values = np.fromstring(np.hstack(gathered).tobytes(), sep=" ")  # noqa: NPY201 - text mode
    except ValueError:
        return None  # text where a number belongs: the reference reader names the line
    if values.size != lines * len(keys):
        return None
    values = values.reshape(lines, len(keys))
    used = tracked & ~empty[:, :7].any(axis=1)
    pose, time = values[used, :7], values[used, 7] if len(keys) > 7 else np.full(used.sum(), np.nan)
    with np.errstate(all="ignore"):
        norms = np.sqrt(np.einsum("ni,ni->n", pose[:, 3:], pose[:, 3:]))
        if not (np.isfinite(pose).all() and np.all(np.abs(norms - 1.0) <= RIGID_TOLERANCE)):
            return None
        if len(keys) > 7 and not np.all(np.isfinite(time) | empty[used, 7]):
            return None
    matrices = _matrices(pose[:, :3], pose[:, 3:] / norms[:, None])
    return matrices, time, np.flatnonzero(used), int(lines - used.sum())


def _matrices(translations: np.ndarray, quaternions: np.ndarray) -> np.ndarray:
    """(N, 4, 4) transforms of unit quaternions ``(w, x, y, z)`` and translations (mm)."""
    w, x, y, z = quaternions.T
    out = np.zeros((len(w), 4, 4))
    out[:, 0, 0] = 1 - 2 * (y * y + z * z)
    out[:, 0, 1] = 2 * (x * y - w * z)
    out[:, 0, 2] = 2 * (x * z + w * y)
    out[:, 1, 0] = 2 * (x * y + w * z)
    out[:, 1, 1] = 1 - 2 * (x * x + z * z)
    out[:, 1, 2] = 2 * (y * z - w * x)
    out[:, 2, 0] = 2 * (x * z - w * y)
    out[:, 2, 1] = 2 * (y * z + w * x)
    out[:, 2, 2] = 1 - 2 * (x * x + y * y)
    out[:, :3, 3] = translations
    out[:, 3, 3] = 1.0
    return out
