"""The plugin manager: discovery through the ``rcmcal`` entry-point group, registries by name.

A plugin that fails to import is reported with a warning and skipped, so ``--help`` and listings
always work; ``RCMCAL_STRICT_PLUGINS=1`` turns that into an error. Two plugins registering the
same name are rejected with a message naming both distributions.
"""

from __future__ import annotations

import importlib.metadata
import logging
import os
import warnings
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

import pluggy

from rcmcal import hookspecs
from rcmcal.descriptors import DriverSpec, RobotSpec, SegmenterSpec
from rcmcal.drivers.spec import CameraDriverSpec, RobotDriverSpec
from rcmcal.errors import PluginError, UnknownNameError

log = logging.getLogger(__name__)

ENTRY_POINT_GROUP = "rcmcal"
STRICT_ENV = "RCMCAL_STRICT_PLUGINS"
HOOK_NAMES = (
    "rcmcal_robots",
    "rcmcal_segmenters",
    "rcmcal_drivers",
    "rcmcal_camera_drivers",
    "rcmcal_robot_drivers",
)


@dataclass(frozen=True)
class PluginInfo:
    """One loaded (or failed) plugin: where it comes from and what it provides."""

    name: str
    distribution: str
    version: str
    hooks: tuple[str, ...] = ()
    error: str | None = None


@dataclass
class PluginRegistry:
    """Loaded plugins and what they register, each name mapped to its descriptor."""

    manager: pluggy.PluginManager
    plugins: list[PluginInfo] = field(default_factory=list)
    robots: dict[str, RobotSpec] = field(default_factory=dict)
    segmenters: dict[str, SegmenterSpec] = field(default_factory=dict)
    drivers: dict[str, DriverSpec] = field(default_factory=dict)
    camera_drivers: dict[str, CameraDriverSpec] = field(default_factory=dict)
    robot_drivers: dict[str, RobotDriverSpec] = field(default_factory=dict)
    #: descriptor name -> plugin name that registered it, per kind
    origin: dict[tuple[str, str], str] = field(default_factory=dict)

    def robot(self, name: str) -> RobotSpec:
        return _lookup(self.robots, name, "robot", "rcmcal robots")

    def segmenter(self, name: str) -> SegmenterSpec:
        return _lookup(self.segmenters, name, "segmenter", "rcmcal segmenters")

    def driver(self, name: str) -> DriverSpec:
        return _lookup(self.drivers, name, "driver", "rcmcal plugins")

    def camera_driver(self, name: str) -> CameraDriverSpec:
        return _lookup(self.camera_drivers, name, "camera driver", "rcmcal plugins")

    def robot_driver(self, name: str) -> RobotDriverSpec:
        return _lookup(self.robot_drivers, name, "robot driver", "rcmcal plugins")


def _lookup(table: dict[str, Any], name: str, kind: str, listing: str) -> Any:
    try:
        return table[name]
    except KeyError:
        known = ", ".join(sorted(table)) or "none"
        raise UnknownNameError(
            f"unknown {kind} {name!r} (registered: {known}; see `{listing}`)"
        ) from None


def new_manager() -> pluggy.PluginManager:
    """A plugin manager with rcmcal's hookspecs and no plugins."""
    manager = pluggy.PluginManager("rcmcal")
    manager.add_hookspecs(hookspecs)
    return manager


def _strict() -> bool:
    return os.environ.get(STRICT_ENV, "").strip() not in ("", "0", "false", "no")


def _hooks_of(plugin: Any) -> tuple[str, ...]:
    return tuple(name for name in HOOK_NAMES if callable(getattr(plugin, name, None)))


def build_registry(
    plugins: list[tuple[Any, str, str, str]] | None = None,
    entry_points: bool = True,
) -> PluginRegistry:
    """Load plugins and collect their descriptors.

    Args:
        plugins: extra ``(plugin_object, name, distribution, version)`` to register (tests,
            :mod:`rcmcal.testing`).
        entry_points: also discover the ``rcmcal`` entry-point group.
    """
    registry = PluginRegistry(manager=new_manager())
    candidates: list[tuple[Any, str, str, str]] = []
    if entry_points:
        for ep in sorted(importlib.metadata.entry_points(group=ENTRY_POINT_GROUP), key=_ep_key):
            dist = ep.dist.name if ep.dist is not None else "unknown"
            version = ep.dist.version if ep.dist is not None else "unknown"
            try:
                module = ep.load()
            except Exception as exc:  # a broken plugin must never break the tool
                reason = f"{type(exc).__name__}: {exc}"
                message = f"plugin {ep.name!r} from {dist} failed to load ({reason}); skipped"
                if _strict():
                    raise PluginError(message.replace("; skipped", "")) from exc
                warnings.warn(message, RuntimeWarning, stacklevel=2)
                registry.plugins.append(PluginInfo(ep.name, dist, version, (), reason))
                continue
            candidates.append((module, ep.name, dist, version))
    candidates.extend(plugins or [])
    for plugin, name, dist, version in candidates:
        registry.manager.register(plugin, name=name)
        try:
            _collect(registry, plugin, name, dist)
        except _BrokenHook as exc:  # imports, but its hook fails: skipped like an import error
            if _strict() or not entry_points:
                raise PluginError(str(exc)) from exc
            warnings.warn(f"{exc}; skipped", RuntimeWarning, stacklevel=2)
            registry.manager.unregister(plugin)
            registry.plugins.append(PluginInfo(name, dist, version, (), str(exc)))
            continue
        registry.plugins.append(PluginInfo(name, dist, version, _hooks_of(plugin)))
    return registry


class _BrokenHook(Exception):
    """A plugin's hook raised or returned something that is not its descriptor type."""


def _ep_key(ep: importlib.metadata.EntryPoint) -> tuple[str, str]:
    return (ep.dist.name if ep.dist is not None else "", ep.name)


def _collect(registry: PluginRegistry, plugin: Any, name: str, dist: str) -> None:
    tables = {
        "rcmcal_robots": ("robot", registry.robots, RobotSpec),
        "rcmcal_segmenters": ("segmenter", registry.segmenters, SegmenterSpec),
        "rcmcal_drivers": ("driver", registry.drivers, DriverSpec),
        "rcmcal_camera_drivers": ("camera driver", registry.camera_drivers, CameraDriverSpec),
        "rcmcal_robot_drivers": ("robot driver", registry.robot_drivers, RobotDriverSpec),
    }
    dists = {info.name: info.distribution for info in registry.plugins}
    collected = []  # check everything first, then register all or nothing
    for hook, (kind, table, expected) in tables.items():
        impl = getattr(plugin, hook, None)
        if not callable(impl):
            continue
        try:
            items = list(impl() or [])
        except Exception as exc:
            raise _BrokenHook(
                f"plugin {name!r} from {dist}: {hook}() raised {type(exc).__name__}: {exc}"
            ) from exc
        for item in items:
            if not isinstance(item, expected):
                raise _BrokenHook(
                    f"plugin {name!r} from {dist}: {hook}() must return {expected.__name__} "
                    f"objects, got {type(item).__name__}"
                )
            if item.name in table or any(
                item.name == c[2].name and kind == c[0] for c in collected
            ):
                other = registry.origin.get((kind, item.name), name)
                raise PluginError(
                    f"{kind} name {item.name!r} is registered twice: by plugin {other!r} "
                    f"(distribution {dists.get(other, '?')}) and by plugin {name!r} "
                    f"(distribution {dist}); uninstall one of them"
                )
            collected.append((kind, table, item))
    for kind, table, item in collected:
        table[item.name] = item
        registry.origin[(kind, item.name)] = name


@lru_cache(maxsize=1)
def default_registry() -> PluginRegistry:
    """The registry of every installed plugin (loaded once per process)."""
    return build_registry()
