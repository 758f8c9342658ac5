"""YAML and JSON documents parsed safely, and written as strict JSON.

:func:`read_yaml_file` and :func:`read_json_file` read a regular file within a size
limit (:mod:`rcmcal.files`), then bound its nesting (:data:`MAX_DEPTH`) and, for YAML, its
alias expansion (:data:`MAX_NODES`) before anything is built. Every refusal is one line that
names the document and the path.

:func:`quote` shows a value in a message in bounded time whatever its size.
"""

from __future__ import annotations

import json
import math
import os
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

from rcmcal.files import MAX_DOCUMENT_BYTES, cut, read_text_file

#: Deepest nesting of lists and mappings in a document (rcmcal's own go 6 deep).
MAX_DEPTH = 64
#: Most nodes a YAML document may hold once its aliases are expanded (a protocol: ~4000).
MAX_NODES = 200_000
#: Longest prefix of a value quoted in an error message, characters.
QUOTE_CHARS = 60


def _refuse(error: Callable[[str], Exception], message: str) -> NoReturn:
    raise error(message) from None


def quote(value: Any, limit: int = QUOTE_CHARS) -> str:
    """``repr(value)`` cut to ``limit`` characters, in time bounded by ``limit`` whatever the
    value's size (a list of a billion entries, a 10**400 integer, a shared-alias tree)."""
    parts: list[str] = []
    budget = [limit + 4]

    def put(text: str) -> bool:
        parts.append(text[: budget[0]])
        budget[0] -= len(text)
        return budget[0] > 0

    def walk(item: Any) -> bool:
        if isinstance(item, list | tuple | dict):
            opening, closing = (
                ("{", "}") if isinstance(item, dict) else "[]" if isinstance(item, list) else "()"
            )
            if not put(opening):
                return False
            pairs = item.items() if isinstance(item, dict) else ((None, v) for v in item)
            for i, (key, entry) in enumerate(pairs):
                if (i and not put(", ")) or (key is not None and not (walk(key) and put(": "))):
                    return False
                if not walk(entry):
                    return False
            return put(closing)
        if isinstance(item, int) and not isinstance(item, bool) and item.bit_length() > 128:
            return put(f"<an integer of about {int(item.bit_length() * 0.30103)} digits>")
        if isinstance(item, str | bytes) and len(item) > limit:
            return put(repr(item[: limit + 1]))
        return put(repr(item))

    walk(value)
    text = "".join(parts)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _jsonable(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def finite_or_none(document: Any) -> Any:
    """``document`` with every non-finite float (NaN, +-inf) replaced by ``None`` (JSON null):
    JSON has no NaN, and a reader must see "no value", not a number."""
    if isinstance(document, float | np.floating):
        return float(document) if math.isfinite(document) else None
    if isinstance(document, dict):
        return {k: finite_or_none(v) for k, v in document.items()}
    if isinstance(document, list | tuple):
        return [finite_or_none(v) for v in document]
    if isinstance(document, np.ndarray):
        return finite_or_none(document.tolist())
    return document


def to_json_text(document: Any) -> str:
    """Strict JSON text (non-finite numbers as null), indented, with a final newline."""
    return json.dumps(finite_or_none(document), indent=2, default=_jsonable, allow_nan=False) + "\n"


def _yaml_loader() -> type:
    import yaml

    base = getattr(yaml, "CSafeLoader", yaml.SafeLoader)  # libyaml when available

    class DocumentLoader(base):  # type: ignore[misc, valid-type]
        """PyYAML's safe loader, with YAML 1.2 floats (``1e5``, ``1.0e308``: PyYAML's YAML 1.1
        reads them as strings)."""

    DocumentLoader.add_implicit_resolver(
        "tag:yaml.org,2002:float",
        re.compile(r"^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
        list("-+0123456789"),
    )
    return DocumentLoader


#: The loader :func:`parse_yaml` uses by default (see :func:`yaml_loader`).
_LOADERS: dict[str, type] = {}


def yaml_loader() -> type:
    """The safe YAML loader class of every document (subclass it to add a tag)."""
    if "default" not in _LOADERS:
        _LOADERS["default"] = _yaml_loader()
    return _LOADERS["default"]


def _check_structure(text: str, source: str, error: Callable[[str], Exception]) -> None:
    """Refuse a YAML text nested over :data:`MAX_DEPTH` or expanding (through aliases) to more
    than :data:`MAX_NODES` nodes, from its event stream alone: nothing is built."""
    import yaml

    starts = (yaml.SequenceStartEvent, yaml.MappingStartEvent)
    ends = (yaml.SequenceEndEvent, yaml.MappingEndEvent)
    anchors: dict[str, int] = {}
    stack: list[tuple[int, str | None]] = []  # (nodes so far, anchor) per open collection
    total = 0
    for event in yaml.parse(text, Loader=yaml_loader()):
        if isinstance(event, starts):
            if len(stack) >= MAX_DEPTH:
                _refuse(error, f"{source}: nested deeper than {MAX_DEPTH} levels")
            stack.append((1, event.anchor))
            continue
        if isinstance(event, ends):
            weight, anchor = stack.pop()
        elif isinstance(event, yaml.AliasEvent):
            weight, anchor = anchors.get(event.anchor, 1), None
        elif isinstance(event, yaml.ScalarEvent):
            weight, anchor = 1, event.anchor
        else:
            continue
        if anchor is not None:
            anchors[anchor] = weight
        if stack:
            stack[-1] = (stack[-1][0] + weight, stack[-1][1])
        else:
            total += weight
        if total + sum(w for w, _ in stack) > MAX_NODES:
            _refuse(
                error,
                f"{source}: expands to more than {MAX_NODES} values through its aliases "
                "(an alias bomb?)",
            )


def parse_yaml(
    text: str, source: str, error: Callable[[str], Exception], loader: type | None = None
) -> Any:
    """The YAML document of ``text`` (from ``source``, which errors name), loaded safely:
    depth and alias expansion bounded (:func:`_check_structure`), no Python tags.

    Raises:
        ``error``: one line, ``SOURCE: not valid YAML (...)`` or the bound exceeded.
    """
    import yaml

    try:
        _check_structure(text, source, error)
        return yaml.load(text, Loader=loader or yaml_loader())  # noqa: S506 - a SafeLoader
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        problem = getattr(exc, "problem", None) or (str(exc).splitlines() or ["?"])[0]
        _refuse(error, f"{source}: not valid YAML{where} ({cut(problem)})")
    except (RecursionError, ValueError, OverflowError) as exc:
        _refuse(error, f"{source}: not valid YAML ({cut(str(exc))})")


def read_yaml_file(
    path: str | os.PathLike,
    what: str,
    error: Callable[[str], Exception],
    limit: int = MAX_DOCUMENT_BYTES,
    loader: type | None = None,
) -> Any:
    """The YAML document of the regular file ``path``, or ``error`` with one line naming
    ``what`` (e.g. "rig file") and the path: not a regular file, larger than ``limit`` bytes,
    not UTF-8, not valid YAML, too deep or an alias bomb (see :func:`parse_yaml`)."""
    text = read_text_file(path, what, error, limit)
    return parse_yaml(text, f"{what} {os.fspath(path)}", error, loader)


def _no_constant(name: str) -> float:
    raise ValueError(f"{name} is not a number JSON allows")


def _depth(document: Any) -> int:
    """The nesting depth of a parsed document (iterative: no recursion)."""
    deepest, todo = 0, [(document, 0)]
    while todo:
        node, depth = todo.pop()
        if isinstance(node, dict | list):
            deepest = max(deepest, depth + 1)
            if deepest > MAX_DEPTH:
                return deepest
            todo.extend((v, depth + 1) for v in (node.values() if isinstance(node, dict) else node))
    return deepest


def parse_json(text: str, source: str, error: Callable[[str], Exception]) -> Any:
    """Strict JSON (no NaN or Infinity; integers of at most 30 digits; nesting bounded)."""

    def integer(digits: str) -> int:
        if len(digits.lstrip("-")) > 30:
            raise ValueError(f"an integer of {len(digits)} digits")
        return int(digits)

    try:
        document = json.loads(text, parse_constant=_no_constant, parse_int=integer)
    except RecursionError:
        _refuse(error, f"{source}: not JSON (nested deeper than {MAX_DEPTH} levels)")
    except ValueError as exc:
        _refuse(error, f"{source}: not JSON ({cut((str(exc).splitlines() or ['?'])[0])})")
    if _depth(document) > MAX_DEPTH:
        _refuse(error, f"{source}: not JSON (nested deeper than {MAX_DEPTH} levels)")
    return document


def read_json_file(
    path: str | os.PathLike,
    what: str,
    error: Callable[[str], Exception],
    limit: int = MAX_DOCUMENT_BYTES,
) -> Any:
    """The JSON document of the regular file ``path`` (:func:`read_text_file`, then
    :func:`parse_json`), or ``error`` with one line."""
    text = read_text_file(path, what, error, limit)
    return parse_json(text, f"{what} {os.fspath(path)}", error)


def out_of_range(value: Any, low: float, high: float, unit: str = "") -> str | None:
    """None when ``value`` is a real finite number within ``[low, high]`` (a physical bound:
    beyond it, a typo or a hostile file), else what is wrong, naming the range and the value:
    ``must be a number within [1e-05, 1000] rad/s, got 5e-324``."""
    unit = f" {unit}" if unit else ""
    if isinstance(value, bool) or not isinstance(value, int | float):
        return f"must be a number (within [{low:g}, {high:g}]{unit}), got {quote(value)}"
    if not (low <= value <= high and math.isfinite(value)):  # no float() of a huge int
        return f"must be a number within [{low:g}, {high:g}]{unit}, got {quote(value)}"
    return None
