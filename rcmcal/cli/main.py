"""The ``rcmcal`` program: signals first, then the parser, the command and its one line.

The first thing :func:`main` does is take SIGINT and SIGTERM: a signal while the parser is
built (about 0.4 s), while plugins import or while a command runs ends every time with
``rcmcal: interrupted`` and exit code 130, never a traceback. A signal inherited as ignored
(``nohup``, ``&`` without job control) stays ignored, for every command alike: this is the one
place that decides (docs/user-guide.md, "Signals"). This module imports nothing but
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
    from typing import Any, NoReturn

#: The signals that end a run like Ctrl-C (outputs are written atomically, so nothing is left).
SIGNALS = (signal.SIGINT, signal.SIGTERM)


#: The signals received so far: a signal that lands inside C code (an extension module being
#: imported) can come out as another error, an ImportError, which must still mean exit 130.
RECEIVED: list[int] = []


def _interrupt(signum: int, frame: FrameType | None) -> NoReturn:
    RECEIVED.append(signum)
    raise Interrupted


def _interrupted() -> int:
    print("rcmcal: interrupted", file=sys.stderr)
    return 130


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
        code = _main(argv)
    except KeyboardInterrupt:
        return _interrupted()
    except BaseException:
        if RECEIVED:  # the interrupt, turned into another error on its way up
            return _interrupted()
        raise
    finally:
        for signum, previous in taken.items():
            signal.signal(signum, previous)  # type: ignore[arg-type]
    return _interrupted() if RECEIVED else code


def _main(argv: list[str] | None) -> int:
    import logging

    from rcmcal.cli.chatter import held_chatter
    from rcmcal.cli.parser import build_parser

    with held_chatter() as chatter:
        parser = build_parser()
        args = parser.parse_args(argv)
        args.argv = list(sys.argv[1:] if argv is None else argv)  # the provenance's command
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
        except (RcmcalError, OSError) as exc:
            if RECEIVED:  # not the command's failure: the interrupt, turned into an error
                raise Interrupted from None
            return _failure(chatter, exc)
        chatter.release()
        return code


def _failure(chatter: Any, exc: RcmcalError | OSError) -> int:
    """The command's refusal as one line (even when a name in it holds a newline), and its
    exit code; a closed pipe is a normal end."""
    if isinstance(exc, RcmcalError):
        return chatter.fail(str(exc))
    if isinstance(exc, BrokenPipeError):
        return 0
    where = f": {exc.filename}" if exc.filename else ""  # a file gone between checks and use
    return chatter.fail(f"{exc.strerror or exc}{where}")


if __name__ == "__main__":
    sys.exit(main())
