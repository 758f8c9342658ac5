"""The plugin manager: discovery through the ``rcmcal`` entry-point group, registries by name.

Hooks are the functions of :mod:`rcmcal.plugin.hookspecs`; a plugin implements one by decorating a
function of that name with :data:`rcmcal.plugin.hookimpl`. rcmcal calls it through pluggy's hook
caller (``manager.hook.rcmcal_robots()``) of a manager holding that plugin alone, one plugin at
a time, so that one broken plugin never takes the others down; the registry's own manager then
holds every plugin that passed. A plugin is skipped, with a warning, when it fails to import (any
exception, ``SystemExit``, ``KeyboardInterrupt`` and other ``BaseException`` subclasses
included; a real Ctrl-C or SIGTERM still ends the command), implements a hook rcmcal does not
know (``rcmcal_robot`` for ``rcmcal_robots``), or its hook raises or returns the wrong type;
``RCMCAL_STRICT_PLUGINS=1`` turns that into an error. What a plugin prints on stdout while it is
imported or its hooks run is captured (logged with ``-v``), so it never corrupts ``--json``. An
undecorated function named like a hook is not a hook: it is ignored with a warning. A name
already registered for its kind keeps its first owner (rcmcal's builtins load before any third
party): the clashing entry alone is refused, with a warning naming both plugins and
distributions, listed by ``rcmcal plugins`` (:class:`Clash`); the rest of that plugin loads and
every other command works. See docs/plugins.md.
"""

from __future__ import annotations

import contextlib
import difflib
import importlib.metadata
import inspect
import io
import logging
import os
import typing
import warnings
from collections.abc import Iterator
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

import pluggy

from rcmcal.errors import Interrupted, PluginError, UnknownNameError
from rcmcal.plugin import hookspecs
from rcmcal.plugin.specs import (
    CameraDriverSpec,
    RobotDriverSpec,
    SegmenterSpec,
    TrackerDriverSpec,
)
from rcmcal.robot.spec import RobotSpec

log = logging.getLogger(__name__)

ENTRY_POINT_GROUP = "rcmcal"
STRICT_ENV = "RCMCAL_STRICT_PLUGINS"
HOOK_PREFIX = "rcmcal_"
#: What a failing plugin may raise and still be skipped rather than end the process: anything
#: (``SystemExit``, ``KeyboardInterrupt`` and other ``BaseException`` subclasses included) but
#: a real signal, :class:`~rcmcal.errors.Interrupted`, re-raised before this is caught.
PLUGIN_FAILURES = (BaseException,)
#: Characters of a plugin's captured stdout shown in the log.
CAPTURED_SHOWN = 200


@dataclass(frozen=True)
class PluginInfo:
    """One loaded (or failed) plugin: where it comes from and what it provides."""

    name: str
    distribution: str
    version: str
    hooks: tuple[str, ...] = ()
    error: str | None = None


@dataclass(frozen=True)
class Clash:
    """An entry refused because its name was taken: ``kind`` (a hook's, ``tracker_driver``)
    and ``name``; the plugin (and distribution) refused, and the one that keeps the name."""

    kind: str
    name: str
    plugin: str
    distribution: str
    kept_by: str
    kept_distribution: str

    def message(self) -> str:
        return (
            f"{self.kind.replace('_', ' ')} name {self.name!r} is registered twice: kept by "
            f"plugin {self.kept_by!r} (distribution {self.kept_distribution}), refused from "
            f"plugin {self.plugin!r} (distribution {self.distribution}); rename one of them"
        )


@dataclass
class PluginRegistry:
    """Loaded plugins and what they register, each name mapped to its descriptor.

    Each hook ``rcmcal_<kind>s`` of :mod:`rcmcal.plugin.hookspecs` fills the table ``<kind>s``.
    """

    manager: pluggy.PluginManager
    plugins: list[PluginInfo] = field(default_factory=list)
    robots: dict[str, RobotSpec] = field(default_factory=dict)
    segmenters: dict[str, SegmenterSpec] = field(default_factory=dict)
    camera_drivers: dict[str, CameraDriverSpec] = field(default_factory=dict)
    robot_drivers: dict[str, RobotDriverSpec] = field(default_factory=dict)
    tracker_drivers: dict[str, TrackerDriverSpec] = field(default_factory=dict)
    #: descriptor name -> plugin name that registered it, per kind
    origin: dict[tuple[str, str], str] = field(default_factory=dict)
    #: entries refused because their name was already taken (first registered keeps it)
    clashes: list[Clash] = field(default_factory=list)

    def plugin_of(self, kind: str, name: str) -> str | None:
        """The plugin that registered ``name`` as ``kind`` (``"camera driver"`` or
        ``"camera_driver"``), or None (added by hand, as a test does)."""
        return self.origin.get((kind.replace(" ", "_"), name))

    def robot(self, name: str) -> RobotSpec:
        return _lookup(self.robots, name, "robot", "rcmcal robots", self.plugins)

    def segmenter(self, name: str) -> SegmenterSpec:
        return _lookup(self.segmenters, name, "segmenter", "rcmcal segmenters", self.plugins)

    def camera_driver(self, name: str) -> CameraDriverSpec:
        return _lookup(self.camera_drivers, name, "camera driver", "rcmcal plugins", self.plugins)

    def robot_driver(self, name: str) -> RobotDriverSpec:
        return _lookup(self.robot_drivers, name, "robot driver", "rcmcal plugins", self.plugins)

    def tracker_driver(self, name: str) -> TrackerDriverSpec:
        return _lookup(self.tracker_drivers, name, "tracker driver", "rcmcal plugins", self.plugins)


def empty_registry() -> PluginRegistry:
    """A registry with no plugins at all (a robot given by its spec needs nothing else)."""
    return PluginRegistry(manager=new_manager())


def _lookup(
    table: dict[str, Any], name: str, kind: str, listing: str, plugins: list[PluginInfo]
) -> Any:
    """``table[name]``, else one line naming what is registered and the plugins that failed
    to load (the name may be theirs)."""
    try:
        return table[name]
    except KeyError:
        known = ", ".join(sorted(table)) or "none"
        failed = [f"{info.name!r} ({info.error})" for info in plugins if info.error]
        hint = f"; plugins that failed to load: {', '.join(failed)}" if failed else ""
        raise UnknownNameError(
            f"unknown {kind} {name!r} (registered: {known}; see `{listing}`){hint}"
        ) from None


@dataclass(frozen=True)
class Hook:
    """One hookspec of :mod:`rcmcal.plugin.hookspecs`: ``rcmcal_<kind>s() -> list[<returns>]``."""

    name: str
    kind: str
    table: str
    returns: type


@lru_cache(maxsize=1)
def hooks() -> tuple[Hook, ...]:
    """Every hook, in the order :mod:`rcmcal.plugin.hookspecs` defines them; the descriptor type each
    returns is read from the hookspec's return annotation."""
    manager = new_manager()
    found = []
    for name, function in vars(hookspecs).items():
        if not name.startswith(HOOK_PREFIX) or manager.parse_hookspec_opts(hookspecs, name) is None:
            continue
        (returns,) = typing.get_args(typing.get_type_hints(function)["return"])
        table = name.removeprefix(HOOK_PREFIX)
        found.append(Hook(name, table.removesuffix("s"), table, returns))
    return tuple(found)


def hook_names() -> tuple[str, ...]:
    """The names of every hook (from :mod:`rcmcal.plugin.hookspecs`)."""
    return tuple(hook.name for hook in hooks())


def new_manager() -> pluggy.PluginManager:
    """A plugin manager with rcmcal's hookspecs and no plugins."""
    manager = pluggy.PluginManager("rcmcal")
    manager.add_hookspecs(hookspecs)
    return manager


def _strict() -> bool:
    return os.environ.get(STRICT_ENV, "").strip() not in ("", "0", "false", "no")


class _BrokenPlugin(Exception):
    """A plugin that imports but cannot be used: unknown hook, a hook that raises or returns
    something that is not its descriptor type."""


class ExitCalled(BaseException):
    """A plugin called ``os._exit`` while it was imported or its hook ran (refused: it would
    end rcmcal with no word; ``rcmcal plugins --isolate`` also finds exits from C code)."""


@contextlib.contextmanager
def _no_exit() -> Iterator[None]:
    """``os._exit`` raises :class:`ExitCalled` while the block runs (a plugin's import or
    hook), instead of ending the process without a word."""
    real = os._exit

    def refuse(code: int = 0) -> typing.NoReturn:
        raise ExitCalled(f"called os._exit({code})")

    os._exit = refuse
    try:
        yield
    finally:
        os._exit = real


@contextlib.contextmanager
def _captured(plugin: str, what: str) -> Iterator[None]:
    """Capture what a plugin prints on stdout (it would corrupt ``--json``); logged."""
    buffer = io.StringIO()
    try:
        with contextlib.redirect_stdout(buffer):
            yield
    finally:
        text = buffer.getvalue()
        if text:
            log.info(
                "plugin %r printed during %s (captured): %r", plugin, what, text[:CAPTURED_SHOWN]
            )


def _reason(exc: BaseException) -> str:
    """One line: the exception's type and its first line (a plugin's message may be long)."""
    lines = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {lines[0]}" if lines else type(exc).__name__


def build_registry(
    plugins: list[tuple[Any, str, str, str]] | None = None,
    entry_points: bool = True,
) -> PluginRegistry:
    """Load plugins and collect their descriptors.

    Args:
        plugins: extra ``(plugin_object, name, distribution, version)`` to register (tests,
            :mod:`rcmcal.testing`).
        entry_points: also discover the ``rcmcal`` entry-point group. Without it (the test
            kit), a broken plugin raises :class:`~rcmcal.errors.PluginError` instead of being
            skipped.
    """
    registry = empty_registry()
    candidates = _load_entry_points(registry) if entry_points else []
    candidates.extend(plugins or [])
    for plugin, name, dist, version in candidates:
        where = f"plugin {name!r} from {dist}"
        try:
            solo = _solo_manager(plugin, name, where)
            _collect(registry, solo, plugin, name, dist, strict=not entry_points)
            _join(registry.manager, plugin, name, where)
        except _BrokenPlugin as exc:
            _skip(registry, PluginInfo(name, dist, version, (), str(exc)), strict=not entry_points)
            continue
        implemented = {caller.name for caller in solo.get_hookcallers(plugin) or []}
        hooks_of = tuple(hook for hook in hook_names() if hook in implemented)
        registry.plugins.append(PluginInfo(name, dist, version, hooks_of))
    registry.manager.check_pending()  # every hook registered has a spec
    return registry


def _skip(
    registry: PluginRegistry, info: PluginInfo, message: str | None = None, strict: bool = False
) -> None:
    """Record a plugin that cannot be used; an error in strict mode, else a warning."""
    message = message or info.error
    if strict or _strict():
        raise PluginError(message)
    warnings.warn(f"{message}; skipped", RuntimeWarning, stacklevel=3)
    registry.plugins.append(info)


def _load_entry_points(registry: PluginRegistry) -> list[tuple[Any, str, str, str]]:
    """Import every plugin of the entry-point group; a failure is recorded and skipped."""
    candidates = []
    for ep in sorted(importlib.metadata.entry_points(group=ENTRY_POINT_GROUP), key=_ep_key):
        dist = ep.dist.name if ep.dist is not None else "unknown"
        version = ep.dist.version if ep.dist is not None else "unknown"
        try:
            with _captured(ep.name, "import"), _no_exit():
                module = ep.load()
        except Interrupted:  # Ctrl-C or SIGTERM while plugins import: the command ends
            raise
        except PLUGIN_FAILURES as exc:  # a broken plugin must never break the tool
            reason = _reason(exc)
            message = f"plugin {ep.name!r} from {dist} failed to load ({reason})"
            _skip(registry, PluginInfo(ep.name, dist, version, (), reason), message)
            continue
        candidates.append((module, ep.name, dist, version))
    return candidates


#: The distribution of rcmcal's builtin plugins: loaded first, so their names are kept.
BUILTIN_DISTRIBUTION = "rcmcal"


def _ep_key(ep: importlib.metadata.EntryPoint) -> tuple[bool, str, str]:
    """Builtins first, then by distribution and name: the first registered keeps a name."""
    dist = ep.dist.name if ep.dist is not None else ""
    return (dist != BUILTIN_DISTRIBUTION, dist, ep.name)


def _solo_manager(plugin: Any, name: str, where: str) -> pluggy.PluginManager:
    """A manager holding only ``plugin``, whose hook callers call it alone. Raises
    :class:`_BrokenPlugin` for a hook rcmcal does not know or arguments that do not match."""
    manager = new_manager()
    _warn_undecorated(manager, plugin, where)
    try:
        manager.register(plugin, name=name)
    except (ValueError, pluggy.PluginValidationError) as exc:
        raise _BrokenPlugin(f"{where}: {_reason(exc)}") from None
    known = hook_names()
    implemented = {caller.name for caller in manager.get_hookcallers(plugin) or []}
    for hook in sorted(implemented - set(known)):
        close = difflib.get_close_matches(hook, known, n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise _BrokenPlugin(
            f"{where}: unknown hook {hook!r}{hint}; rcmcal's hooks are {', '.join(known)}"
        )
    manager.check_pending()
    return manager


def _join(manager: pluggy.PluginManager, plugin: Any, name: str, where: str) -> None:
    """Register a checked plugin with the registry's manager (whose hooks call them all)."""
    try:
        manager.register(plugin, name=name)
    except ValueError as exc:  # two entry points of one name
        raise _BrokenPlugin(f"{where}: {_reason(exc)}") from None


def _warn_undecorated(manager: pluggy.PluginManager, plugin: Any, where: str) -> None:
    """Warn about functions named like hooks but not decorated with ``@hookimpl``
    (:data:`rcmcal.plugin.hookimpl`)."""
    for attribute in dir(plugin):
        if not attribute.startswith(HOOK_PREFIX):
            continue
        value = inspect.getattr_static(plugin, attribute, None)
        if isinstance(value, staticmethod | classmethod):
            value = value.__func__
        if not inspect.isfunction(value):
            continue
        if manager.parse_hookimpl_opts(plugin, attribute) is None:
            warnings.warn(
                f"{where}: {attribute}() is not decorated with @hookimpl (from rcmcal.plugin), "
                "so it is not a hook; ignored",
                RuntimeWarning,
                stacklevel=4,
            )


def _call_one(solo: pluggy.PluginManager, hook: Hook, where: str) -> list:
    """The descriptors a plugin returns from ``hook``, called through the hook caller of its
    own manager; raises :class:`_BrokenPlugin` on any failure or a wrong type."""
    try:
        with _captured(where, hook.name), _no_exit():
            results = getattr(solo.hook, hook.name)()
            items = [item for result in results for item in (result or [])]
    except Interrupted:
        raise
    except PLUGIN_FAILURES as exc:
        raise _BrokenPlugin(f"{where}: {hook.name}() raised {_reason(exc)}") from None
    for item in items:
        if not isinstance(item, hook.returns):
            raise _BrokenPlugin(
                f"{where}: {hook.name}() must return {hook.returns.__name__} objects, "
                f"got {type(item).__name__}"
            )
    return items


def _collect(
    registry: PluginRegistry,
    solo: pluggy.PluginManager,
    plugin: Any,
    name: str,
    dist: str,
    strict: bool = False,
) -> None:
    """Call each hook of ``plugin`` and add its descriptors: all of them or none (a broken
    hook). A name already taken for its kind is refused alone (:class:`Clash`, a warning; an
    error when ``strict``); the plugin's other entries are added."""
    where = f"plugin {name!r} from {dist}"
    implemented = {caller.name for caller in solo.get_hookcallers(plugin) or []}
    collected: list[tuple[Hook, Any]] = []  # check everything first, then register
    clashes: list[Clash] = []
    for hook in hooks():
        if hook.name not in implemented:
            continue
        for item in _call_one(solo, hook, where):
            table = getattr(registry, hook.table)
            if item.name in table or any(h == hook and i.name == item.name for h, i in collected):
                clashes.append(_clash(registry, hook.kind, item.name, name, dist))
                continue
            collected.append((hook, item))
    for clash in clashes:
        if strict or _strict():
            raise PluginError(clash.message())
        warnings.warn(f"{clash.message()}; refused", RuntimeWarning, stacklevel=3)
    registry.clashes.extend(clashes)
    for hook, item in collected:
        getattr(registry, hook.table)[item.name] = item
        registry.origin[(hook.kind, item.name)] = name


def _clash(registry: PluginRegistry, kind: str, item: str, name: str, dist: str) -> Clash:
    dists = {info.name: info.distribution for info in registry.plugins}
    other = registry.origin.get((kind, item), name)
    return Clash(kind, item, name, dist, other, dists.get(other, dist if other == name else "?"))


@lru_cache(maxsize=1)
def default_registry() -> PluginRegistry:
    """The registry of every installed plugin (loaded once per process)."""
    return build_registry()
