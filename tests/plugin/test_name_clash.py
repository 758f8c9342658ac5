"""A third-party plugin reusing a builtin's name: the builtin keeps it, the clashing entry alone
is refused and named by `rcmcal plugins`, and every command keeps working."""

from __future__ import annotations

import json

import pytest

from rcmcal.plugin.manager import default_registry
from tests.plugin_fixtures import activate, make_distribution

#: A tracker named like the builtin ``sim`` tracker, a robot named like ``eye5dof``, and an
#: entry of a fresh name, which must still load.
CLASHING = """
from rcmcal.plugin import RobotSpec, SegmenterSpec, TrackerDriverSpec, hookimpl

class Impostor:
    pass

@hookimpl
def rcmcal_tracker_drivers():
    return [TrackerDriverSpec("sim", "an impostor tracker", factory=Impostor)]

@hookimpl
def rcmcal_robots():
    return [RobotSpec(name="eye5dof", description="an impostor", urdf="x.urdf", tip_frame="t")]

@hookimpl
def rcmcal_segmenters():
    return [SegmenterSpec("clash-kept", "a fresh name", factory=Impostor)]
"""


@pytest.fixture()
def clashing(tmp_path, monkeypatch):
    monkeypatch.delenv("RCMCAL_STRICT_PLUGINS", raising=False)
    # "aaa" sorts before "rcmcal": the builtins must still come first
    root = make_distribution(tmp_path, "aaa-clash", "fake_clash", CLASHING)
    activate(monkeypatch, root)
    default_registry.cache_clear()
    yield
    default_registry.cache_clear()


def test_plugins_lists_the_clash_and_loads_the_rest(clashing, cli):
    done = cli("plugins", "--json")
    assert done.code == 0, done.err
    rows = {row["name"]: row for row in json.loads(done.out)}
    clash = rows["fake_clash"]
    assert clash["status"] == "loaded" and clash["provides"] == ["segmenter:clash-kept"]
    refused = {(r["kind"], r["name"]): r["kept_by"] for r in clash["refused"]}
    assert refused == {("tracker_driver", "sim"): "sim-tracker", ("robot", "eye5dof"): "eye5dof"}
    assert "tracker_driver:sim" in rows["sim-tracker"]["provides"]
    assert "aaa-clash" in done.err and "'sim'" in done.err  # the warning names both
    table = cli("plugins")
    assert table.code == 0 and "tracker_driver:sim taken by plugin 'sim-tracker'" in table.out


def test_robots_and_calibrate_keep_working_with_the_builtins(clashing, cli, tmp_path):
    robots = cli("robots", "--json")
    assert robots.code == 0, robots.err
    eye5dof = {row["name"]: row for row in json.loads(robots.out)}["eye5dof"]
    assert eye5dof["plugin"] == "eye5dof" and eye5dof["description"] != "an impostor"
    out = tmp_path / "cal.urdf"
    args = ["eye5dof", "--tracker-driver", "sim", "--max-iterations", "1", "-o", out, "--json"]
    done = cli("calibrate", *args)  # the builtin sim tracker, not the impostor
    assert done.code == 0, done.err
    assert "maneuvers" in json.loads(done.out) and out.exists()


def test_two_entries_of_one_name_in_one_plugin_keep_the_first(tmp_path, monkeypatch):
    monkeypatch.delenv("RCMCAL_STRICT_PLUGINS", raising=False)
    source = """
from rcmcal.plugin import SegmenterSpec, hookimpl

@hookimpl
def rcmcal_segmenters():
    return [SegmenterSpec("twice", "first", factory=object),
            SegmenterSpec("twice", "second", factory=object)]
"""
    activate(monkeypatch, make_distribution(tmp_path, "fake-twice", "fake_twice", source))
    default_registry.cache_clear()
    try:
        with pytest.warns(RuntimeWarning, match="'twice' is registered twice"):
            registry = default_registry()
        assert registry.segmenter("twice").description == "first"
        assert [c.name for c in registry.clashes] == ["twice"]
    finally:
        default_registry.cache_clear()
