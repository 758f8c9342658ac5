"""PLUS sequence metafile headers (see :mod:`rcmcal.tracking.poses`) read at scale: the fields
found by one regular expression over the whole header, the numbers converted by one
``np.fromstring``, no Python object kept per frame.

:func:`read_plus_bytes` returns None for anything it does not read exactly as the
line-by-line reference reader (:func:`rcmcal.tracking.pose_files.read_plus`) would: non-ASCII
text, a field named twice, a ``To<Frame>Transform`` anywhere but in a field's name, a
transform without exactly 16 finite numbers, a timestamp that is not one finite number, no
tool or no tracked frame. The reference reader then reads the file and names the line.
"""

from __future__ import annotations

import functools
import re
from pathlib import Path

import numpy as np

from rcmcal.tracking.poses import OK_STATUSES, PoseSeries, RowLabels, check_all_rigid


@functools.lru_cache(maxsize=8)
def _field(frame: bytes) -> re.Pattern:
    """The fields ``Seq_Frame####_<Tool>To<frame>Transform[Status] = ...``."""
    return re.compile(
        rb"^[ \t]*Seq_Frame(\d+)_(\w+?)To" + frame + rb"Transform(Status)?[ \t]*=([^\n]*)$", re.M
    )


_STAMP = re.compile(rb"^[ \t]*Seq_Frame(\d+)_Timestamp[ \t]*=([^\n]*)$", re.M)


def _numbers(values: list[bytes], each: int) -> np.ndarray | None:
    """(len(values), each) finite numbers, exactly ``each`` in every value; None otherwise. A
    NaN after each value marks where it ends, so a value of 15 and one of 17 cannot pass."""
    if not values:
        return np.empty((0, each))
    text = b" nan ".join(values).replace(b",", b" ").replace(b";", b" ") + b" nan"
    try:
        flat = np.fromstring(text, sep=" ")  # noqa: NPY201 - text mode
    except ValueError:
        return None
    if flat.size != len(values) * (each + 1):
        return None
    table = flat.reshape(len(values), each + 1)
    if not (np.isnan(table[:, each]).all() and np.isfinite(table[:, :each]).all()):
        return None
    return table[:, :each]


def read_plus_bytes(  # noqa: ANN001 - pick_tool
    data: bytes, path: Path, tool: str | None, pick_tool, frame: str = "Tracker"
) -> PoseSeries | None:
    """The poses of a PLUS header's bytes, or None (see the module docstring). ``pick_tool``:
    ``(path, tools, tool) -> tool``, the reference reader's choice of the tool; ``frame``: the
    ``<Tool>To<frame>Transform`` read."""
    if not data.isascii():
        return None
    frames, tools, statuses, values, starts = [], [], [], [], []
    target = b"To" + frame.encode("ascii") + b"Transform"
    for match in _field(frame.encode("ascii")).finditer(data):
        frames.append(int(match[1]))
        tools.append(match[2])
        statuses.append(match[3] is not None)
        values.append(match[4].strip())
        starts.append(match.start())
    if not frames or data.count(target) != len(frames):
        return None
    stamp_frames, stamp_values = [], []
    for match in _STAMP.finditer(data):
        stamp_frames.append(int(match[1]))
        stamp_values.append(match[2].strip())
    if data.count(b"_Timestamp") != len(stamp_frames):
        return None
    names = sorted({t.decode("ascii") for t in tools})
    chosen = pick_tool(path, names, tool).encode("ascii")
    is_status = np.asarray(statuses, bool)
    mine = np.asarray([t == chosen for t in tools], bool)
    frame = np.asarray(frames, np.int64)
    transform, status = np.flatnonzero(mine & ~is_status), np.flatnonzero(mine & is_status)
    if _repeated(frame[transform]) or _repeated(frame[status]) or _repeated(stamp_frames):
        return None
    order = transform[np.argsort(frame[transform], kind="stable")]
    tracked = np.ones(len(order), bool)
    if len(status):
        ok = {
            v: v.decode("ascii").strip().lower() in OK_STATUSES
            for v in set(values[i] for i in status)
        }
        known = dict(zip(frame[status].tolist(), (ok[values[i]] for i in status), strict=True))
        tracked = np.asarray([known.get(f, True) for f in frame[order].tolist()], bool)
    used = order[tracked]
    if not len(used):
        return None  # the reference reader says why
    matrices = _numbers([values[i] for i in used], 16)
    stamps = _numbers(stamp_values, 1)
    if matrices is None or stamps is None:
        return None
    matrices = matrices.reshape(-1, 4, 4)
    times = np.full(len(used), np.nan)
    if stamp_frames:
        keys = np.asarray(stamp_frames, np.int64)
        sort = np.argsort(keys)
        at = np.searchsorted(keys[sort], frame[used])
        hit = at < len(keys)
        hit[hit] = keys[sort][at[hit]] == frame[used][hit]
        times[hit] = stamps[sort][at[hit], 0]
    newlines = np.flatnonzero(np.frombuffer(data, np.uint8) == 10)
    lines = np.searchsorted(newlines, np.asarray(starts, np.int64)[used]) + 1
    labels = RowLabels(f"{path}: line ", lines, frame[used])
    check_all_rigid(matrices, labels)
    return PoseSeries(matrices, times, labels, int(len(order) - len(used)))


def _repeated(keys) -> bool:  # noqa: ANN001
    ordered = np.sort(np.asarray(keys, np.int64))
    return bool(np.any(ordered[1:] == ordered[:-1]))
