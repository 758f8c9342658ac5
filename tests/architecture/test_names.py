"""One of each, by name: one plane type, class names that say what a class is, no two public
classes of the same name (read from rcmcal's sources with ``ast``, nothing imported)."""

from __future__ import annotations

import ast
import builtins
from collections import defaultdict

from tests.architecture.imports import ROOT, modules

#: Public class names still defined twice (none since the progress bars became one module).
KNOWN_DUPLICATES: set[str] = set()


def _classes() -> list[tuple[str, ast.ClassDef]]:
    """(module, class) for every class statement in rcmcal, nested ones included."""
    found = []
    for module, path in modules("rcmcal").items():
        tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
        found += [(module, node) for node in ast.walk(tree) if isinstance(node, ast.ClassDef)]
    return found


def _base_names(node: ast.ClassDef) -> list[str]:
    """The bases' last names (``errors.RcmcalError`` -> ``RcmcalError``)."""
    names = []
    for base in node.bases:
        while isinstance(base, ast.Subscript):  # Generic[T] and the like
            base = base.value
        if isinstance(base, ast.Attribute):
            names.append(base.attr)
        elif isinstance(base, ast.Name):
            names.append(base.id)
    return names


def _is_exception(
    name: str, bases: dict[str, list[list[str]]], seen: frozenset = frozenset()
) -> bool:
    """Whether the class ``name`` derives from BaseException: a builtin exception, or an rcmcal
    class (any of that name) one of whose bases is."""
    builtin = getattr(builtins, name, None)
    if isinstance(builtin, type):
        return issubclass(builtin, BaseException)
    if name in seen:
        return False
    return any(
        _is_exception(base, bases, seen | {name}) for chain in bases.get(name, []) for base in chain
    )


def test_exactly_one_plane_type():
    planes = [(m, c.name) for m, c in _classes() if c.name.endswith("Plane")]
    assert planes == [("rcmcal.geometry.plane", "Plane")]


def test_the_plane_spec_is_declared_once():
    specs = [m for m, c in _classes() if c.name in ("PlaneSpec", "PlaneEntry")]
    assert specs == ["rcmcal.geometry.plane"]


def test_only_exceptions_are_named_error():
    classes = _classes()
    bases: dict[str, list[list[str]]] = defaultdict(list)
    for _, node in classes:
        bases[node.name].append(_base_names(node))
    wrong = [
        f"{m}.{c.name}"
        for m, c in classes
        if c.name.endswith("Error") and not _is_exception(c.name, bases)
    ]
    assert wrong == []


def test_public_class_names_are_unique():
    where = defaultdict(list)
    for module, node in _classes():
        if not node.name.startswith("_"):
            where[node.name].append(module)
    twice = {name: found for name, found in where.items() if len(found) > 1}
    assert set(twice) <= KNOWN_DUPLICATES, twice
    for name in ("Tolerance", "CameraModelError", "CameraDeviceError", "Plane", "PlaneSpec"):
        assert len(where[name]) == 1, (name, where[name])


def test_the_exception_finder_follows_bases():
    bases = {"AError": [["RcmcalError"]], "RcmcalError": [["Exception"]], "Row": [["object"]]}
    assert _is_exception("AError", bases)
    assert not _is_exception("Row", bases)
    assert (ROOT / "rcmcal" / "errors.py").exists()
