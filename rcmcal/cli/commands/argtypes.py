"""argparse ``type=`` converters for numbers: finite, in range, integers where counts are meant.

A bad value becomes argparse's one-line usage error (exit code 2), e.g.
``argument --tolerance-mm: 'nan' is not a finite number``.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable

#: Counts and seeds above this are refused: they only ever come from a typo or a fuzzer.
MAX_COUNT = 10**9


def _number(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
    return value


def finite(text: str) -> float:
    """Any finite number."""
    return _number(text)


def positive(text: str) -> float:
    """A finite number > 0."""
    value = _number(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be greater than 0")
    return value


def non_negative(text: str) -> float:
    """A finite number >= 0."""
    value = _number(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"{text!r} must not be negative")
    return value


def fraction(text: str) -> float:
    """A number in the open interval (0, 1)."""
    value = _number(text)
    if not 0 < value < 1:
        raise argparse.ArgumentTypeError(f"{text!r} must lie between 0 and 1")
    return value


def within(low: float, high: float) -> Callable[[str], float]:
    """A finite number in ``(low, high]`` (a physical bound: beyond it, a typo)."""

    def convert(text: str) -> float:
        value = _number(text)
        if not low < value <= high:
            raise argparse.ArgumentTypeError(f"{text!r} must be above {low:g} and at most {high:g}")
        return value

    convert.__name__ = "number"
    return convert


def integer(low: int = 0, high: int = MAX_COUNT) -> Callable[[str], int]:
    """An integer within ``[low, high]`` (``--seed``: ``integer(0)``, counts: ``integer(1)``)."""

    def convert(text: str) -> int:
        try:
            value = int(text.strip())
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f"{text!r} must lie between {low} and {high}")
        return value

    convert.__name__ = "integer"  # argparse names the type in its messages
    return convert


count = integer(1)
#: Tolerances, with the protocol file's bounds (:mod:`rcmcal.analysis.protocol_io`): mm, deg.
tolerance_mm = within(1e-6, 1e3)
tolerance_deg = within(1e-6, 180.0)
seed = integer(0, 2**32 - 1)


def plugin_name(text: str) -> str:
    """A driver's or segmenter's registered name: not empty, no surrounding blanks.

    An empty name is refused rather than read as "none given": ``--tracker-driver ''`` must
    never fall back to the simulated cameras on a rig that was meant to be measured.
    """
    if not text.strip():
        raise argparse.ArgumentTypeError(
            "an empty name; give a registered name (`rcmcal plugins` lists them)"
        )
    if text != text.strip():
        raise argparse.ArgumentTypeError(f"{text!r} has blanks around the name")
    return text


plugin_name.__name__ = "name"
