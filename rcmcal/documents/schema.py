"""One declarative schema for the fields of every document (rig, joint limits, tool, ...).

A document's keys are declared once, as a :class:`Schema` of :class:`Field` (kind, unit,
bounds, default); :meth:`Schema.read` checks a parsed mapping against it and returns the typed
values by key, defaults filled in, or raises the document's error with one line::

    SOURCE: PREFIX.KEY must be a finite number > 0, within [1e-06, 1000] mm, got 1e+300
    SOURCE: unknown key tolerance.positon (known: position_mm, deviation_deg); did you mean ...?

:class:`At` says where a mapping sits (the file, the error class, the dotted key prefix), so
a nested mapping is read with ``schema.read(value, at.child("cameras.xz"))`` and its messages
name ``cameras.xz.KEY``. Cross-field rules (a minimum above a maximum, a file that must exist)
stay in the reader, which raises through :meth:`At.fail` with the same phrasing.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, NoReturn

from rcmcal.documents.parse import quote

#: ``Field.default`` of a key that must be given.
REQUIRED: Any = type("Required", (), {"__repr__": lambda self: "REQUIRED"})()
KINDS = ("any", "text", "number", "integer", "boolean", "mapping", "list", "vector3", "choice")


def is_number(value: Any) -> bool:
    """An int or a float (a boolean is not a number)."""
    return not isinstance(value, bool) and isinstance(value, int | float)


def kind_of(value: Any) -> str:
    """``value``'s YAML kind as a message names it: ``list``, ``str``, ``nothing``."""
    return "nothing" if value is None else type(value).__name__


@dataclass(frozen=True)
class At:
    """Where a mapping sits in its document: ``source`` (the file, as messages show it), the
    ``error`` class the document raises and the dotted ``prefix`` of its keys."""

    source: str
    error: Callable[[str], Exception]
    prefix: str = ""

    def child(self, key: str) -> At:
        """The mapping under ``key`` (``at.child("robot")`` names ``robot.driver``)."""
        return At(self.source, self.error, f"{self.name(key)}.")

    def name(self, key: Any) -> str:
        """``key`` as messages name it: the dotted path from the document's root."""
        return f"{self.prefix}{key}"

    def fail(self, message: str) -> NoReturn:
        """Raise ``SOURCE: MESSAGE`` (one line, no chained cause)."""
        raise self.error(f"{self.source}: {message}") from None


@dataclass(frozen=True)
class Field:
    """One key of a document and what its value must be.

    Attributes:
        key: the key in the mapping.
        kind: one of :data:`KINDS`: ``text`` (a string; ``nonempty``), ``number`` (a finite
            real number within ``[low, high]`` ``unit``), ``integer`` (within ``[low, high]``),
            ``boolean``, ``mapping`` (string keys), ``list``, ``vector3`` (three numbers, each
            within ``[low, high]``), ``choice`` (one of ``choices``), ``any``.
        unit: the unit messages name (``mm``, ``rad/s or m/s``; empty: none).
        low, high: the plausible bounds (beyond them: a typo or a hostile file).
        zero: 0 is accepted besides ``[low, high]`` (a sigma that may be exactly 0).
        magnitude: the bounds hold for ``abs(value)`` (a gain of either sign).
        default: the value when the key is absent (or null, with ``null_is_absent``);
            :data:`REQUIRED` when it must be given.
        null_is_absent: a ``null`` value counts as absent (a rig's ``method:`` left empty).
        nonempty: a ``text`` must not be empty.
        choices: the values a ``choice`` takes.
        means: what a ``mapping`` holds, for its message (``of joint names``).
        hint: appended to the "is missing" message (``(a driver name, see rcmcal plugins)``).
    """

    key: str
    kind: str = "any"
    unit: str = ""
    low: float = -math.inf
    high: float = math.inf
    zero: bool = False
    magnitude: bool = False
    default: Any = REQUIRED
    null_is_absent: bool = False
    nonempty: bool = False
    choices: tuple[Any, ...] = ()
    means: str = ""
    hint: str = ""

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"field {self.key}: unknown kind {self.kind!r} (known: {KINDS})")

    def check(self, value: Any, at: At) -> Any:
        """``value`` typed (a float for a number), or ``at.fail`` naming the key."""
        name = at.name(self.key)
        if self.kind == "number":
            return self._number(value, name, at)
        if self.kind == "integer":
            if (
                isinstance(value, bool)
                or not isinstance(value, int)
                or not (self.low <= value <= self.high)
            ):
                at.fail(
                    f"{name} must be an integer from {self.low:g} to {self.high:g}, "
                    f"got {quote(value)}"
                )
            return value
        if self.kind == "text":
            if not isinstance(value, str):
                at.fail(f"{name} must be text, got {quote(value)}")
            if self.nonempty and not value.strip():
                at.fail(f"{name} must not be empty")
            return value
        if self.kind == "boolean":
            if not isinstance(value, bool):
                at.fail(f"{name} must be true or false, got {quote(value)}")
            return value
        if self.kind == "mapping":
            return mapping(value, at, name, self.means)
        if self.kind == "list":
            if not isinstance(value, list):
                at.fail(f"{name} must be a list, got {kind_of(value)}")
            return value
        if self.kind == "vector3":
            if not isinstance(value, list) or len(value) != 3 or not all(map(is_number, value)):
                at.fail(f"{name} must be a list of 3 numbers, got {quote(value)}")
            return tuple(self._number(v, f"{name}[{i}]", at) for i, v in enumerate(value))
        if self.kind == "choice" and value not in self.choices:
            known = " or ".join(str(c) for c in self.choices)
            at.fail(f"{name} must be {known}, got {quote(value)}")
        return value

    def _number(self, value: Any, name: str, at: At) -> float:
        unit = f" {self.unit}" if self.unit else ""
        if not is_number(value):
            at.fail(f"{name} must be a number{f' ({self.unit})' if self.unit else ''}, "
                    f"got {quote(value)}")  # fmt: skip
        if self.zero and value == 0:
            return 0.0
        size = abs(value) if self.magnitude else value
        # compared before float(): a 10**400 integer must not raise OverflowError
        if not (self.low <= size <= self.high and math.isfinite(size)):
            lead = "0 or " if self.zero else ""
            what = "a finite number of magnitude" if self.magnitude else "a finite number"
            positive = " > 0," if self.low > 0 and not self.magnitude else ""
            bounds = f" within [{self.low:g}, {self.high:g}]{unit}"
            if math.isinf(self.low) and math.isinf(self.high):
                what, bounds = "a finite number", ""
            at.fail(f"{name} must be {lead}{what}{positive}{bounds}, got {quote(value)}")
        return float(value)


def mapping(value: Any, at: At, name: str, means: str = "") -> Mapping[str, Any]:
    """``value`` if it is a mapping with string keys, else ``at.fail``: ``NAME must be a
    mapping (MEANS), got list``."""
    what = f"a mapping{f' {means}' if means else ''}"
    if not isinstance(value, Mapping):
        at.fail(f"{name} must be {what}, got {kind_of(value)}")
    for key in value:
        if not isinstance(key, str) or not key:
            at.fail(f"{name}: keys must be text, got {quote(key)}")
    return value


@dataclass(frozen=True)
class Schema:
    """The keys of one mapping of a document.

    Attributes:
        fields: every key it may hold.
        what: what the mapping is, for the message when it is not one (``the rig``); by
            default its dotted key.
        means: what it holds, for that message (``of joint names``).
        others: other keys are accepted and left alone (an ``rcmcal evaluate`` result, of
            which a reader needs two keys).
    """

    fields: tuple[Field, ...]
    what: str = ""
    means: str = ""
    others: bool = False

    @property
    def keys(self) -> tuple[str, ...]:
        return tuple(f.key for f in self.fields)

    def known(self, value: Mapping[str, Any], at: At) -> None:
        """Refuse the first key that is not a field: ``unknown key PREFIX.KEY (known: ...);
        did you mean PREFIX.CLOSE?``."""
        for key in value:
            if key not in self.keys and not self.others:
                close = difflib.get_close_matches(str(key), self.keys, n=1)
                hint = f"; did you mean {at.name(close[0])}?" if close else ""
                at.fail(f"unknown key {at.name(key)} (known: {', '.join(self.keys)}){hint}")

    def read(self, value: Any, at: At) -> dict[str, Any]:
        """The typed value of every field of the mapping ``value`` by key (its default when
        absent), after refusing what is not a mapping and keys that are not fields."""
        name = self.what or at.prefix.rstrip(".") or "the document"
        document = mapping(value, at, name, self.means)
        self.known(document, at)
        values: dict[str, Any] = {}
        for field in self.fields:
            given = document.get(field.key)
            if field.key not in document or (given is None and field.null_is_absent):
                if field.default is REQUIRED:
                    at.fail(
                        f"{at.name(field.key)} is missing{f' {field.hint}' if field.hint else ''}"
                    )
                values[field.key] = field.default
            else:
                values[field.key] = field.check(given, at)
        return values


class FieldReader:
    """Typed access to the fields of a parsed document (YAML or JSON): each check returns the
    value, or raises ``error`` with one line, ``PREFIX: WHERE: what is wrong``.

    Two phrasings, each its documents' own (users and tests read them): a protocol's
    ``KEY: expected a number, got 'x'`` (:meth:`key`, :meth:`mapping`, :meth:`list`,
    :meth:`string`, :meth:`number` and the checks built on them) and a robot spec's
    ``'KEY' must be a number, got str 'x'`` (:meth:`text`, :meth:`finite`, :meth:`table`).
    """

    def __init__(
        self,
        prefix: str,
        error: Callable[[str], Exception],
        largest: float = math.inf,
        most: int | None = None,
        longest: int | None = None,
    ) -> None:
        """``largest``: the default bound of :meth:`number`'s magnitude; ``most``: the default
        longest :meth:`list`; ``longest``: the longest :meth:`string` (beyond them: a typo or a
        hostile file)."""
        self.prefix = prefix
        self.error = error
        self.largest = largest
        self.most = most
        self.longest = longest

    def fail(self, *parts: str) -> NoReturn:
        """Raise the error ``PREFIX: PART: PART ...`` (the one line: no chained cause)."""
        raise self.error(": ".join((self.prefix, *parts))) from None

    @staticmethod
    def got(value: Any) -> str:
        """``value`` as a message shows it: its repr, cut to 60 characters (:func:`quote`)."""
        return quote(value)

    @staticmethod
    def shown(value: Any) -> str:
        """``value`` with its YAML type: ``str 'x'``, ``int 3``, ``null``."""
        return "null" if value is None else f"{type(value).__name__} {quote(value)}"

    @staticmethod
    def is_number(value: Any) -> bool:
        """An int or a float (a boolean is not a number)."""
        return not isinstance(value, bool) and isinstance(value, int | float)

    # -- a protocol's phrasing: ``KEY: expected ..., got VALUE`` ------------------------------

    def key(self, mapping: Mapping[str, Any], key: str, where: str, default: Any = ...) -> Any:
        """``mapping[key]``; ``default`` when absent (no default: ``WHERE KEY: missing``)."""
        if key not in mapping:
            if default is ...:
                self.fail(f"{where}{key}", "missing")
            return default
        return mapping[key]

    def mapping(self, value: Any, where: str) -> dict:
        if not isinstance(value, dict):
            self.fail(where, f"expected a mapping, got {self.got(value)}")
        return value

    def list(self, value: Any, where: str, most: int | None = None) -> list:
        most = self.most if most is None else most
        if not isinstance(value, list):
            self.fail(where, f"expected a list, got {self.got(value)}")
        if most is not None and len(value) > most:
            self.fail(where, f"expected at most {most} entries, got {len(value)}")
        return value

    def string(self, value: Any, where: str) -> str:
        if (
            not isinstance(value, str)
            or not value
            or (self.longest is not None and len(value) > self.longest)
        ):
            self.fail(where, f"expected a non-empty string, got {self.got(value)}")
        return value

    def number(
        self, value: Any, where: str, low: float | None = None, high: float | None = None
    ) -> float:
        """A finite number within ``[low, high]`` (default: within ``largest`` of 0)."""
        low = -self.largest if low is None else low
        high = self.largest if high is None else high
        if not self.is_number(value):
            self.fail(where, f"expected a number, got {self.got(value)}")
        if not math.isfinite(value):
            self.fail(where, f"expected a finite number, got {self.got(value)}")
        if not low <= value <= high:
            self.fail(where, f"expected a number within [{low:g}, {high:g}], got {quote(value)}")
        return float(value)

    def positive(self, value: Any, where: str, high: float | None = None) -> float:
        number = self.number(value, where, high=high)
        if number <= 0:
            self.fail(where, f"expected a positive number, got {quote(value)}")
        return number

    def integer(self, value: Any, where: str, low: int, high: int) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            self.fail(where, f"expected an integer, got {self.got(value)}")
        if not low <= value <= high:
            self.fail(where, f"expected an integer within [{low}, {high}], got {quote(value)}")
        return value

    def boolean(self, value: Any, where: str) -> bool:
        if not isinstance(value, bool):
            self.fail(where, f"expected true or false, got {self.got(value)}")
        return value

    def vector(self, value: Any, where: str) -> tuple[float, float, float]:
        """Three finite numbers, not all zero."""
        items = self.list(value, where, most=3)
        if len(items) != 3:
            self.fail(where, f"expected three numbers, got {self.got(value)}")
        vector = tuple(self.number(v, f"{where}[{i}]") for i, v in enumerate(items))
        if not any(vector):
            self.fail(where, "must not be zero")
        return vector

    # -- a robot spec's phrasing: ``'KEY' must be ..., got TYPE VALUE`` -------------------------

    def text(self, data: Mapping[str, Any], key: str, default: str | None = None) -> str:
        """The stripped non-empty string ``data[key]``; ``default`` when absent (no default:
        the key is required)."""
        if key not in data:
            if default is None:
                self.fail(f"missing required key {key!r}")
            return default
        value = data[key]
        if not isinstance(value, str) or not value.strip():
            self.fail(f"{key!r} must be a non-empty string, got {self.shown(value)}")
        return value.strip()

    def finite(self, value: Any, where: str) -> float:
        """A finite number; ``where`` names it in the message (``'home.elbow'``)."""
        if not self.is_number(value):
            self.fail(f"{where} must be a number, got {self.shown(value)}")
        if not math.isfinite(value):
            self.fail(f"{where} must be finite, got {quote(value)}")
        return float(value)

    def table(self, data: Mapping[str, Any], key: str) -> Mapping[str, Any]:
        """The mapping ``data[key]`` with string keys (absent or empty: ``{}``)."""
        value = data.get(key) or {}
        if not isinstance(value, Mapping):
            self.fail(f"{key!r} must be a mapping (name: value), got {self.shown(value)}")
        for name in value:
            if not isinstance(name, str):
                self.fail(f"{key!r}: keys must be strings, got {self.shown(name)}")
        return value
