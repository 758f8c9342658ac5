"""The study directory on disk: ``study.json`` (what was asked) and ``samples.csv`` (one row
per finished sample, appended and flushed as each finishes).

A killed study loses at most the samples in flight: every row is written whole and fsynced;
a torn last line (the kill landed mid-write) is dropped on resume. ``--resume`` refuses a study
of another robot or protocol.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

from rcmcal.errors import RcmcalError
from rcmcal.io import atomic_write_text, to_json_text

META = "study.json"
SAMPLES = "samples.csv"
FORMAT_VERSION = 1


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
        try:
            return json.loads(self.meta_path.read_text())
        except (OSError, json.JSONDecodeError) as exc:
            raise RcmcalError(f"{self.meta_path}: not a study ({exc})") from None

    def write_meta(self, meta: Mapping[str, Any]) -> None:
        atomic_write_text(self.meta_path, to_json_text({"format_version": FORMAT_VERSION, **meta}))

    def check_resume(self, meta: Mapping[str, Any]) -> None:
        """Refuse to resume a study of another robot or protocol (or other settings)."""
        old = self.read_meta()
        for key, what in (
            ("robot", "robot"),
            ("urdf_checksum", "robot (URDF structure)"),
            ("protocol_digest", "protocol"),
            ("settings", "study settings"),
        ):
            if old.get(key) != meta.get(key):
                shown = old.get(key) if key == "robot" else str(old.get(key))[:12]
                raise RcmcalError(
                    f"--resume: {self.directory} holds a study of another {what} "
                    f"({shown}); give a new -o directory or the same options"
                )

    # -- rows ----------------------------------------------------------------------------

    def read_rows(self) -> list[dict[str, Any]]:
        return list(self.iter_rows())

    def iter_rows(self) -> Iterator[dict[str, Any]]:
        if not self.samples_path.is_file():
            return
        with self.samples_path.open(newline="") as handle:
            reader = csv.DictReader(handle)
            for row in reader:
                if None in row or any(v is None for v in row.values()):
                    continue  # a torn line
                yield {k: parse_value(v) for k, v in row.items()}

    def done_seeds(self) -> set[int]:
        """Seeds already on disk (a torn last line is cut off first)."""
        self._repair()
        return {int(r["seed"]) for r in self.iter_rows()}

    def _repair(self) -> None:
        if not self.samples_path.is_file():
            return
        data = self.samples_path.read_bytes()
        if data and not data.endswith(b"\n"):
            keep = data[: data.rfind(b"\n") + 1]
            atomic_write_text(self.samples_path, keep.decode("utf-8"))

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
        new = not self.samples_path.is_file() or self.samples_path.stat().st_size == 0
        if not new:
            with self.samples_path.open(newline="") as handle:
                columns = next(csv.reader(handle))
        self._columns = columns
        try:
            self._file = self.samples_path.open("a", newline="")
        except OSError as exc:
            raise RcmcalError(f"cannot write {self.samples_path}: {exc.strerror}") from None
        if new:
            self._file.write(",".join(columns) + "\n")

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None
