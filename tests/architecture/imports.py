"""rcmcal's import graph, read with ``ast``: every import, at module level or inside a function,
except those under ``if TYPE_CHECKING:`` (annotations only)."""

from __future__ import annotations

import ast
from collections.abc import Iterator
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
#: The packages, lowest first: each may import only from its own layer and those before it.
LAYERS: tuple[tuple[str, ...], ...] = (
    ("rcmcal", "rcmcal.errors", "rcmcal.units", "rcmcal.io"),
    ("rcmcal.geometry",),
    ("rcmcal.robot",),
    ("rcmcal.analysis",),
    ("rcmcal.vision",),
    ("rcmcal.tracking",),
    ("rcmcal.calibration",),
    ("rcmcal.drivers",),
    ("rcmcal.ros",),
    ("rcmcal.sim",),
    ("rcmcal.report",),
    ("rcmcal.history",),
    ("rcmcal.unet",),
    ("rcmcal.study",),
    ("rcmcal.plugin",),
    ("rcmcal.testing",),
    ("rcmcal.cli", "rcmcal.__main__"),
)


def modules(package: str = "rcmcal") -> dict[str, Path]:
    """Every module of ``package`` by dotted name (a package by its ``__init__``)."""
    found = {}
    for path in sorted((ROOT / package).rglob("*.py")):
        parts = list(path.relative_to(ROOT).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        found[".".join(parts)] = path
    return found


def _is_type_checking(node: ast.If) -> bool:
    test = node.test
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _imports(tree: ast.AST) -> Iterator[tuple[str, int]]:
    """(imported name, line) for every import outside ``if TYPE_CHECKING:``."""
    for node in ast.iter_child_nodes(tree):
        if isinstance(node, ast.If) and _is_type_checking(node):
            yield from (item for child in node.orelse for item in _imports_of(child))
            continue
        yield from _imports_of(node)


def _imports_of(node: ast.AST) -> Iterator[tuple[str, int]]:
    if isinstance(node, ast.Import):
        yield from ((alias.name, node.lineno) for alias in node.names)
    elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
        yield node.module, node.lineno
        yield from ((f"{node.module}.{alias.name}", node.lineno) for alias in node.names)
    else:
        yield from _imports(node)


def graph(package: str = "rcmcal") -> dict[str, dict[str, int]]:
    """``{module: {imported module of this tree: line}}``."""
    known = modules(package)
    edges: dict[str, dict[str, int]] = {}
    for name, path in known.items():
        edges[name] = {}
        for imported, line in _imports(ast.parse(path.read_text(), str(path))):
            while imported and imported not in known:
                imported = imported.rpartition(".")[0]
            if imported and imported != name and not name.startswith(imported + "."):
                edges[name].setdefault(imported, line)
    return edges


def cycles(edges: dict[str, dict[str, int]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []
    for start in edges:
        if start in index:
            continue
        work = [(start, iter(edges[start]))]
        index[start] = low[start] = len(index)
        stack.append(start)
        on_stack.add(start)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is not None:
                if child not in index:
                    index[child] = low[child] = len(index)
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(edges.get(child, {}))))
                elif child in on_stack:
                    low[node] = min(low[node], index[child])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[node])
            if low[node] == index[node]:
                component = []
                while True:
                    member = stack.pop()
                    on_stack.discard(member)
                    component.append(member)
                    if member == node:
                        break
                if len(component) > 1:
                    found.append(sorted(component))
    return found


def layer(module: str) -> int:
    """The layer of ``module``: the longest package prefix of :data:`LAYERS` it falls under."""
    best, depth = -1, -1
    for number, names in enumerate(LAYERS):
        for name in names:
            if (module == name or module.startswith(name + ".")) and name.count(".") > depth:
                best, depth = number, name.count(".")
    return best


def upward_imports(edges: dict[str, dict[str, int]]) -> list[str]:
    """Imports from a lower layer into a higher one, as ``module:line -> imported``."""
    wrong = []
    for module, imported in edges.items():
        for target, line in imported.items():
            if layer(target) > layer(module):
                wrong.append(f"{module}:{line} -> {target}")
    return sorted(wrong)
