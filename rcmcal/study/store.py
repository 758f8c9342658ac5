"""The study directory on disk: ``study.json`` (what was asked) and ``samples.csv`` (one row
per finished sample, appended and flushed as each finishes).

A killed study loses at most the samples in flight: every row is written whole and fsynced;
a torn last line (the kill landed mid-write) is dropped on resume. ``--resume`` refuses a study
of another robot or protocol.

Reading is streamed: :meth:`ResultStore.read_columns` keeps only the numeric columns, as
float64 arrays (8 bytes a cell), and the failure cause as a small code, so the summary and the
report of a 20,000-sample study hold a few MB, not a dict of strings per row;
:meth:`ResultStore.rows_at` re-reads the few whole rows the report names (the worst samples).
"""

from __future__ import annotations

import array
import csv
import io
import math
import os
from collections.abc import Callable, Collection, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from rcmcal.documents import At, Field, Schema, quote, read_json_file, to_json_text
from rcmcal.errors import RcmcalError
from rcmcal.files import atomic_write_text, open_text_file

META = "study.json"
SAMPLES = "samples.csv"
FORMAT_VERSION = 1
#: Columns kept as text (everything else is read as a number, NaN where empty or not one).
TEXT_COLUMNS = ("cause", "stop_reason", "cause_parameter")
#: Largest ``study.json`` read, bytes (a study's is a few kB).
META_BYTES = 1 << 20
#: What ``study.json`` must hold for a study to resume, summarise or replay, mapping by
#: mapping (a study writes more: the sample count, the command ... which are left alone).
_NUMBER, _TEXT = {"kind": "number"}, {"kind": "text", "nonempty": True}
META_SCHEMAS = {
    "": Schema(
        (
            Field("robot", **_TEXT),
            Field("urdf_checksum", **_TEXT),
            Field("protocol_digest", **_TEXT),
            Field("settings", "mapping"),
        ),
        others=True,
    ),
    "settings": Schema(
        (
            Field("tolerance", "mapping"),
            Field("method", **_TEXT),
            Field("max_iterations", "integer", low=1, high=10**6),
            Field("max_step", "mapping"),
            Field("camera", "mapping"),
            Field("tolerances", "mapping"),
        ),
        others=True,
    ),
    "settings.tolerance": Schema(
        (Field("position_mm", **_NUMBER), Field("deviation_deg", **_NUMBER)), others=True
    ),
    "settings.max_step": Schema((Field("mm", **_NUMBER), Field("deg", **_NUMBER)), others=True),
    "settings.camera": Schema(
        (
            Field("width", "integer", low=1, high=1 << 16),
            Field("height", "integer", low=1, high=1 << 16),
            Field("pixel_size_mm", **_NUMBER),
            Field("segmenter", **_TEXT),
        ),
        others=True,
    ),
}
META_KEYS = tuple(
    f"{path}.{key}".lstrip(".") for path, schema in META_SCHEMAS.items() for key in schema.keys
)
#: Bytes read at a time, from the end, to find a torn last line.
REPAIR_BLOCK = 1 << 16


def _difference(header: Sequence[str], columns: Sequence[str]) -> str:
    """What differs between a table's header and the expected columns, briefly."""
    for i, (found, wanted) in enumerate(zip(header, columns)):
        if found != wanted:
            return f"column {i + 1} is {quote(found, 40)}, expected {quote(wanted, 40)}"
    return f"{len(header)} columns, expected {len(columns)}"


def _format(value: Any) -> str:
    if isinstance(value, float):
        return "" if not math.isfinite(value) else repr(value)
    return str(value)


def parse_value(text: str) -> Any:
    """A CSV cell back as int, float (``""`` is NaN) or text."""
    if text == "":
        return math.nan
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            continue
    return text


def _number(text: str) -> float:
    try:
        return float(text) if text else math.nan
    except ValueError:
        return math.nan


@dataclass
class StudyColumns:
    """A study's rows as columns, sorted by seed (stable: the file's order among equal seeds).

    Attributes:
        names: the header, in file order.
        seed: each row's seed (int64).
        numeric: float64 arrays of every column but :data:`TEXT_COLUMNS` (mm, deg, s as in
            the rows; NaN where empty).
        cause: each row's ``cause`` as an index into ``causes`` (int32); ``causes`` holds the
            cells as written (``"nan"`` for an empty one, as :func:`parse_value` reads it).
        line: each row's position among the file's whole rows (for :meth:`rows`).
    """

    names: list[str]
    seed: np.ndarray
    numeric: dict[str, np.ndarray]
    cause: np.ndarray
    causes: list[str]
    line: np.ndarray
    fetch: Callable[[Collection[int]], dict[int, dict[str, Any]]] = field(repr=False)

    def __len__(self) -> int:
        return len(self.seed)

    def column(self, key: str) -> np.ndarray:
        """A numeric column (all NaN when the study has no such column)."""
        values = self.numeric.get(key)
        return values if values is not None else np.full(len(self), math.nan)

    def rows(self, positions: Sequence[int]) -> list[dict[str, Any]]:
        """The whole rows (parsed as :meth:`ResultStore.iter_rows` does) at ``positions`` of
        this seed order."""
        lines = [int(self.line[i]) for i in positions]
        found = self.fetch(set(lines))
        return [found[n] for n in lines]

    @classmethod
    def from_rows(cls, rows: Sequence[Mapping[str, Any]]) -> StudyColumns:
        """Columns of rows held in memory (parsed values, as :meth:`ResultStore.iter_rows`
        gives them)."""
        names = list(rows[0]) if rows else []
        texts = [[_format(r.get(k, "")) for k in names] for r in rows]
        columns = _Builder(names)
        for n, cells in enumerate(texts):
            columns.add(cells, n)
        kept = [dict(r) for r in rows]
        return columns.build(lambda lines: {n: kept[n] for n in lines})


class _Builder:
    """Accumulates rows (their CSV cells) into compact columns."""

    def __init__(self, names: list[str]) -> None:
        self.names = names
        self.numeric_at = [(i, k) for i, k in enumerate(names) if k not in TEXT_COLUMNS]
        self.values = {k: array.array("d") for _, k in self.numeric_at}
        self.seed_at = names.index("seed") if "seed" in names else None
        self.cause_at = names.index("cause") if "cause" in names else None
        self.seeds, self.lines, self.codes = array.array("q"), array.array("q"), array.array("i")
        self.causes: dict[str, int] = {}

    def seed(self, cells: Sequence[str]) -> int | None:
        if self.seed_at is None:
            return None
        try:
            return int(cells[self.seed_at])
        except ValueError:
            return None

    def add(self, cells: Sequence[str], line: int, seed: int | None = None) -> None:
        seed = self.seed(cells) if seed is None else seed
        if seed is None:
            return
        self.seeds.append(seed)
        self.lines.append(line)
        for i, k in self.numeric_at:
            self.values[k].append(_number(cells[i]))
        cause = cells[self.cause_at] if self.cause_at is not None else ""
        cause = cause or "nan"
        self.codes.append(self.causes.setdefault(cause, len(self.causes)))

    def build(self, fetch: Callable[[Collection[int]], dict[int, dict[str, Any]]]) -> StudyColumns:
        seed = np.frombuffer(self.seeds, dtype=np.int64) if self.seeds else np.zeros(0, np.int64)
        order = np.argsort(seed, kind="stable")

        def arranged(values: array.array, dtype: Any) -> np.ndarray:
            data = np.frombuffer(values, dtype=dtype) if values else np.zeros(0, dtype)
            return data[order]

        return StudyColumns(
            names=self.names,
            seed=seed[order],
            numeric={k: arranged(v, np.float64) for k, v in self.values.items()},
            cause=arranged(self.codes, np.int32),
            causes=list(self.causes),
            line=arranged(self.lines, np.int64),
            fetch=fetch,
        )


class ResultStore:
    """Appends rows to ``DIR/samples.csv`` (header fixed by the first row's columns)."""

    def __init__(self, directory: str | Path) -> None:
        self.directory = Path(directory)
        self.meta_path = self.directory / META
        self.samples_path = self.directory / SAMPLES
        self._file: Any = None
        self._columns: list[str] | None = None

    # -- the study's identity ------------------------------------------------------------

    def exists(self) -> bool:
        return self.meta_path.is_file()

    def read_meta(self) -> dict[str, Any]:
        """The study's ``study.json``, checked to hold what a study writes (one line if not)."""
        meta = read_json_file(self.meta_path, "study file", RcmcalError, limit=META_BYTES)
        where = f"{self.meta_path}: not a study of rcmcal"
        if not isinstance(meta, dict):
            raise RcmcalError(f"{where} (a {type(meta).__name__}, not a mapping)")
        if meta.get("format_version") != FORMAT_VERSION:
            raise RcmcalError(
                f"{where} (format_version {quote(meta.get('format_version'))}, "
                f"expected {FORMAT_VERSION})"
            )
        at = At(where, RcmcalError)
        for path, schema in META_SCHEMAS.items():
            node: Any = meta
            for key in path.split(".") if path else ():
                node = node[key]  # a mapping: checked by the schema of the level above
            schema.read(node, at.child(path) if path else at)
        return meta

    def write_meta(self, meta: Mapping[str, Any]) -> None:
        atomic_write_text(self.meta_path, to_json_text({"format_version": FORMAT_VERSION, **meta}))

    def check_resume(self, meta: Mapping[str, Any], columns: Sequence[str]) -> None:
        """Refuse to resume a study of another robot or protocol (or other settings), or one
        whose samples table has another header than ``columns`` (nothing is ever appended to
        a table that is not this study's)."""
        old = self.read_meta()
        for key, what in (
            ("robot", "robot"),
            ("urdf_checksum", "robot (URDF structure)"),
            ("protocol_digest", "protocol"),
            ("settings", "study settings"),
        ):
            if old.get(key) != meta.get(key):
                shown = quote(old.get(key)) if key == "robot" else quote(str(old.get(key)), 15)
                raise RcmcalError(
                    f"--resume: {self.directory} holds a study of another {what} "
                    f"({shown}); give a new -o directory or the same options"
                )
        self.check_header(columns)

    def check_header(self, columns: Sequence[str]) -> None:
        """Refuse a samples table whose header is not ``columns`` (an absent or empty table
        is fine); later rows are written in this order."""
        header = self._header()
        if header is not None and header != list(columns):
            raise RcmcalError(
                f"{self.samples_path} is not this study's table: {_difference(header, columns)}; "
                "give a new -o directory"
            )
        self._columns = list(columns)

    def _header(self) -> list[str] | None:
        """The samples table's header (None: no table, or an empty one)."""
        if not self.samples_path.exists():
            return None
        with open_text_file(self.samples_path, "samples table", RcmcalError) as handle:
            return next(csv.reader(handle), None)

    # -- rows ----------------------------------------------------------------------------

    def read_rows(self) -> list[dict[str, Any]]:
        return list(self.iter_rows())

    def iter_rows(self) -> Iterator[dict[str, Any]]:
        if not self.samples_path.exists():
            return
        with open_text_file(self.samples_path, "samples table", RcmcalError) as handle:
            reader = csv.DictReader(handle)
            for row in reader:
                if None in row or any(v is None for v in row.values()):
                    continue  # a torn line
                yield {k: parse_value(v) for k, v in row.items()}

    def _whole_rows(self) -> Iterator[tuple[list[str], list[str]]]:
        """(header, cells) of each whole row, streamed; a torn or blank line is skipped (as
        :class:`csv.DictReader` reading :meth:`iter_rows` skips it)."""
        if not self.samples_path.exists():
            return
        with open_text_file(self.samples_path, "samples table", RcmcalError) as handle:
            reader = csv.reader(handle)
            header = next(reader, None)
            if header is None:
                return
            for cells in reader:
                if len(cells) == len(header):
                    yield header, cells

    def read_columns(self, seeds: range | None = None) -> StudyColumns:
        """The rows (of ``seeds`` only, when given) as :class:`StudyColumns`, streamed: memory
        is the columns' (about 8 bytes a numeric cell), not the rows'."""
        builder: _Builder | None = None
        for line, (header, cells) in enumerate(self._whole_rows()):
            if builder is None:
                builder = _Builder(header)
            seed = builder.seed(cells)
            if seed is not None and (seeds is None or seed in seeds):
                builder.add(cells, line, seed)
        return (builder or _Builder([])).build(self._rows_at)

    def _rows_at(self, lines: Collection[int]) -> dict[int, dict[str, Any]]:
        """The whole rows at these positions (0 = the first whole row), parsed."""
        wanted: set[int] = set(lines)
        found: dict[int, dict[str, Any]] = {}
        if not wanted:
            return found
        for line, (header, cells) in enumerate(self._whole_rows()):
            if line in wanted:
                found[line] = {k: parse_value(v) for k, v in zip(header, cells)}
                if len(found) == len(wanted):
                    break
        return found

    def done_seeds(self) -> set[int]:
        """Seeds already on disk (a torn last line is cut off first)."""
        self._repair()
        seeds = set()
        for header, cells in self._whole_rows():
            seed = parse_value(cells[header.index("seed")]) if "seed" in header else None
            if isinstance(seed, int):
                seeds.add(seed)
        return seeds

    def _repair(self) -> None:
        if not self.samples_path.is_file():
            return
        with self.samples_path.open("rb+") as handle:
            end = handle.seek(0, os.SEEK_END)
            position = end
            while position > 0:  # back from the end to the last newline, a block at a time
                start = max(0, position - REPAIR_BLOCK)
                handle.seek(start)
                block = handle.read(position - start)
                if start + len(block) == end and block.endswith(b"\n"):
                    return  # whole
                cut = block.rfind(b"\n")
                if cut >= 0:
                    position = start + cut + 1
                    break
                position = start
            handle.truncate(position)
            handle.flush()
            os.fsync(handle.fileno())

    def append(self, rows: Sequence[Mapping[str, Any]]) -> None:
        """Write ``rows`` whole and flush them to disk now."""
        if not rows:
            return
        if self._file is None:
            self._open(list(rows[0]))
        buffer = io.StringIO()
        writer = csv.writer(buffer, lineterminator="\n")
        for row in rows:
            writer.writerow([_format(row.get(c, "")) for c in self._columns])
        self._file.write(buffer.getvalue())
        self._file.flush()
        os.fsync(self._file.fileno())

    def _open(self, columns: list[str]) -> None:
        self.directory.mkdir(parents=True, exist_ok=True)
        self.check_header(self._columns or columns)  # never append to another table
        new = self._header() is None
        try:
            self._file = self.samples_path.open("a", newline="")
        except OSError as exc:
            raise RcmcalError(f"cannot write {self.samples_path}: {exc.strerror}") from None
        if new:
            self._file.write(",".join(self._columns) + "\n")

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None
