"""``rcmcal robots`` and ``rcmcal plugins``: what is installed."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING, Any

from rcmcal.cli.commands.common import print_table
from rcmcal.cli.output import print_json

if TYPE_CHECKING:  # the registry loads every plugin: when a command runs
    from rcmcal.plugin.manager import PluginRegistry


def register(sub: argparse._SubParsersAction) -> None:
    robots = sub.add_parser("robots", help="list the registered robots")
    robots.add_argument("--json", action="store_true", help="print one JSON document")
    robots.set_defaults(func=run_robots)
    plugins = sub.add_parser("plugins", help="list the loaded plugins and what they provide")
    plugins.add_argument("--json", action="store_true", help="print one JSON document")
    plugins.add_argument(
        "--isolate",
        nargs="*",
        metavar="NAME",
        help="import each plugin (or those NAMEd) in a child process of its own: names a "
        "plugin that ends or hangs the process when imported (every command then ends with "
        "no word)",
    )
    plugins.set_defaults(func=run_plugins)


def robot_rows() -> list[dict]:
    """One row per registered robot; a robot whose URDF is missing or malformed is listed
    with ``dof: null`` and its ``error``, and never stops the listing of the others."""
    from rcmcal.plugin.manager import default_registry

    registry = default_registry()
    rows = []
    for name in sorted(registry.robots):
        spec = registry.robots[name]
        dof, error = _dof(spec.urdf, spec.tip_frame)
        row = {
            "name": name,
            "description": spec.description,
            "plugin": registry.origin[("robot", name)],
            "urdf": spec.urdf,
            "dof": dof,
            "tip_frame": spec.tip_frame,
        }
        if error:
            row["error"] = error
        rows.append(row)
    return rows


def _dof(urdf: str, tip_frame: str) -> tuple[int | None, str | None]:
    """(movable joints on the chain to the tip, None), or (None, why the URDF does not load)."""
    from rcmcal.robot.description import chain_dof

    try:
        return chain_dof(urdf, tip_frame), None
    except Exception as exc:  # one robot's broken URDF must not hide the others
        lines = str(exc).strip().splitlines() or [type(exc).__name__]
        return None, lines[0]


def run_robots(args: argparse.Namespace) -> int:
    rows = robot_rows()
    if args.json:
        print_json(rows)
    else:
        print_table(
            ["name", "dof", "plugin", "description"],
            [
                [
                    r["name"],
                    "?" if r["dof"] is None else r["dof"],
                    r["plugin"],
                    r["description"] + (f" (error: {r['error']})" if "error" in r else ""),
                ]
                for r in rows
            ],
        )
    return 0


def plugin_rows() -> list[dict]:
    from rcmcal.plugin.manager import default_registry

    registry = default_registry()
    provided: dict[str, list[str]] = {}
    for (kind, item), plugin in sorted(registry.origin.items()):
        provided.setdefault(plugin, []).append(f"{kind}:{item}")
    rows = []
    for info in registry.plugins:
        row = {
            "name": info.name,
            "distribution": info.distribution,
            "version": info.version,
            "hooks": list(info.hooks),
            "provides": provided.get(info.name, []),
            "status": "failed" if info.error else "loaded",
        }
        drivers = _driver_rows(registry, info.name)
        if drivers:
            row["drivers"] = drivers
        refused = [c for c in registry.clashes if c.plugin == info.name]
        if refused:  # a name another plugin registered first: this entry alone is refused
            row["refused"] = [
                {"kind": c.kind, "name": c.name, "kept_by": c.kept_by, "message": c.message()}
                for c in refused
            ]
        if info.error:
            row["error"] = info.error
        rows.append(row)
    return rows


def _driver_rows(registry: PluginRegistry, plugin: str) -> list[dict[str, Any]]:
    """The camera, robot and tracker drivers ``plugin`` provides, with their declared options."""
    rows = []
    for kind, table in (
        ("camera_driver", registry.camera_drivers),
        ("robot_driver", registry.robot_drivers),
        ("tracker_driver", registry.tracker_drivers),
    ):
        for name, spec in sorted(table.items()):
            if registry.origin.get((kind, name)) != plugin:
                continue
            rows.append(
                {
                    "kind": kind.replace("_", " "),
                    "name": name,
                    "available": spec.available,
                    "options": [option.to_json() for option in spec.options],
                }
            )
    return rows


def isolated_rows(names: list[str]) -> list[dict]:
    """:func:`plugin_rows`' rows from child processes (``--isolate``): one per plugin (those
    of ``names``; all when empty), none of them imported here; a failed one is also a
    warning."""
    import warnings

    from rcmcal.plugin.isolate import isolate_plugins

    rows = []
    for plugin in isolate_plugins(names):
        row = {
            "name": plugin.name,
            "distribution": plugin.distribution,
            "version": plugin.version,
            "provides": plugin.provides,
            "status": plugin.status,
        }
        if plugin.error:
            row["error"] = plugin.error
            where = f"plugin {plugin.name!r} from {plugin.distribution}"
            warnings.warn(f"{where}: {plugin.error}", RuntimeWarning, stacklevel=2)
        rows.append(row)
    return rows


def _refused_text(row: dict) -> str:
    """`` (refused: tracker_driver:sim, taken by plugin 'sim')`` for a row with clashes."""
    refused = row.get("refused") or []
    if not refused:
        return ""
    names = "; ".join(f"{c['kind']}:{c['name']} taken by plugin {c['kept_by']!r}" for c in refused)
    return f" (refused: {names})"


def run_plugins(args: argparse.Namespace) -> int:
    rows = plugin_rows() if args.isolate is None else isolated_rows(args.isolate)
    if args.json:
        print_json(rows)
    else:
        print_table(
            ["name", "distribution", "version", "status", "provides"],
            [
                [
                    r["name"],
                    r["distribution"],
                    r["version"],
                    r["status"] if r["status"] == "loaded" else f"failed: {r['error']}",
                    (", ".join(r["provides"]) or "-") + _refused_text(r),
                ]
                for r in rows
            ],
        )
    return 0
