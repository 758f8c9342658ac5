"""The ``rcmcal`` command line: parse, call the library, print.

Each subcommand lives in a module of :mod:`rcmcal.cli.commands` with a ``register(subparsers)``
function; heavy imports happen inside the command, never at start-up. A command whose arguments
need the library's defaults (Pinocchio behind them) adds them when it is used:
``sub.add_parser(NAME, configure=add_arguments)``, so building the parser and ``rcmcal --help``
import neither Pinocchio nor OpenCV.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import signal
import sys
import warnings
from collections.abc import Callable, Sequence
from types import FrameType
from typing import Any, NoReturn, TextIO

from rcmcal import __version__
from rcmcal.errors import RcmcalError

COMMAND_MODULES = (
    "rcmcal.cli.commands.listing",
    "rcmcal.cli.commands.trajectory",
    "rcmcal.cli.commands.mount",
    "rcmcal.cli.commands.protocol",
    "rcmcal.cli.commands.vision",
    "rcmcal.cli.commands.simulate",
    "rcmcal.cli.commands.calibrate",
    "rcmcal.cli.commands.record",
    "rcmcal.cli.commands.study",
    "rcmcal.cli.commands.train",
    "rcmcal.cli.commands.scaffold",
)


class _Parser(argparse.ArgumentParser):
    """argparse with one-line usage errors (exit code 2), as every other bad input.

    ``configure(parser)``, when given, adds the arguments the first time the parser parses or
    formats its help or usage (a subcommand's: only when that command is used).
    """

    def __init__(
        self,
        *args: Any,
        configure: Callable[[argparse.ArgumentParser], None] | None = None,
        **kwargs: Any,
    ) -> None:
        super().__init__(*args, **kwargs)
        self._configure = configure

    def _configured(self) -> None:
        configure, self._configure = self._configure, None
        if configure is not None:
            configure(self)

    def parse_known_args(
        self, args: Sequence[str] | None = None, namespace: argparse.Namespace | None = None
    ) -> tuple[argparse.Namespace, list[str]]:
        self._configured()
        return super().parse_known_args(args, namespace)

    def format_usage(self) -> str:
        self._configured()
        return super().format_usage()

    def format_help(self) -> str:
        self._configured()
        return super().format_help()

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"rcmcal: error: {message} (see `{self.prog} --help`)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="rcmcal",
        description="Calibrate software-RCM surgical robots: analysis, protocol, vision, loop.",
    )
    parser.add_argument("--version", action="version", version=f"rcmcal {__version__}")
    parser.add_argument("-v", "--verbose", action="store_true", help="log progress details")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name in COMMAND_MODULES:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name == name:  # a command module not written yet
                continue
            raise
        module.register(sub)
    return parser


def _show_warning(
    message: Warning | str,
    category: type[Warning],
    filename: str,
    lineno: int,
    file: TextIO | None = None,
    line: str | None = None,
) -> None:
    print(f"rcmcal: warning: {message}", file=sys.stderr)


def _terminate(signum: int, frame: FrameType | None) -> NoReturn:
    """SIGTERM ends a run like Ctrl-C: outputs are written atomically, so nothing is left."""
    raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> int:
    """Run one ``rcmcal`` command; SIGTERM is handled like Ctrl-C while it runs."""
    previous = signal.getsignal(signal.SIGTERM)
    if previous is signal.SIG_DFL:
        signal.signal(signal.SIGTERM, _terminate)
    try:
        return _main(argv)
    finally:
        if previous is signal.SIG_DFL:
            signal.signal(signal.SIGTERM, previous)


def _main(argv: list[str] | None) -> int:
    warnings.showwarning = _show_warning
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(
        level=logging.INFO if args.verbose else logging.WARNING,
        format="rcmcal: %(message)s",
    )
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except RcmcalError as exc:  # one line, even when a name in it holds a newline
        message = str(exc).replace("\r", "\\r").replace("\n", "\\n")
        print(f"rcmcal: error: {message}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("rcmcal: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0
    except OSError as exc:  # a file that vanished or cannot be read between checks and use
        where = f": {exc.filename}" if exc.filename else ""
        print(f"rcmcal: error: {exc.strerror or exc}{where}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
