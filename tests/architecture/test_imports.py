"""The house plan holds: no import cycle, no import from a lower package into a higher one,
a small top level, and the command line starts without the heavy libraries."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from tests.architecture.imports import LAYERS, ROOT, cycles, graph, layer, modules, upward_imports


def test_no_import_cycle_even_through_function_level_imports():
    assert cycles(graph()) == []


def test_no_package_imports_from_a_higher_one():
    assert upward_imports(graph()) == []


def test_every_module_has_a_layer():
    assert [m for m in modules() if layer(m) < 0] == []


def test_the_cycle_finder_finds_a_cycle():
    edges = {"a": {"b": 1}, "b": {"c": 1}, "c": {"a": 1}, "d": {"a": 1}}
    assert cycles(edges) == [["a", "b", "c"]]
    assert len(LAYERS) > 10


#: The top-level modules the design card allows (besides the packages).
TOP_LEVEL = {"__init__.py", "__main__.py", "errors.py", "units.py", "testing.py", "files.py",
             "documents.py", "contracts.py"}  # fmt: skip


def test_the_top_level_holds_only_the_design_cards_modules():
    top = sorted(p.name for p in (ROOT / "rcmcal").glob("*.py"))
    assert set(top) <= TOP_LEVEL and len(top) <= 8, top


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
