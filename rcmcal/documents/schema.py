"""One declarative schema for the fields of every document rcmcal reads.

A document's keys are declared once, as a :class:`Schema` of :class:`Field` (kind, unit,
bounds, default); :meth:`Schema.read` checks a parsed mapping against it and returns the typed
values by key, defaults filled in, or raises the document's error with one line::

    rig.yaml: tolerance.position_mm must be a finite number > 0, within [1e-06, 1000] mm, got 1e+300
    rig.yaml: unknown key tolerance.positon (known: position_mm, deviation_deg); did you mean ...?

:class:`At` says where a mapping sits (the file, the error class, the key prefix and the
document's :class:`Phrasing`), so a nested mapping is read with
``schema.read(value, at.child("cameras.xz"))`` and its messages name ``cameras.xz.KEY``. A
single value (a list's entry) is checked with ``field.check(value, at)``. Cross-field rules (a
minimum above a maximum, a file that must exist) stay in the reader, which raises through
:meth:`At.fail` or :meth:`At.wrong` with the same phrasing.

Each document family keeps the phrasing its users and tests know (:data:`MUST`: rig, limits,
tool, study files; :data:`EXPECTED`: protocols; :data:`QUOTED`: robot specs); the checks and
their bounds are the same for all.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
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


def shown(value: Any) -> str:
    """``value`` with its YAML type: ``str 'x'``, ``int 3``, ``null``."""
    return "null" if value is None else f"{type(value).__name__} {quote(value)}"


@dataclass(frozen=True)
class Phrasing:
    """How one family of documents words its refusals (``{name}``: the key, ``{what}``: what
    it must be, ``{value}``: the value given)."""

    wrong: str
    missing: str
    unknown: str
    close: str
    #: the key as messages name it (the dotted path, or quoted)
    name: Callable[[str], str]
    #: the value as messages show it
    value: Callable[[Any], str]
    #: what a ``text`` field must be
    text: str


#: ``KEY must be a number, got 'x'`` (rig, joint limits, tool, camera and study files).
MUST = Phrasing(
    "{name} must be {what}, got {value}",
    "{name} is missing{hint}",
    "unknown key {name} (known: {known}){close}",
    "; did you mean {close}?",
    str,
    quote,
    "text",
)
#: ``KEY: expected a number, got 'x'`` (protocols).
EXPECTED = replace(
    MUST,
    wrong="{name}: expected {what}, got {value}",
    missing="{name}: missing",
    text="a non-empty string",
)
#: ``'KEY' must be a number, got str 'x'`` (robot specs).
QUOTED = Phrasing(
    "{name} must be {what}, got {value}",
    "missing required key {name}",
    "unknown key {name}{close}; known keys: {known}",
    " (did you mean {close}?)",
    quote,
    shown,
    "a non-empty string",
)


@dataclass(frozen=True)
class At:
    """Where a value sits in its document: ``source`` (the file, as messages show it), the
    ``error`` class the document raises, the ``prefix`` of its keys and the ``phrasing``."""

    source: str
    error: Callable[[str], Exception]
    prefix: str = ""
    phrasing: Phrasing = MUST

    def child(self, key: Any) -> At:
        """The mapping under ``key`` (``at.child("robot")`` names ``robot.driver``)."""
        return replace(self, prefix=f"{self.prefix}{key}.")

    def name(self, key: Any) -> str:
        """``key`` as messages name it: the path from the document's root, phrased; quoted
        when a key holds a newline or another unprintable character (a refusal is one line)."""
        path = f"{self.prefix}{key}"
        return self.phrasing.name(path) if path.isprintable() else quote(path)

    def fail(self, message: str) -> NoReturn:
        """Raise ``SOURCE: MESSAGE`` (one line, no chained cause)."""
        raise self.error(f"{self.source}: {message}") from None

    def wrong(self, key: Any, what: str, value: Any) -> NoReturn:
        """Raise ``SOURCE: KEY must be WHAT, got VALUE`` in the document's phrasing."""
        shown_value = value.text if isinstance(value, Said) else self.phrasing.value(value)
        self.fail(self.phrasing.wrong.format(name=self.name(key), what=what, value=shown_value))

    def missing(self, key: str, hint: str = "") -> NoReturn:
        """Raise ``SOURCE: KEY is missing HINT`` in the document's phrasing."""
        self.fail(self.phrasing.missing.format(name=self.name(key), hint=f" {hint}" * bool(hint)))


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
        positive: a number must be above 0 (and at most ``high``); ``low`` is not used.
        zero: 0 is accepted besides ``[low, high]`` (a sigma that may be exactly 0).
        magnitude: the bounds hold for ``abs(value)`` (a gain of either sign).
        most: the most entries of a ``list``, or characters of a ``text``.
        default: the value when the key is absent (or null, with ``null_is_absent``);
            :data:`REQUIRED` when it must be given.
        null_is_absent: a ``null`` value counts as absent (a rig's ``method:`` left empty).
        nonempty: a ``text`` must not be empty (or only spaces).
        choices: the values a ``choice`` takes.
        means: what a ``mapping`` holds, for its message (``of joint names``).
        hint: appended to the "is missing" message (``(a driver name, see rcmcal plugins)``).
    """

    key: str
    kind: str = "any"
    unit: str = ""
    low: float = -math.inf
    high: float = math.inf
    positive: bool = False
    zero: bool = False
    magnitude: bool = False
    most: int | None = None
    default: Any = REQUIRED
    null_is_absent: bool = False
    nonempty: bool = False
    choices: tuple[Any, ...] = ()
    means: str = ""
    hint: str = ""

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"field {self.key}: unknown kind {self.kind!r} (known: {KINDS})")

    def check(self, value: Any, at: At, key: Any = None) -> Any:
        """``value`` typed (a float for a number, a tuple for a vector), or ``at.wrong``
        naming ``key`` (default: this field's key) under ``at``'s prefix."""
        key = self.key if key is None else key
        if self.kind == "number":
            return self._number(value, key, at)
        if self.kind == "integer":
            if isinstance(value, bool) or not isinstance(value, int):
                at.wrong(key, "an integer", value)
            if not self.low <= value <= self.high:
                at.wrong(key, f"an integer within [{self.low:g}, {self.high:g}]", value)
            return value
        if self.kind == "text":
            return self._text(value, key, at)
        if self.kind == "boolean":
            if not isinstance(value, bool):
                at.wrong(key, "true or false", value)
            return value
        if self.kind == "mapping":
            return mapping(value, at, key, self.means)
        if self.kind == "list":
            if not isinstance(value, list):
                at.wrong(key, "a list", value)
            if self.most is not None and len(value) > self.most:
                at.wrong(key, f"a list of at most {self.most} entries", Said(f"{len(value)}"))
            return value
        if self.kind == "vector3":
            if not isinstance(value, list) or len(value) != 3:
                at.wrong(key, "a list of 3 numbers", value)
            return tuple(self._number(v, f"{key}[{i}]", at) for i, v in enumerate(value))
        if self.kind == "choice" and value not in self.choices:
            at.wrong(key, " or ".join(str(c) for c in self.choices), value)
        return value

    def _text(self, value: Any, key: Any, at: At) -> str:
        words = at.phrasing.text
        if not isinstance(value, str):
            at.wrong(key, words, value)
        if self.nonempty and not value.strip():
            if words == "text":
                at.fail(f"{at.name(key)} must not be empty")
            at.wrong(key, words, value)
        if self.most is not None and len(value) > self.most:
            at.wrong(key, f"{words} of at most {self.most} characters", value)
        return value

    def _number(self, value: Any, key: Any, at: At) -> float:
        if not is_number(value):
            at.wrong(key, "a number", value)
        if self.zero and value == 0:
            return 0.0
        size = abs(value) if self.magnitude else value
        # compared before float(): a 10**400 integer must not raise OverflowError
        if self.positive:
            ok = 0 < size <= self.high
            bounds = f" within (0, {self.high:g}]" if math.isfinite(self.high) else ""
        else:
            ok = self.low <= size <= self.high
            bounded = math.isfinite(self.low) or math.isfinite(self.high)
            bounds = f" within [{self.low:g}, {self.high:g}]" if bounded else ""
        if not (ok and math.isfinite(size)):
            lead = "0 or " if self.zero else ""
            what = "a finite number of magnitude" if self.magnitude else "a finite number"
            above = ""
            if (self.positive or self.low > 0) and not self.magnitude:
                above = " > 0," if bounds else " > 0"
            unit = (f" {self.unit}" if bounds else f" ({self.unit})") if self.unit else ""
            at.wrong(key, f"{lead}{what}{above}{bounds}{unit}", value)
        return float(value)


def mapping(value: Any, at: At, key: Any, means: str = "") -> Mapping[str, Any]:
    """``value`` if it is a mapping with string keys, else ``at.wrong``: ``KEY must be a
    mapping MEANS, got list``."""
    if not isinstance(value, Mapping):
        at.wrong(key, f"a mapping{f' {means}' if means else ''}", Said(kind_of(value)))
    for name in value:
        if not isinstance(name, str) or not name:
            at.fail(f"{at.name(key)}: keys must be text, got {quote(name)}")
    return value


class Said:
    """What a message shows instead of the value itself (``got list``, ``got 5``: its kind,
    its length)."""

    def __init__(self, text: str) -> None:
        self.text = text


@dataclass(frozen=True)
class Schema:
    """The keys of one mapping of a document.

    Attributes:
        fields: every key it may hold.
        what: what the mapping is, for the message when it is not one (``the rig``); by
            default its key.
        means: what it holds, for that message (``of joint names``).
        others: other keys are accepted and left alone (an ``rcmcal evaluate`` result, of
            which a reader needs two keys; a protocol, which other versions extend).
    """

    fields: tuple[Field, ...]
    what: str = ""
    means: str = ""
    others: bool = False

    @property
    def keys(self) -> tuple[str, ...]:
        return tuple(f.key for f in self.fields)

    def field(self, key: str) -> Field:
        """The field of ``key``."""
        return self.fields[self.keys.index(key)]

    def known(self, value: Mapping[str, Any], at: At) -> None:
        """Refuse the first key that is not a field (``unknown key KEY (known: ...); did you
        mean CLOSE?`` in the document's phrasing)."""
        if self.others:
            return
        for key in value:
            if key not in self.keys:
                close = difflib.get_close_matches(str(key), self.keys, n=1)
                hint = at.phrasing.close.format(close=at.name(close[0])) if close else ""
                known = ", ".join(self.keys)
                at.fail(at.phrasing.unknown.format(name=at.name(key), known=known, close=hint))

    def read(self, value: Any, at: At) -> dict[str, Any]:
        """The typed value of every field of the mapping ``value`` by key (its default when
        absent), after refusing what is not a mapping and keys that are not fields."""
        if self.what and not isinstance(value, Mapping):
            at.fail(at.phrasing.wrong.format(
                name=self.what, what=f"a mapping{f' {self.means}' if self.means else ''}",
                value=kind_of(value)))  # fmt: skip
        name = at.prefix[:-1] if at.prefix.endswith(".") else "the document"
        document = mapping(value, replace(at, prefix=""), name, self.means)
        self.known(document, at)
        values: dict[str, Any] = {}
        for field in self.fields:
            given = document.get(field.key)
            if field.key not in document or (given is None and field.null_is_absent):
                if field.default is REQUIRED:
                    at.missing(field.key, field.hint)
                default = field.default
                values[field.key] = default.copy() if isinstance(default, dict | list) else default
            else:
                values[field.key] = field.check(given, at)
        return values
