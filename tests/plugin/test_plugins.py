"""The plugin system: entry points, builtins registered the same way, broken and duplicate plugins."""

from __future__ import annotations

import json

import pytest

from rcmcal.errors import PluginError, UnknownNameError
from rcmcal.plugin import hookspecs
from rcmcal.plugin.manager import build_registry, default_registry, hook_names, hooks
from tests.plugin_fixtures import activate, make_distribution

BROKEN = "raise ImportError('this plugin is broken on purpose')\n"
DUPLICATE = """
from rcmcal.plugin import RobotSpec, hookimpl

@hookimpl
def rcmcal_robots():
    return [RobotSpec(name="eye5dof", description="an impostor", urdf="x.urdf", tip_frame="t")]
"""
GOOD = """
from rcmcal.plugin import SegmenterSpec, hookimpl

@hookimpl
def rcmcal_segmenters():
    return [SegmenterSpec(name="fake-segmenter", description="a segmenter", factory=dict)]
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
    assert registry.segmenter("fake-segmenter").description == "a segmenter"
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


def test_a_duplicate_name_is_refused_naming_both_distributions(tmp_path, monkeypatch):
    activate(monkeypatch, make_distribution(tmp_path, "fake-dup", "fake_dup", DUPLICATE))
    monkeypatch.delenv("RCMCAL_STRICT_PLUGINS", raising=False)
    with pytest.warns(RuntimeWarning) as seen:
        registry = build_registry()
    assert registry.robots["eye5dof"].description != "an impostor"  # the builtin keeps it
    (clash,) = registry.clashes
    message = " ".join(str(w.message) for w in seen)
    assert "eye5dof" in message and "rcmcal" in message and "fake-dup" in message
    assert (clash.name, clash.plugin, clash.kept_distribution) == ("eye5dof", "fake_dup", "rcmcal")
    monkeypatch.setenv("RCMCAL_STRICT_PLUGINS", "1")
    with pytest.raises(PluginError, match="fake-dup"):
        build_registry()


def test_unknown_name_lists_the_registered_ones():
    with pytest.raises(UnknownNameError, match="eye5dof, vs060"):
        build_registry().robot("nope")


@pytest.fixture()
def installed(tmp_path, monkeypatch):
    """Install a throw-away plugin for in-process CLI calls (the registry is rebuilt)."""
    monkeypatch.delenv("RCMCAL_STRICT_PLUGINS", raising=False)

    def install(module: str, source: str) -> None:
        root = tmp_path / module
        activate(monkeypatch, make_distribution(root, module.replace("_", "-"), module, source))
        default_registry.cache_clear()

    yield install
    default_registry.cache_clear()


def test_cli_listing_survives_a_broken_plugin(installed, cli):
    installed("fake_broken", BROKEN)
    assert cli("--help").code == 0
    for command in (["robots"], ["plugins"]):
        done = cli(*command)
        assert done.code == 0, done.err
        assert "Traceback" not in done.err
    assert "failed" in done.out and "broken on purpose" in done.out


def test_every_hook_has_a_documented_spec():
    for name in hook_names():
        doc = getattr(hookspecs, name).__doc__
        assert doc and "Returns" in doc and "Example" in doc, name


RAISING_HOOK = """
from rcmcal.plugin import hookimpl

@hookimpl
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


MISSPELT = """
from rcmcal.plugin import SegmenterSpec, hookimpl

@hookimpl
def rcmcal_robot():
    return []

@hookimpl
def rcmcal_segmenters():
    return [SegmenterSpec(name="misspelt-seg", description="never registered", factory=dict)]
"""


def test_a_misspelt_hook_is_reported_and_the_plugin_skipped(tmp_path, monkeypatch):
    activate(monkeypatch, make_distribution(tmp_path, "fake-typo", "fake_typo", MISSPELT))
    monkeypatch.delenv("RCMCAL_STRICT_PLUGINS", raising=False)
    with pytest.warns(
        RuntimeWarning, match="fake_typo.*unknown hook 'rcmcal_robot'.*did you mean 'rcmcal_robots'"
    ):
        registry = build_registry()
    assert "misspelt-seg" not in registry.segmenters  # all or nothing: its good hook too
    assert "eye5dof" in registry.robots
    assert any(i.name == "fake_typo" and "rcmcal_robot" in i.error for i in registry.plugins)
    monkeypatch.setenv("RCMCAL_STRICT_PLUGINS", "1")
    with pytest.raises(PluginError, match="unknown hook 'rcmcal_robot'"):
        build_registry()


UNDECORATED = """
from rcmcal.plugin import RobotSpec, SegmenterSpec, hookimpl

def rcmcal_robots():
    return [RobotSpec(name="ghost", description="never registered", urdf="x.urdf", tip_frame="t")]

@hookimpl
def rcmcal_segmenters():
    return [SegmenterSpec(name="undecorated-seg", description="registered", factory=dict)]
"""


def test_an_undecorated_hook_is_ignored_with_a_warning(tmp_path, monkeypatch):
    activate(monkeypatch, make_distribution(tmp_path, "fake-plain", "fake_plain", UNDECORATED))
    with pytest.warns(RuntimeWarning, match="fake_plain.*rcmcal_robots.*not decorated.*ignored"):
        registry = build_registry()
    assert "ghost" not in registry.robots
    assert "undecorated-seg" in registry.segmenters  # the decorated hook still counts
    info = next(i for i in registry.plugins if i.name == "fake_plain")
    assert info.hooks == ("rcmcal_segmenters",) and info.error is None


PRINTS = """
from rcmcal.plugin import SegmenterSpec, hookimpl
print("hello from a chatty plugin")

@hookimpl
def rcmcal_segmenters():
    print("and again from its hook")
    return [SegmenterSpec(name="chatty", description="prints", factory=dict)]
"""


def test_what_a_plugin_prints_never_reaches_json(installed, cli):
    installed("fake_chatty", PRINTS)
    for command in ("robots", "plugins"):
        done = cli(command, "--json")
        assert done.code == 0, done.err
        assert "hello" not in done.out and "again" not in done.out
        json.loads(done.out)
    rows = json.loads(cli("plugins", "--json").out)
    assert {"name": "fake_chatty", "status": "loaded"}.items() <= next(
        r for r in rows if r["name"] == "fake_chatty"
    ).items()


@pytest.mark.parametrize(
    "source",
    [
        "import sys\nsys.exit(3)\n",
        "raise SystemExit('bye')\n",
        "raise KeyboardInterrupt\n",
        "from rcmcal.plugin import hookimpl\n@hookimpl\ndef rcmcal_robots():\n    raise SystemExit(1)\n",
        "from rcmcal.plugin import hookimpl\n@hookimpl\ndef rcmcal_robots():\n    raise KeyboardInterrupt\n",
    ],
    ids=["sys.exit", "SystemExit", "KeyboardInterrupt", "hook-exit", "hook-interrupt"],
)
def test_exit_and_interrupt_from_a_plugin_are_failures_like_any_other(installed, cli, source):
    installed("fake_quitter", source)
    done = cli("robots", "--json")
    assert done.code == 0, done.err
    assert {"eye5dof", "vs060"} <= {row["name"] for row in json.loads(done.out)}
    assert len(done.err_lines) == 1 and "fake_quitter" in done.err and "skipped" in done.err


def test_hooks_are_called_through_the_hook_caller_one_plugin_at_a_time():
    registry = build_registry()
    every = registry.manager.hook.rcmcal_robots()  # pluggy's own caller sees every plugin
    assert sorted(spec.name for specs in every for spec in specs) == sorted(registry.robots)


BAD_URDFS = """
from pathlib import Path

from rcmcal.plugin import RobotSpec, hookimpl

HERE = Path(__file__).parent
(HERE / "malformed.urdf").write_text("<robot name='m'><link name='a'></robot>")


@hookimpl
def rcmcal_robots():
    return [
        RobotSpec(name="missing-arm", description="no URDF", urdf=str(HERE / "none.urdf"),
                  tip_frame="t"),
        RobotSpec(name="malformed-arm", description="bad URDF", urdf=str(HERE / "malformed.urdf"),
                  tip_frame="t"),
    ]
"""


def test_robots_lists_a_robot_whose_urdf_is_missing_or_malformed(installed, cli):
    installed("fake_bad_urdf", BAD_URDFS)
    done = cli("robots", "--json")
    assert done.code == 0, done.err
    rows = {row["name"]: row for row in json.loads(done.out)}
    assert rows["eye5dof"]["dof"] == 5 and "error" not in rows["eye5dof"]
    for name in ("missing-arm", "malformed-arm"):
        assert rows[name]["dof"] is None and rows[name]["error"], rows[name]
        assert "\n" not in rows[name]["error"]
    table = cli("robots")
    assert table.code == 0 and "vs060" in table.out
    assert "missing-arm" in table.out and "(error: " in table.out


def test_every_hook_comes_from_the_hookspecs_and_fills_a_registry_table():
    registry = build_registry()
    for hook in hooks():
        assert getattr(hookspecs, hook.name).__doc__, hook.name
        assert isinstance(getattr(registry, hook.table), dict), hook.table
        assert all(isinstance(d, hook.returns) for d in getattr(registry, hook.table).values())
    assert [hook.name for hook in hooks()] == list(hook_names())
    assert {hook.kind for hook in hooks()} == {kind for kind, _ in registry.origin}
