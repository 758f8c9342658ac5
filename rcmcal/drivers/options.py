"""Options a driver declares, and the parsing of ``K=V`` strings into typed values.

A driver plugin lists its options as :class:`DriverOption` (name, type, unit, default, help);
``--robot-option K=V``, ``--camera-option PLANE:K=V`` and the rig file go through
:func:`parse_options`, so every driver gets the same checks and messages.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from rcmcal.errors import RcmcalError

_TYPES = {"str": str, "int": int, "float": float, "bool": bool}
_TRUE = {"1", "true", "yes", "on"}
_FALSE = {"0", "false", "no", "off"}


class DriverOptionError(RcmcalError):
    """A driver option that is unknown, malformed or out of range."""


@dataclass(frozen=True)
class DriverOption:
    """One option of a driver.

    Attributes:
        name: the key (``exposure_us``).
        type: ``"str"``, ``"int"``, ``"float"`` or ``"bool"``.
        default: the value when not given (``None``: no default, optional).
        unit: the unit of a number, shown in listings (``"us"``, ``"dB"``; empty if none).
        help: one line for ``rcmcal plugins``.
        choices: allowed values (strings), when the set is closed.
        minimum: smallest allowed number (inclusive), when bounded.
        maximum: largest allowed number (inclusive), when bounded.
    """

    name: str
    type: str
    default: Any = None
    unit: str = ""
    help: str = ""
    choices: tuple[str, ...] = ()
    minimum: float | None = None
    maximum: float | None = None

    def __post_init__(self) -> None:
        if self.type not in _TYPES:
            raise ValueError(f"option {self.name!r}: type must be one of {sorted(_TYPES)}")

    def parse(self, value: Any, driver: str) -> Any:
        """``value`` (text from the command line, or a YAML scalar) as this option's type."""
        where = f"driver {driver!r} option {self.name!r}"
        parsed = _convert(value, self.type, where)
        if self.choices and str(parsed) not in self.choices:
            raise DriverOptionError(f"{where}: {value!r} is not one of {', '.join(self.choices)}")
        if isinstance(parsed, float | int) and not isinstance(parsed, bool):
            if self.minimum is not None and parsed < self.minimum:
                raise DriverOptionError(f"{where}: {value!r} is below {self.minimum:g}")
            if self.maximum is not None and parsed > self.maximum:
                raise DriverOptionError(f"{where}: {value!r} is above {self.maximum:g}")
        return parsed

    def to_json(self) -> dict[str, Any]:
        """The listing row of ``rcmcal plugins --json``."""
        return {
            "name": self.name,
            "type": self.type,
            "unit": self.unit,
            "default": self.default,
            "help": self.help,
            "choices": list(self.choices),
        }


def _convert(value: Any, kind: str, where: str) -> Any:
    if kind == "bool":
        if isinstance(value, bool):
            return value
        text = str(value).strip().lower()
        if text in _TRUE | _FALSE:
            return text in _TRUE
        raise DriverOptionError(f"{where}: {value!r} is not a boolean (true/false)")
    if kind == "str":
        if isinstance(value, str | int) and not isinstance(value, bool):
            return str(value)
        raise DriverOptionError(f"{where}: {value!r} is not text")
    if isinstance(value, bool):
        raise DriverOptionError(f"{where}: {value!r} is a boolean, not a number")
    try:
        number = int(str(value).strip()) if kind == "int" else float(value)
    except (TypeError, ValueError):
        raise DriverOptionError(
            f"{where}: {value!r} is not {'an integer' if kind == 'int' else 'a number'}"
        ) from None
    if kind == "float" and not math.isfinite(number):
        raise DriverOptionError(f"{where}: {value!r} is not a finite number")
    return number


def split_option(text: str, flag: str) -> tuple[str, str]:
    """``"K=V"`` -> ``("K", "V")``."""
    key, sep, value = text.partition("=")
    if not sep or not key.strip():
        raise DriverOptionError(f"{flag}: {text!r} is not KEY=VALUE")
    return key.strip(), value.strip()


def split_plane_option(text: str, flag: str) -> tuple[str | None, str, str]:
    """``"PLANE:K=V"`` -> ``("PLANE", "K", "V")``; ``"K=V"`` -> ``(None, "K", "V")`` (every plane)."""
    head, sep, rest = text.partition(":")
    if sep and "=" not in head:
        key, value = split_option(rest, flag)
        return head.strip(), key, value
    key, value = split_option(text, flag)
    return None, key, value


def parse_options(
    declared: Sequence[DriverOption],
    given: Mapping[str, Any] | Iterable[tuple[str, Any]],
    driver: str,
) -> dict[str, Any]:
    """Typed options of ``driver``: the declared defaults, overridden by ``given``.

    Raises:
        DriverOptionError: an unknown key (with the closest known one), or a bad value.
    """
    known = {option.name: option for option in declared}
    values = {option.name: option.default for option in declared}
    items = given.items() if isinstance(given, Mapping) else given
    for key, value in items:
        if key not in known:
            close = difflib.get_close_matches(key, list(known), n=1)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            names = ", ".join(sorted(known)) or "none"
            raise DriverOptionError(
                f"driver {driver!r} has no option {key!r} (its options: {names}){hint}"
            )
        values[key] = known[key].parse(value, driver)
    return values
