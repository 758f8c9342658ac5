"""Warnings and native libraries' stderr, held while a command runs, so a refusal is one line.

FFmpeg, libpng and other C libraries write to file descriptor 2 directly, and numpy's
``RuntimeWarning`` goes through :mod:`warnings`; either would print before rcmcal's own error.
While :func:`held_chatter` runs, descriptor 2 goes to an unnamed temporary file (Python's own
``sys.stderr`` keeps writing to the terminal), and warnings are held in a list. When the
command refuses (:meth:`Chatter.fail`) both are dropped and the error is the one line; when it
starts its work (:meth:`Chatter.release`: its checks passed) the held warnings are printed and
later ones print at once; when it ends, what native libraries printed is shown (the last
:data:`NATIVE_SHOWN` bytes).
"""

from __future__ import annotations

import contextlib
import io
import os
import sys
import tempfile
import warnings
from collections.abc import Iterator
from typing import TextIO

#: Bytes of native libraries' captured stderr shown when a command ends without a refusal.
NATIVE_SHOWN = 4096
#: The :class:`Chatter` of the command running now (innermost last).
_ACTIVE: list[Chatter] = []


def release() -> None:
    """The running command's checks passed and its work begins: held warnings print now,
    later ones at once (:meth:`Chatter.release`; nothing when no command runs)."""
    if _ACTIVE:
        _ACTIVE[-1].release()


class Chatter:
    """The warnings held so far, and the temporary file native stderr goes to (or None)."""

    def __init__(self, native: TextIO | None) -> None:
        self.held: list[str] = []
        self.live = False
        self.native = native

    def show_warning(
        self,
        message: Warning | str,
        category: type[Warning],
        filename: str,
        lineno: int,
        file: TextIO | None = None,
        line: str | None = None,
    ) -> None:
        """:func:`warnings.showwarning`: one ``rcmcal: warning:`` line, now or on release."""
        text = " ".join(str(message).split()) or category.__name__
        if self.live:
            print(f"rcmcal: warning: {text}", file=sys.stderr)
        else:
            self.held.append(text)

    def release(self) -> None:
        """The command's checks passed: print the held warnings; later ones print at once."""
        for text in self.held:
            print(f"rcmcal: warning: {text}", file=sys.stderr)
        self.held.clear()
        self.live = True

    def fail(self, message: str) -> int:
        """Print the refusal ``message`` as one line (held chatter dropped); exit code 2."""
        self.held.clear()
        self.drop_native()
        message = message.replace("\r", "\\r").replace("\n", "\\n")
        print(f"rcmcal: error: {message}", file=sys.stderr)
        return 2

    def drop_native(self) -> None:
        if self.native is not None:
            self.native.seek(0)
            self.native.truncate()

    def native_text(self) -> str:
        """The end of what native libraries printed (at most :data:`NATIVE_SHOWN` bytes)."""
        if self.native is None:
            return ""
        self.native.flush()
        size = self.native.seek(0, io.SEEK_END)
        self.native.seek(max(0, size - NATIVE_SHOWN))
        return self.native.read()


@contextlib.contextmanager
def held_chatter() -> Iterator[Chatter]:
    """Hold warnings and native stderr while the block runs (see the module's docstring)."""
    previous_show = warnings.showwarning
    with _native_stderr() as native:
        chatter = Chatter(native)
        warnings.showwarning = chatter.show_warning
        _ACTIVE.append(chatter)
        clean = False
        try:
            yield chatter
            clean = True
        finally:
            _ACTIVE.remove(chatter)
            warnings.showwarning = previous_show
            shown = chatter.native_text() if clean else ""
    if shown.strip():
        sys.stderr.write(shown if shown.endswith("\n") else shown + "\n")


@contextlib.contextmanager
def _native_stderr() -> Iterator[TextIO | None]:
    """Descriptor 2 into an unnamed temporary file; ``sys.stderr``, when it is descriptor 2,
    onto a copy of the original. None (nothing captured) where descriptor 2 cannot be moved."""
    try:
        sys.stderr.flush()
        saved = os.dup(2)
    except (OSError, ValueError, AttributeError):
        yield None
        return
    python_stderr = sys.stderr
    capture = tempfile.TemporaryFile("w+", encoding="utf-8", errors="replace")
    try:
        os.dup2(capture.fileno(), 2)
        if _is_fd2(python_stderr):
            sys.stderr = open(  # noqa: SIM115 - closed below, its descriptor is ``saved``'s
                saved,
                "w",
                encoding=python_stderr.encoding,
                errors="backslashreplace",
                buffering=1,
                closefd=False,
            )
        yield capture
    finally:
        if sys.stderr is not python_stderr:
            sys.stderr.flush()
            sys.stderr.close()
            sys.stderr = python_stderr
        os.dup2(saved, 2)
        os.close(saved)
        capture.close()


def _is_fd2(stream: TextIO) -> bool:
    try:
        return stream.fileno() == 2
    except (OSError, ValueError, AttributeError, io.UnsupportedOperation):
        return False
