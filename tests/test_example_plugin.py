"""The third-party example plugin of examples/rcmcal-example-arm: its contract, its own tests,
and the package pip-installed (as a wheel) in a clean environment, used through the CLI."""

from __future__ import annotations

import importlib
import importlib.metadata
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from rcmcal.plugin.manager import build_registry
from rcmcal.testing import check_plugin, robot_setup
from tests.cli.test_scaffold import installed  # noqa: F401  (the session's clean environment)

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "rcmcal-example-arm"


def example_installed() -> bool:
    try:
        importlib.metadata.distribution("rcmcal-example-arm")
    except importlib.metadata.PackageNotFoundError:
        return False
    return True


@pytest.fixture
def example(monkeypatch):
    """The example's module, from the installed package or else from its source folder."""
    if not example_installed():
        monkeypatch.syspath_prepend(str(EXAMPLE / "src"))
        importlib.invalidate_caches()
    return importlib.import_module("rcmcal_example_arm")


def test_the_example_meets_the_contract(example):
    reports = check_plugin(example)
    assert list(reports) == ["example-arm"]
    assert reports["example-arm"].ok and not reports["example-arm"].warnings


def test_the_example_robot_is_what_its_docstring_says(example):
    setup = robot_setup("example-arm", example)
    assert setup.model.dof == 6
    assert [s.name for s in setup.plane_specs] == ["xz", "yz"]
    state = setup.needle.state(setup.home)
    np.testing.assert_allclose(state.direction, [0.0, 0.0, -1.0], atol=1e-12)
    # the tip, from the URDF's lengths: shoulder 50 mm forward, arm 280 mm at 30 degrees,
    # forearm 260 mm at 120 degrees, flange 60 + holder 40 + needle 35 mm straight down
    x = 0.050 + 0.280 * math.sin(math.radians(30)) + 0.260 * math.sin(math.radians(120))
    z = 0.280 + 0.280 * math.cos(math.radians(30)) + 0.260 * math.cos(math.radians(120))
    np.testing.assert_allclose(state.tip, [x, 0.015, z - 0.135], atol=1e-12)
    aliases = {
        alias: setup.model.parameter(target).nominal for alias, target in setup.aliases.items()
    }
    assert aliases == pytest.approx(
        {
            "l1": 0.2,
            "l2": 0.05,
            "l3": 0.28,
            "l4": 0.16,
            "l5": 0.06,
            "t1": 0.04,
            "t2": 0.015,
            "t3": 0.0,
            "n": 0.035,
        }
    )
    assert setup.instrument_parameters == ("holder.z", "holder.y", "holder.x")


@pytest.mark.slow
def test_the_examples_own_tests_pass():
    env = dict(os.environ)
    if not example_installed():
        env["PYTHONPATH"] = os.pathsep.join(
            filter(None, [str(EXAMPLE / "src"), env.get("PYTHONPATH")])
        )
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "pytest",
            "-o",
            "addopts=",
            "-p",
            "no:cacheprovider",
            str(EXAMPLE / "tests"),
        ],
        capture_output=True,
        text=True,
        env=env,
        cwd=EXAMPLE,
    )
    assert done.returncode == 0, done.stdout + done.stderr
    assert " 5 passed" in done.stdout, done.stdout


def test_installed_here_it_is_registered_through_its_entry_point():
    registry = build_registry()
    if "example-arm" not in registry.robots:
        pytest.skip("not installed here (CI: pip install ./examples/rcmcal-example-arm)")
    info = {i.name: i for i in registry.plugins}["example-arm"]
    assert info.distribution == "rcmcal-example-arm" and info.hooks == ("rcmcal_robots",)


@pytest.mark.slow
def test_pip_installed_in_a_clean_environment_it_works_through_the_cli(installed):  # noqa: F811
    env, work = installed
    done = env.rcmcal("robots", "--json", cwd=work)
    rows = {row["name"]: row for row in json.loads(done.stdout)}
    row = rows["example-arm"]
    assert row["plugin"] == "example-arm" and row["dof"] == 6
    assert Path(row["urdf"]).is_relative_to(env.site_packages)  # package data of the wheel
    for plane in ("xz", "yz"):
        done = env.rcmcal(
            "trajectory", "example-arm", "--plane", plane, "-o", f"{plane}.csv", cwd=work
        )
        assert done.returncode == 0, done.stderr
    help_text = env.rcmcal("--help", cwd=work).stdout
    if " protocol " in help_text:
        done = env.rcmcal("protocol", "example-arm", "--json", cwd=work)
        assert done.returncode == 0, done.stderr
        protocol = json.loads(done.stdout)
        assert [p["name"] for p in protocol["planes"]] == ["xz", "yz"]
        instrument = {p["name"] for p in protocol["parameters"] if p.get("instrument")}
        assert {"t1", "t2", "t3"} <= instrument or {
            "holder.z",
            "holder.y",
            "holder.x",
        } <= instrument
