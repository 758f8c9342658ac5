"""The house plan holds, over rcmcal, its builtin plugins and the example plugins: no import
cycle and no import from a lower package into a higher one (type-only imports counted), the
examples on the public API alone, a small top level, small modules, and the command line
starts without the heavy libraries."""

from __future__ import annotations

import ast
import json
import subprocess
import sys

import pytest

from tests.architecture.imports import (
    EXAMPLES,
    LAYERS,
    MAX_MODULE_LINES,
    ROOT,
    TREES,
    cycles,
    graph,
    imports_of,
    layer,
    long_modules,
    modules,
    private_imports,
    upward_imports,
)

#: The top-level modules the design card allows (``io`` until its split lands).
TOP_LEVEL = {
    "__init__.py",
    "__main__.py",
    "errors.py",
    "units.py",
    "testing.py",
    "files.py",
    "documents.py",
    "contracts.py",
}
#: Modules still over :data:`MAX_MODULE_LINES` lines, being split: this list only shrinks (a
#: module that is split, or gone, must leave it; no other may join it).
KNOWN_LONG: frozenset[str] = frozenset()


def test_no_import_cycle_even_through_function_level_or_type_only_imports():
    assert cycles(graph()) == []


def test_no_package_imports_from_a_higher_one():
    assert upward_imports(graph()) == []


def test_every_module_has_a_layer():
    assert [m for m in modules() if layer(m) < 0] == []


def test_the_builtins_and_the_examples_are_in_the_graph():
    edges = graph()
    assert set(TREES) >= {"rcmcal", "rcmcal_plugins", "rcmcal_example_arm"}
    assert "rcmcal.plugin" in edges["rcmcal_plugins.sim_driver"]
    assert "rcmcal_plugins.pybullet_lag" in edges["rcmcal_plugins.pybullet_driver"]
    assert "rcmcal.plugin" in edges["rcmcal_example_tcp_robot.driver"]
    assert "rcmcal_example_tcp_robot.driver" in edges["rcmcal_example_tcp_robot"]


def test_type_only_imports_count():
    code = (
        "from typing import TYPE_CHECKING\n"
        "if TYPE_CHECKING:\n"
        "    from rcmcal.drivers.frames import Frame\n"
        "else:\n"
        "    import rcmcal.errors\n"
        "def f():\n"
        "    from . import sibling\n"
    )
    found = list(imports_of(ast.parse(code), "rcmcal.calibration"))
    assert ("rcmcal.drivers.frames", 3, True) in found
    assert ("rcmcal.drivers.frames.Frame", 3, True) in found
    assert ("rcmcal.errors", 5, False) in found
    assert ("rcmcal.calibration.sibling", 7, False) in found
    measure = {"rcmcal.calibration.measure": {"rcmcal.drivers.frames": 3}}
    assert upward_imports(measure) == ["rcmcal.calibration.measure:3 -> rcmcal.drivers.frames"]


def test_the_builtins_sit_between_the_plugin_api_and_the_command_line():
    assert layer("rcmcal.plugin") < layer("rcmcal_plugins.sim_driver") < layer("rcmcal.cli.main")
    assert layer("rcmcal.sim.world") < layer("rcmcal_plugins.sim_driver")
    assert layer("rcmcal_plugins.eye5dof") < layer("rcmcal.testing")
    wrong = {
        "rcmcal_plugins.eye5dof": {"rcmcal.cli.main": 4, "rcmcal.testing": 5},
        "rcmcal.sim.world": {"rcmcal_plugins.sim_driver": 6},
    }
    assert upward_imports(wrong) == [
        "rcmcal.sim.world:6 -> rcmcal_plugins.sim_driver",
        "rcmcal_plugins.eye5dof:4 -> rcmcal.cli.main",
        "rcmcal_plugins.eye5dof:5 -> rcmcal.testing",
    ]


def test_the_examples_import_only_the_public_api():
    own = tuple(t for t in TREES if t.startswith("rcmcal_example"))
    assert len(EXAMPLES) == 2 and all(e.is_dir() for e in EXAMPLES)
    for example in EXAMPLES:
        assert private_imports(example, own) == [], example.name


def test_the_public_api_check_finds_a_private_import(tmp_path):
    (tmp_path / "plugin.py").write_text(
        "from rcmcal import plugin\n"
        "from rcmcal.plugin import hookimpl\n"
        "import rcmcal.testing\n"
        "from rcmcal.sim.world import SimulatedSession\n"
        "from rcmcal import io\n"
        "def f():\n"
        "    from rcmcal_plugins.sim_driver import rcmcal_robot_drivers\n"
    )
    wrong = [line.rpartition(":")[2] for line in private_imports(tmp_path, ())]
    assert wrong == [
        "4 -> rcmcal.sim.world",
        "4 -> rcmcal.sim.world.SimulatedSession",
        "5 -> rcmcal.io",
        "7 -> rcmcal_plugins.sim_driver",
        "7 -> rcmcal_plugins.sim_driver.rcmcal_robot_drivers",
    ]


def test_the_cycle_finder_finds_a_cycle():
    edges = {"a": {"b": 1}, "b": {"c": 1}, "c": {"a": 1}, "d": {"a": 1}}
    assert cycles(edges) == [["a", "b", "c"]]
    assert len(LAYERS) > 10


def test_the_top_level_holds_only_the_design_cards_modules():
    top = sorted(p.name for p in (ROOT / "rcmcal").glob("*.py"))
    assert set(top) <= TOP_LEVEL, sorted(set(top) - TOP_LEVEL)
    assert {"__init__.py", "errors.py", "units.py", "testing.py"} <= set(top)


def test_no_module_outside_the_tests_is_over_500_lines():
    long = long_modules()
    assert set(long) <= KNOWN_LONG, {m: n for m, n in long.items() if m not in KNOWN_LONG}


def test_the_list_of_long_modules_only_shrinks():
    """A listed module now split (at most 500 lines) or gone leaves :data:`KNOWN_LONG`."""
    long = long_modules()
    done = sorted(m for m in KNOWN_LONG if m not in long)
    assert done == [], f"{done}: no longer over {MAX_MODULE_LINES} lines; remove from KNOWN_LONG"
    # what the count reads: the library, the builtins, the examples and the benchmarks, no tests
    counted = long_modules(limit=20)
    assert {"rcmcal/drivers/rig_session.py", "plugins/sim_driver.py"} <= set(counted)
    assert "examples/rcmcal-example-tcp-robot/src/rcmcal_example_tcp_robot/driver.py" in counted
    assert "benchmarks/study.py" in counted
    assert not [m for m in counted if "tests/" in m]
    assert counted["rcmcal/drivers/rig_session.py"] > 100


def _imported_by(*argv: str) -> set[str]:
    code = (
        "import sys, json\n"
        "from rcmcal.cli.main import main\n"
        "try:\n"
        f"    main({list(argv)!r})\n"
        "except SystemExit:\n"
        "    pass\n"
        "print(json.dumps(sorted(sys.modules)), file=sys.stderr)\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    return set(json.loads(done.stderr.strip().splitlines()[-1]))


@pytest.mark.slow
def test_help_imports_neither_pinocchio_nor_opencv():
    loaded = _imported_by("--help")
    assert "pinocchio" not in loaded and "cv2" not in loaded


@pytest.mark.slow
def test_robots_imports_no_opencv():
    assert "cv2" not in _imported_by("robots")


def test_every_package_is_in_the_wheel():
    """pyproject lists the packages by hand: one left out installs without it (only an
    editable install would hide that)."""
    import tomllib

    settings = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    listed = set(settings["packages"])
    for name, folder in (("rcmcal", ROOT / "rcmcal"), ("rcmcal_plugins", ROOT / "plugins")):
        found = {
            ".".join((name, *init.parent.relative_to(folder).parts))
            for init in folder.rglob("__init__.py")
        }
        assert found <= listed, sorted(found - listed)
