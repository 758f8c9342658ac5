"""Helpers shared by the CLI commands: tables for people (JSON and files: :mod:`rcmcal.files`, :mod:`rcmcal.cli.output`)."""

from __future__ import annotations

import sys
from typing import Any, TextIO

#: The segmentation backend when neither the flags nor a rig file name one.
DEFAULT_SEGMENTER = "opencv"


def print_table(headers: list[str], rows: list[list[Any]], file: TextIO | None = None) -> None:
    """A plain, aligned text table (on stdout unless ``file`` is given)."""
    file = file or sys.stdout
    cells = [[str(h) for h in headers]] + [[str(c) for c in row] for row in rows]
    widths = [max(len(r[i]) for r in cells) for i in range(len(headers))]
    for index, row in enumerate(cells):
        print("  ".join(c.ljust(w) for c, w in zip(row, widths)).rstrip(), file=file)
        if index == 0:
            print("  ".join("-" * w for w in widths), file=file)
