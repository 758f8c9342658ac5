"""The plugin system: entry points, builtins registered the same way, broken and duplicate plugins."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from rcmcal import hookspecs
from rcmcal.errors import PluginError, UnknownNameError
from rcmcal.plugins import HOOK_NAMES, build_registry
from tests.plugin_fixtures import activate, make_distribution

BROKEN = "raise ImportError('this plugin is broken on purpose')\n"
DUPLICATE = """
import rcmcal
from rcmcal.descriptors import RobotSpec

@rcmcal.hookimpl
def rcmcal_robots():
    return [RobotSpec(name="eye5dof", description="an impostor", urdf="x.urdf", tip_frame="t")]
"""
GOOD = """
import rcmcal
from rcmcal.descriptors import DriverSpec

@rcmcal.hookimpl
def rcmcal_drivers():
    return [DriverSpec(name="fake-driver", description="a driver", factory=dict)]
"""


def test_builtins_come_through_the_entry_point_group():
    registry = build_registry()
    assert {"eye5dof", "vs060"} <= set(registry.robots)
    infos = {info.name: info for info in registry.plugins}
    assert infos["eye5dof"].distribution == "rcmcal"
    assert "rcmcal_robots" in infos["eye5dof"].hooks
    assert registry.origin[("robot", "vs060")] == "vs060"


def test_third_party_plugin_is_discovered(tmp_path, monkeypatch):
    activate(monkeypatch, make_distribution(tmp_path, "fake-good", "fake_good", GOOD))
    registry = build_registry()
    assert registry.driver("fake-driver").description == "a driver"
    info = next(i for i in registry.plugins if i.name == "fake_good")
    assert (info.distribution, info.version) == ("fake-good", "1.2.3")


def test_broken_plugin_is_skipped_with_a_warning(tmp_path, monkeypatch):
    activate(monkeypatch, make_distribution(tmp_path, "fake-broken", "fake_broken", BROKEN))
    monkeypatch.delenv("RCMCAL_STRICT_PLUGINS", raising=False)
    with pytest.warns(RuntimeWarning, match="fake_broken.*broken on purpose.*skipped"):
        registry = build_registry()
    assert "eye5dof" in registry.robots
    failed = [i for i in registry.plugins if i.error]
    assert "fake_broken" in [i.name for i in failed]


def test_strict_mode_turns_a_broken_plugin_into_an_error(tmp_path, monkeypatch):
    activate(monkeypatch, make_distribution(tmp_path, "fake-broken", "fake_broken", BROKEN))
    monkeypatch.setenv("RCMCAL_STRICT_PLUGINS", "1")
    with pytest.raises(PluginError, match="fake_broken"):
        build_registry()


def test_duplicate_names_are_rejected_naming_both_distributions(tmp_path, monkeypatch):
    activate(monkeypatch, make_distribution(tmp_path, "fake-dup", "fake_dup", DUPLICATE))
    with pytest.raises(PluginError) as info:
        build_registry()
    message = str(info.value)
    assert "eye5dof" in message and "rcmcal" in message and "fake-dup" in message


def test_unknown_name_lists_the_registered_ones():
    with pytest.raises(UnknownNameError, match="eye5dof, vs060"):
        build_registry().robot("nope")


def test_cli_listing_survives_a_broken_plugin(tmp_path):
    root = make_distribution(tmp_path, "fake-broken", "fake_broken", BROKEN)
    env = dict(os.environ, PYTHONPATH=f"{root}{os.pathsep}{os.environ.get('PYTHONPATH', '')}")
    env.pop("RCMCAL_STRICT_PLUGINS", None)
    for command in (["--help"], ["robots"], ["plugins"]):
        done = subprocess.run(
            [sys.executable, "-m", "rcmcal", *command], capture_output=True, text=True, env=env
        )
        assert done.returncode == 0, done.stderr
        assert "Traceback" not in done.stderr
    assert "failed" in done.stdout and "broken on purpose" in done.stdout


def test_every_hook_has_a_documented_spec():
    for name in HOOK_NAMES:
        doc = getattr(hookspecs, name).__doc__
        assert doc and "Returns" in doc and "Example" in doc, name


RAISING_HOOK = """
import rcmcal

@rcmcal.hookimpl
def rcmcal_robots():
    raise RuntimeError("hook broken on purpose")
"""


def test_plugin_whose_hook_raises_is_skipped(tmp_path, monkeypatch):
    activate(monkeypatch, make_distribution(tmp_path, "fake-hook", "fake_hook", RAISING_HOOK))
    monkeypatch.delenv("RCMCAL_STRICT_PLUGINS", raising=False)
    with pytest.warns(RuntimeWarning, match="fake_hook.*hook broken on purpose.*skipped"):
        registry = build_registry()
    assert "eye5dof" in registry.robots
    assert any(i.name == "fake_hook" and i.error for i in registry.plugins)
    monkeypatch.setenv("RCMCAL_STRICT_PLUGINS", "1")
    with pytest.raises(PluginError, match="hook broken on purpose"):
        build_registry()
