"""The ``rcmcal`` parser: one subparser per module of :mod:`rcmcal.cli.commands`.

Each subcommand lives in a module of :mod:`rcmcal.cli.commands` with a ``register(subparsers)``
function; heavy imports happen inside the command, never at start-up. A command whose arguments
need the library's defaults (Pinocchio behind them) adds them when it is used:
``sub.add_parser(NAME, configure=add_arguments)``, so building the parser and ``rcmcal --help``
import neither Pinocchio nor OpenCV.
"""

from __future__ import annotations

import argparse
import importlib
from collections.abc import Callable, Sequence
from typing import Any, NoReturn

from rcmcal import __version__

COMMAND_MODULES = (
    "rcmcal.cli.commands.listing",
    "rcmcal.cli.commands.trajectory",
    "rcmcal.cli.commands.mount",
    "rcmcal.cli.commands.protocol",
    "rcmcal.cli.commands.vision",
    "rcmcal.cli.commands.pivot",
    "rcmcal.cli.commands.simulate",
    "rcmcal.cli.commands.calibrate",
    "rcmcal.cli.commands.verify",
    "rcmcal.cli.commands.history",
    "rcmcal.cli.commands.record",
    "rcmcal.cli.commands.study",
    "rcmcal.cli.commands.train",
    "rcmcal.cli.commands.scaffold",
)


class Parser(argparse.ArgumentParser):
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
    parser = Parser(
        prog="rcmcal",
        description="Calibrate software-RCM surgical robots: analysis, protocol, vision, loop.",
    )
    parser.add_argument("--version", action="version", version=f"rcmcal {__version__}")
    parser.add_argument("-v", "--verbose", action="store_true", help="log progress details")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    for name in COMMAND_MODULES:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name == name:  # a command module not written yet
                continue
            raise
        module.register(sub)
    return parser
