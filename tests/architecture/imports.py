"""The import graph of rcmcal, its builtin plugins and the example plugins, read with ``ast``:
every import, at module level, inside a function or under ``if TYPE_CHECKING:`` (a type-only
import is a dependency too: the design card's "type-only imports included").

The trees (:data:`TREES`), by import name:

- ``rcmcal``, the library;
- ``rcmcal_plugins``, the builtin plugins (the ``plugins/`` folder, installed under that name
  through the package directory mapping);
- ``rcmcal_robots``, the shipped URDF files' package;
- the example plugins under ``examples/``, each as a third party writes one.

The rules (:data:`LAYERS`, :data:`PUBLIC_API`):

- Each package imports only from its own layer and those below it, and nothing imports in a
  cycle.
- The builtins are a layer of their own, above the plugin API (``rcmcal.plugin``) and the
  adapters they wrap (``rcmcal.sim``, ``rcmcal.ros``, ``rcmcal.unet``, ...) and below the
  contract kit (``rcmcal.testing``) and the command line: a builtin never imports
  ``rcmcal.cli`` or ``rcmcal.testing``, and nothing below the builtins imports one (the plugin
  manager finds them through their entry points).
- The examples sit above everything, and import only rcmcal's public API
  (:data:`PUBLIC_API`: the plugin API and the contract kit) and themselves, their tests
  included: what a third-party author may rely on. (The scripts ``examples/api_*.py`` show the
  library's own API, not a plugin's, and are not held to it.)
"""

from __future__ import annotations

import ast
from collections.abc import Iterator
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
#: Import name -> source folder, for every tree the architecture tests read.
TREES: dict[str, Path] = {
    "rcmcal": ROOT / "rcmcal",
    "rcmcal_plugins": ROOT / "plugins",
    "rcmcal_robots": ROOT / "robots",
    "rcmcal_example_arm": ROOT / "examples" / "rcmcal-example-arm" / "src" / "rcmcal_example_arm",
    "rcmcal_example_tcp_robot": (
        ROOT / "examples" / "rcmcal-example-tcp-robot" / "src" / "rcmcal_example_tcp_robot"
    ),
}
#: The example plugins' project folders (sources and tests): they import only the public API.
EXAMPLES: tuple[Path, ...] = (
    ROOT / "examples" / "rcmcal-example-arm",
    ROOT / "examples" / "rcmcal-example-tcp-robot",
)
#: What a third-party plugin may import from rcmcal.
PUBLIC_API: tuple[str, ...] = ("rcmcal.plugin", "rcmcal.testing")
#: The packages, lowest first: each may import only from its own layer and those before it.
#: ``rcmcal.contracts``, ``rcmcal.files`` and ``rcmcal.documents`` are the bottom floor's
#: modules of the design card.
LAYERS: tuple[tuple[str, ...], ...] = (
    (
        "rcmcal",
        "rcmcal.errors",
        "rcmcal.units",
        "rcmcal.files",
        "rcmcal.documents",
        "rcmcal.contracts",
        "rcmcal_robots",
    ),
    ("rcmcal.uncertainty",),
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
    ("rcmcal_plugins",),
    ("rcmcal.testing",),
    ("rcmcal.cli", "rcmcal.__main__"),
    ("rcmcal_example_arm", "rcmcal_example_tcp_robot"),
)


def _dotted(path: Path, folder: Path, name: str) -> str:
    """The dotted name of the module at ``path`` in the tree ``name`` rooted at ``folder``."""
    parts = [name, *path.relative_to(folder).with_suffix("").parts]
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def modules(*trees: str) -> dict[str, Path]:
    """Every module of ``trees`` (default: all of :data:`TREES`) by dotted name, a package by
    its ``__init__``."""
    found = {}
    for name in trees or tuple(TREES):
        folder = TREES[name]
        for path in sorted(folder.rglob("*.py")):
            found[_dotted(path, folder, name)] = path
    return found


def _is_type_checking(node: ast.If) -> bool:
    test = node.test
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def imports_of(
    tree: ast.AST, package: str = "", typed: bool = False
) -> Iterator[tuple[str, int, bool]]:
    """(imported name, line, type only) for every import in ``tree``, wherever it stands: at
    module level, in a function, under ``if TYPE_CHECKING:`` (then ``type only`` is True).

    ``package`` is the importing module's package, to resolve relative imports (``""``: they
    are dropped). ``from a import b`` gives both ``a`` and ``a.b`` (``b`` may be a module).
    """
    for node in ast.iter_child_nodes(tree):
        if isinstance(node, ast.If) and _is_type_checking(node):
            for inner in node.body:
                yield from _import(inner, package, True)
            for inner in node.orelse:
                yield from _import(inner, package, typed)
            continue
        yield from _import(node, package, typed)


def _import(node: ast.AST, package: str, typed: bool) -> Iterator[tuple[str, int, bool]]:
    if isinstance(node, ast.Import):
        yield from ((alias.name, node.lineno, typed) for alias in node.names)
    elif isinstance(node, ast.ImportFrom):
        base = _absolute(node, package)
        if base:
            yield base, node.lineno, typed
            yield from ((f"{base}.{alias.name}", node.lineno, typed) for alias in node.names)
    else:
        yield from imports_of(node, package, typed)


def _absolute(node: ast.ImportFrom, package: str) -> str:
    """The absolute module of ``from ... import``; ``package`` is the importing module's
    package (``""``: relative imports cannot be resolved and are dropped)."""
    if node.level == 0:
        return node.module or ""
    if not package:
        return ""
    parts = package.split(".")
    if node.level > len(parts):
        return ""
    base = parts[: len(parts) - node.level + 1]
    return ".".join([*base, node.module] if node.module else base)


def graph(*trees: str) -> dict[str, dict[str, int]]:
    """``{module: {imported module of the trees read: line}}``, over ``trees`` (default: all of
    :data:`TREES`); type-only imports count."""
    known = modules(*trees)
    edges: dict[str, dict[str, int]] = {}
    for name, path in known.items():
        edges[name] = {}
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
        for imported, line, _ in imports_of(tree, package):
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


def _under(name: str, prefixes: tuple[str, ...]) -> bool:
    return any(name == p or name.startswith(p + ".") for p in prefixes)


def private_imports(folder: Path, own: tuple[str, ...]) -> list[str]:
    """The imports of rcmcal or its builtins outside :data:`PUBLIC_API`, in every ``.py`` file
    under ``folder``, as ``file:line -> imported``; ``own`` names the project's own packages.
    A package above the public API (``rcmcal`` of ``from rcmcal import plugin``) is no import
    of its own: its names are checked one by one."""
    wrong = set()
    for path in sorted(folder.rglob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
        for imported, line, _ in imports_of(tree):
            if _under(imported, own) or not _under(imported, ("rcmcal", "rcmcal_plugins")):
                continue
            if _under(imported, PUBLIC_API) or any(
                p.startswith(imported + ".") for p in PUBLIC_API
            ):
                continue  # the public API, or a package above it (``from rcmcal import plugin``)
            where = path.relative_to(ROOT) if path.is_relative_to(ROOT) else path
            wrong.add(f"{where}:{line} -> {imported}")
    return sorted(wrong)


#: The longest a module may be (lines), outside the tests.
MAX_MODULE_LINES = 500


def source_files() -> Iterator[Path]:
    """Every ``.py`` file of the repository outside the tests (no folder named ``tests``), the
    virtual environments and hidden folders."""
    for path in sorted(ROOT.rglob("*.py")):
        parts = path.relative_to(ROOT).parts[:-1]
        if any(p == "tests" or p.startswith(".") or p in ("build", "dist") for p in parts):
            continue
        yield path


def long_modules(limit: int = MAX_MODULE_LINES) -> dict[str, int]:
    """``{path from the root: lines}`` of the source files over ``limit`` lines."""
    found = {}
    for path in source_files():
        with path.open(encoding="utf-8") as file:
            lines = sum(1 for _ in file)
        if lines > limit:
            found[path.relative_to(ROOT).as_posix()] = lines
    return found
