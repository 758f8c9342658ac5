"""A progress bar on stderr: samples done, rate (samples/s) and ETA (s)."""

from __future__ import annotations

import sys
import time
from typing import TextIO

#: Seconds between redraws (and between lines when stderr is not a terminal: 10 s).
REDRAW_S = 0.2
LINE_S = 10.0


class ProgressBar:
    def __init__(self, total: int, done: int = 0, stream: TextIO | None = None, width: int = 30):
        self.total, self.done, self.width = total, done, width
        self.start_done = done
        self.stream = stream or sys.stderr
        self.tty = getattr(self.stream, "isatty", lambda: False)()
        self.started = time.monotonic()
        self.last = 0.0

    def text(self) -> str:
        elapsed = max(time.monotonic() - self.started, 1e-9)
        rate = (self.done - self.start_done) / elapsed
        left = self.total - self.done
        eta = f"{left / rate:.0f} s" if rate > 0 else "?"
        filled = int(self.width * self.done / max(self.total, 1))
        bar = "#" * filled + "." * (self.width - filled)
        return f"[{bar}] {self.done}/{self.total} samples, {rate:.1f}/s, ETA {eta}"

    def update(self, count: int = 1) -> None:
        self.done += count
        now = time.monotonic()
        if now - self.last >= (REDRAW_S if self.tty else LINE_S) or self.done >= self.total:
            self.last = now
            end = "\r" if self.tty else "\n"
            print(self.text(), end=end, file=self.stream, flush=True)

    def close(self) -> None:
        if self.tty:
            print(file=self.stream, flush=True)
