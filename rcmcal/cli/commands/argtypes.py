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


def within(low: float, high: float, unit: str = "") -> Callable[[str], float]:
    """A finite number in ``(low, high]`` (a physical bound: beyond it, a typo); ``unit``
    names the bound's unit in the message."""
    suffix = f" {unit}" if unit else ""

    def convert(text: str) -> float:
        value = _number(text)
        if not low < value <= high:
            raise argparse.ArgumentTypeError(
                f"{text!r} must be above {low:g} and at most {high:g}{suffix}"
            )
        return value

    convert.__name__ = "number"
    return convert


def between(low: float, high: float, unit: str = "") -> Callable[[str], float]:
    """A finite number in ``[low, high]`` (a physical bound); ``unit`` as in :func:`within`."""
    suffix = f" {unit}" if unit else ""

    def convert(text: str) -> float:
        value = _number(text)
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(
                f"{text!r} must lie between {low:g} and {high:g}{suffix}"
            )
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
#: Lengths and offsets on the command line (mm): 10 m, beyond any robot's reach or needle;
#: more is a typo (``1e300`` overflowed in the geometry before this bound).
MAX_LENGTH_MM = 10_000.0
length_mm = within(0.0, MAX_LENGTH_MM, "mm")
offset_mm = between(-MAX_LENGTH_MM, MAX_LENGTH_MM, "mm")
#: Times into a recording (s): 30 days, beyond any maneuver's bag.
MAX_RECORDING_S = 30 * 86_400.0
recording_s = between(0.0, MAX_RECORDING_S, "s")
#: Worker processes a command starts: 256, beyond the cores of any one machine (each worker
#: is a process of a few hundred MB; a million of them grew one process until it was killed).
MAX_WORKERS = 256
workers = integer(1, MAX_WORKERS)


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
