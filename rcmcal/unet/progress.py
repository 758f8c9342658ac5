"""A one-line progress bar on stderr (no torch, no dependencies)."""

from __future__ import annotations

import math
import sys
import time
from typing import TextIO


class ProgressBar:
    """A one-line progress bar on stderr (plain lines when stderr is not a terminal)."""

    def __init__(
        self, total: int, label: str = "", stream: TextIO | None = None, width: int = 28
    ) -> None:
        self.total, self.label, self.width = max(int(total), 1), label, width
        self.stream = stream or sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.start = time.monotonic()
        self.last_print = -1.0
        self.done = 0

    def update(self, done: int, text: str = "") -> None:
        self.done = done
        now = time.monotonic()
        final = done >= self.total
        if not final and now - self.last_print < (0.2 if self.tty else 10.0):
            return
        self.last_print = now
        frac = min(done / self.total, 1.0)
        elapsed = now - self.start
        eta = elapsed / frac - elapsed if frac > 0 else float("nan")
        fill = int(round(frac * self.width))
        bar = "#" * fill + "." * (self.width - fill)
        eta_s = f"{eta:4.0f}s" if math.isfinite(eta) else "   ?"
        line = f"{self.label} [{bar}] {100 * frac:3.0f}% {elapsed:4.0f}s eta {eta_s} {text}"
        if self.tty:
            self.stream.write("\r" + line[:160].ljust(100) + ("\n" if final else ""))
        else:
            self.stream.write(line + "\n")
        self.stream.flush()
