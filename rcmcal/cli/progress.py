"""Progress on stderr for the slow commands: one tqdm bar of frames, maneuvers or samples.

Every command that can take more than 2 s (``simulate``, ``record``, ``evaluate``,
``calibrate``, ``study``, ``train``) reports through one :class:`Progress`. The layers below
the CLI never import this module: they take a plain callback, ``tick(done, total, note="")``
(``done`` items of ``total``; ``total`` None: a counter without an end), and the command hands
them :meth:`Progress.counter`. Bars are drawn only while stderr is a terminal and ``--json``
was not given. Text lines (the calibration loop's events) go to stderr unless ``--json``,
printed above the bar that is open, which they close.
"""

from __future__ import annotations

import argparse
import io
import os
import sys
from collections.abc import Callable
from typing import TYPE_CHECKING, TextIO

if TYPE_CHECKING:  # tqdm is imported by the first bar: no cost for a quiet command
    from tqdm import tqdm

#: The callback the lower layers call: ``tick(done, total, note)``.
Tick = Callable[..., None]
#: Seconds between redraws of a bar.
REDRAW_S = 0.2
#: Columns and lines of a terminal that does not say its size.
DEFAULT_SIZE = (100, 24)


def _size(stream: TextIO) -> tuple[int, int] | None:
    """None: follow the terminal's size; else (columns, lines) for a stream that has none (a
    pty without a size says 0 x 0, where tqdm would draw nothing)."""
    try:
        size = os.get_terminal_size(stream.fileno())
    except (AttributeError, OSError, ValueError, io.UnsupportedOperation):
        return DEFAULT_SIZE
    return None if size.columns > 0 and size.lines > 0 else DEFAULT_SIZE


class Progress:
    """Bars and text lines on one stream (see the module docstring).

    Args:
        bars: draw bars (False: every tick is ignored).
        lines: print text lines (False under ``--json``).
        stream: where (default stderr).
    """

    def __init__(self, bars: bool, lines: bool = True, stream: TextIO | None = None) -> None:
        self.bars, self.lines = bars, lines
        self.stream = stream or sys.stderr
        self._bar: tqdm | None = None
        self._label = ""

    @classmethod
    def of(cls, args: argparse.Namespace, stream: TextIO | None = None) -> Progress:
        """A command's progress: quiet under ``--json``, bars only on a terminal."""
        stream = stream or sys.stderr
        quiet = bool(getattr(args, "json", False))
        tty = bool(getattr(stream, "isatty", lambda: False)())
        return cls(bars=tty and not quiet, lines=not quiet, stream=stream)

    def counter(self, label: str, unit: str = "frame") -> Tick:
        """A callback ``tick(done, total=None, note="")`` that draws the bar ``label``.

        A tick with fewer ``done`` than the last one, another ``total`` or after a text line
        starts a new bar; ``done == total`` closes it.
        """

        def tick(done: int, total: int | None = None, note: str = "") -> None:
            self._tick(label, unit, done, total, note)

        return tick

    def _tick(self, label: str, unit: str, done: int, total: int | None, note: str) -> None:
        if not self.bars:
            return
        bar = self._bar
        if bar is None or label != self._label or done < bar.n or total != bar.total:
            from tqdm import tqdm

            self._close_bar()
            size = _size(self.stream)
            bar = self._bar = tqdm(
                total=total,
                desc=label,
                unit=f" {unit}s",
                file=self.stream,
                mininterval=REDRAW_S,
                ncols=size and size[0],
                nrows=size and size[1],
                dynamic_ncols=size is None,
            )
            self._label = label
        if note:
            bar.set_postfix_str(note, refresh=False)
        bar.update(done - bar.n)
        if total is not None and done >= total:
            self._close_bar()

    def line(self, text: str) -> None:
        """One line of text (closes the open bar first)."""
        if not self.lines:
            return
        self._close_bar()
        print(text, file=self.stream, flush=True)

    def _close_bar(self) -> None:
        bar, self._bar = self._bar, None
        if bar is not None:
            bar.close()

    def close(self) -> None:
        """Close the open bar, if any."""
        self._close_bar()

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
