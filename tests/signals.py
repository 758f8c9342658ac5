"""Child processes of the tests start with a known signal disposition.

A test suite run from a background job (``nohup ... &``, ``setsid``, a CI runner without job
control) inherits SIGINT ignored, and ``rcmcal`` keeps an ignored SIGINT as background Unix
programs do (docs/user-guide.md, "Signals"). The tests that interrupt a child give it the
default disposition first, so they pass in the foreground and in the background alike.
"""

from __future__ import annotations

import signal


def default_signals() -> None:
    """``preexec_fn`` of a child that a test interrupts: SIGINT and SIGTERM as by default."""
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, signal.SIG_DFL)
