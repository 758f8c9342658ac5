"""The two seeds of a simulated or rehearsed run, and the flag they replace.

``--assembly-seed N`` draws the physical robot's random instrument assembly (the ``sim`` robot,
the ``pybullet`` dry run); ``--noise-seed N`` seeds the simulated cameras' image noise and
lighting. The old ``--seed``, which meant the one in ``calibrate`` and the other in
``simulate``, is refused with a line naming both.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from typing import Any

from rcmcal.cli.commands.argtypes import seed

REPLACED = (
    "--seed was split in two: --assembly-seed N draws the physical robot's random instrument "
    "assembly, --noise-seed N the simulated cameras' noise"
)


class _Refused(argparse.Action):
    """A flag that no longer exists: one usage error naming what replaced it."""

    def __init__(self, option_strings: Sequence[str], dest: str, **kwargs: Any) -> None:
        super().__init__(option_strings, dest, nargs="?", help=argparse.SUPPRESS)

    def __call__(
        self,
        parser: argparse.ArgumentParser,
        namespace: argparse.Namespace,
        values: Any,
        option_string: str | None = None,
    ) -> None:
        parser.error(REPLACED)


def add_seed_arguments(
    group: argparse._ArgumentGroup | argparse.ArgumentParser,
    assembly_help: str,
    noise_help: str,
    noise_default: int | None = None,
) -> None:
    """``--assembly-seed``, ``--noise-seed`` and the refused ``--seed``."""
    group.add_argument("--assembly-seed", type=seed, metavar="N", help=assembly_help)
    group.add_argument(
        "--noise-seed", type=seed, default=noise_default, metavar="N", help=noise_help
    )
    group.add_argument("--seed", action=_Refused, dest="_old_seed")
