"""The ``rcmcal`` program: signals first, then the parser, the command and its one line.

The first thing :func:`main` does is take SIGINT and SIGTERM: a signal while the parser is
built (about 0.4 s), while plugins import or while a command runs ends every time with
``rcmcal: interrupted`` and exit code 130, never a traceback. This module imports nothing but
:mod:`signal` and :mod:`rcmcal.errors` at its top, so the window before is a few milliseconds
of interpreter start-up. Warnings and what native libraries print on stderr are held while a
command runs (:mod:`rcmcal.cli.chatter`): a refusal is one line.
"""

from __future__ import annotations

import signal
import sys

from rcmcal.errors import Interrupted, RcmcalError

TYPE_CHECKING = False  # typing itself is not imported: it is most of this module's start-up
if TYPE_CHECKING:
    from types import FrameType
    from typing import NoReturn

#: The signals that end a run like Ctrl-C (outputs are written atomically, so nothing is left).
SIGNALS = (signal.SIGINT, signal.SIGTERM)


def _interrupt(signum: int, frame: FrameType | None) -> NoReturn:
    raise Interrupted


def _take(signum: int) -> object | None:
    """Handle ``signum`` with :func:`_interrupt`; the previous handler, or None when it is
    left alone (ignored, as ``nohup`` and background jobs ask, or not the main thread)."""
    previous = signal.getsignal(signum)
    if previous is signal.SIG_IGN:
        return None
    try:
        signal.signal(signum, _interrupt)
    except ValueError:  # not the main thread: signals stay with it
        return None
    return previous


def main(argv: list[str] | None = None) -> int:
    """Run one ``rcmcal`` command; SIGINT and SIGTERM give exit code 130 from its first line."""
    taken: dict[int, object] = {}
    try:
        for signum in SIGNALS:
            previous = _take(signum)
            if previous is not None:
                taken[signum] = previous
        return _main(argv)
    except KeyboardInterrupt:
        print("rcmcal: interrupted", file=sys.stderr)
        return 130
    finally:
        for signum, previous in taken.items():
            signal.signal(signum, previous)  # type: ignore[arg-type]


def _main(argv: list[str] | None) -> int:
    import logging

    from rcmcal.cli.chatter import held_chatter
    from rcmcal.cli.parser import build_parser

    with held_chatter() as chatter:
        parser = build_parser()
        args = parser.parse_args(argv)
        logging.basicConfig(
            level=logging.INFO if args.verbose else logging.WARNING,
            format="rcmcal: %(message)s",
        )
        if not getattr(args, "func", None):
            chatter.release()
            parser.print_help()
            return 2
        try:
            code = int(args.func(args) or 0)
        except RcmcalError as exc:  # one line, even when a name in it holds a newline
            return chatter.fail(str(exc))
        except BrokenPipeError:
            return 0
        except OSError as exc:  # a file that vanished or cannot be read between checks and use
            where = f": {exc.filename}" if exc.filename else ""
            return chatter.fail(f"{exc.strerror or exc}{where}")
        chatter.release()
        return code


if __name__ == "__main__":
    sys.exit(main())
