"""rcmcal.plugin is the one import of plugins: the example plugin packages, rcmcal's builtin
plugins and docs/plugins.md use nothing else of rcmcal (tests: rcmcal.testing too), and every
attribute the rig reads from a driver is declared on the driver's protocol."""

from __future__ import annotations

import ast
import re
import types
from collections.abc import Iterator
from pathlib import Path

import pytest

import rcmcal
import rcmcal.plugin
from rcmcal.contracts import BASES, KINDS, OPTIONAL, REQUIRED
from rcmcal.plugin import CameraDriver, RobotDriver

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = sorted(ROOT.glob("examples/rcmcal-example-*"))
GUIDE = ROOT / "docs" / "plugins.md"
#: What a plugin may import of rcmcal.
API = ("rcmcal.plugin", "rcmcal.testing")
PYTHON_BLOCK = re.compile(r"^```python\n(.*?)^```", re.M | re.S)


def _imported(node: ast.AST) -> list[str]:
    """The rcmcal modules (and ``rcmcal_plugins``) an import statement names."""
    if isinstance(node, ast.Import):
        names = [alias.name for alias in node.names]
    elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
        names = [node.module]
        if node.module == "rcmcal":  # from rcmcal import plugin
            names = [f"rcmcal.{alias.name}" for alias in node.names]
    else:
        return []
    return [n for n in names if n.split(".")[0] in ("rcmcal", "rcmcal_plugins")]


def _every_import(tree: ast.AST) -> Iterator[tuple[str, int]]:
    for node in ast.walk(tree):
        yield from ((name, node.lineno) for name in _imported(node))


def _registration_imports(tree: ast.AST) -> Iterator[tuple[str, int]]:
    """Imports run when the module is imported or its hooks are called: at module level (class
    bodies included) and inside hook functions (``rcmcal_*``); not inside other functions,
    such as factories importing their implementation lazily."""
    for node in ast.iter_child_nodes(tree):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            if node.name.startswith("rcmcal_"):
                yield from _every_import(node)
            continue
        yield from ((name, node.lineno) for name in _imported(node))
        yield from _registration_imports(node)


def _offending(imports: Iterator[tuple[str, int]], where: str) -> list[str]:
    return [f"{where}:{line}: {name}" for name, line in imports if name not in API]


def _sources(folder: Path) -> list[Path]:
    return sorted(p for p in folder.rglob("*.py") if "__pycache__" not in p.parts)


def _python_blocks(path: Path) -> str:
    return "\n".join(PYTHON_BLOCK.findall(path.read_text()))


@pytest.mark.parametrize("example", EXAMPLES, ids=lambda p: p.name)
def test_an_example_plugin_imports_rcmcal_only_through_the_plugin_api(example):
    wrong = []
    for path in _sources(example):
        tree = ast.parse(path.read_text(), str(path))
        wrong += _offending(_every_import(tree), str(path.relative_to(ROOT)))
    readme = example / "README.md"
    wrong += _offending(_every_import(ast.parse(_python_blocks(readme))), str(readme))
    assert wrong == [], "import from rcmcal.plugin (tests: rcmcal.testing) only"
    assert len(_sources(example)) >= 2


def test_the_builtin_plugins_register_through_the_plugin_api():
    wrong = []
    for path in _sources(ROOT / "plugins"):
        tree = ast.parse(path.read_text(), str(path))
        wrong += _offending(_registration_imports(tree), str(path.relative_to(ROOT)))
    assert wrong == [], (
        "a builtin plugin imports rcmcal.plugin at module level and in its hooks; a factory "
        "may import its implementation inside itself"
    )


def test_the_guide_imports_rcmcal_only_through_the_plugin_api():
    tree = ast.parse(_python_blocks(GUIDE))
    assert _offending(_every_import(tree), "docs/plugins.md") == []


def test_the_check_finds_what_it_must():
    code = (
        "import rcmcal\nfrom rcmcal.robot.spec import RobotSpec\nfrom rcmcal import plugin\n"
        "class Camera:\n    from rcmcal.drivers import frames\n"
        "    def grab(self):\n        import rcmcal.sim.world\n"
        "def rcmcal_robots():\n    from rcmcal.geometry.plane import PlaneSpec\n"
        "def factory():\n    from rcmcal.sim import drivers\n"
    )
    tree = ast.parse(code)
    assert [name for name, _ in _registration_imports(tree)] == [
        "rcmcal",
        "rcmcal.robot.spec",
        "rcmcal.plugin",
        "rcmcal.drivers",
        "rcmcal.geometry.plane",
    ]
    assert "rcmcal.sim.world" in {name for name, _ in _every_import(tree)}


def test_the_top_level_package_holds_only_the_version():
    assert rcmcal.__all__ == ["__version__"]
    assert not hasattr(rcmcal, "hookimpl")
    assert "hookimpl" in rcmcal.plugin.__all__


def test_every_name_of_the_plugin_api_is_importable():
    assert sorted(rcmcal.plugin.__all__) == rcmcal.plugin.__all__
    for name in rcmcal.plugin.__all__:
        assert getattr(rcmcal.plugin, name) is not None, name
    assert not {"DriverSpec", "registry", "manager"} & set(rcmcal.plugin.__all__)


# -- the protocols declare what the rig reads ---------------------------------------------

#: The modules of the rig (its measurement, and its building from the plugins' factories).
RIG_MODULES = ("rcmcal/drivers/rig_session.py", "rcmcal/plugin/resolve.py")
#: The variables of the rig's modules holding a driver, and the driver's protocol.
DRIVER_VARIABLES = {"robot_driver": RobotDriver, "driver": CameraDriver}


#: The contract kind of each protocol (the keys of rcmcal.contracts' two tables).
KIND = {RobotDriver: "robot driver", CameraDriver: "camera driver"}


def _members(protocol: type) -> set[str]:
    """What the contract declares: its required methods and its optional members."""
    kind = KIND[protocol]
    return set(REQUIRED[kind]) | {member.name for member in OPTIONAL[kind]}


def _read_attributes() -> Iterator[tuple[type, str, str]]:
    """``(protocol, attribute, where)`` of every ``getattr(driver, "name", ...)``,
    ``driver.name`` and ``complete(driver, kind).name`` of the rig's modules."""
    for module in RIG_MODULES:
        yield from _read_attributes_of(module)


def _read_attributes_of(module: str) -> Iterator[tuple[type, str, str]]:
    tree = ast.parse((ROOT / module).read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Call) and getattr(node.func, "id", None) == "getattr":
            target, name = node.args[0], node.args[1]
            attribute = name.value if isinstance(name, ast.Constant) else None
        elif isinstance(node, ast.Attribute):
            target, attribute = node.value, node.attr
        else:
            continue
        if isinstance(target, ast.Call) and getattr(target.func, "id", None) == "complete":
            target = target.args[0]  # complete(driver, kind).name reads driver.name
        variable = target.attr if isinstance(target, ast.Attribute) else getattr(target, "id", "")
        if variable in DRIVER_VARIABLES and isinstance(attribute, str):
            yield DRIVER_VARIABLES[variable], attribute, f"{module}:{node.lineno}"


def test_every_attribute_the_rig_reads_from_a_driver_is_declared_on_its_protocol():
    read = list(_read_attributes())
    undeclared = [
        f"{where}: {protocol.__name__}.{attribute}"
        for protocol, attribute, where in read
        if attribute not in _members(protocol)
    ]
    assert undeclared == []
    assert {a for p, a, _ in read if p is RobotDriver} >= {"execute", "stop", "close"}
    assert {a for p, a, _ in read if p is CameraDriver} >= {
        "open",
        "frames",
        "stop",
        "pixel_size_mm",
    }


@pytest.mark.parametrize("kind", KINDS)
def test_each_optional_member_is_declared_once_with_its_default_and_what_it_means(kind):
    protocol = {"robot driver": RobotDriver, "camera driver": CameraDriver}.get(kind)
    base = BASES[kind]
    for member in OPTIONAL[kind]:
        assert len(member.doc) > 20, member.name
        assert hasattr(base, member.name), f"{base.__name__} has no default {member.name}"
        if member.like is None:
            assert getattr(base, member.name) == member.default, member.name
        # the protocol holds the required members only: isinstance never needs an optional one
        if protocol is not None:
            assert member.name not in protocol.__dict__.get("__annotations__", {}), member.name
    assert set(REQUIRED[kind]).isdisjoint(m.name for m in OPTIONAL[kind])


# -- the guide's example of a driver's tests runs -----------------------------------------


def test_the_guides_driver_testing_example_runs():
    (code,) = [block for block in PYTHON_BLOCK.findall(GUIDE.read_text()) if "sim_rig(" in block]
    module = types.ModuleType("docs_driver_test")
    exec(compile(code, "docs/plugins.md", "exec"), module.__dict__)
    module.test_a_plane_is_measured_through_the_driver(module)
