"""Each installed plugin imported once in a child process (``rcmcal plugins --isolate``).

A plugin that ends the process while it is imported (``os._exit`` from C code, a crash, a
hang) would end every rcmcal command without a word; in-process, rcmcal only refuses the
Python-level ``os._exit`` (:class:`~rcmcal.plugin.manager.ExitCalled`). Here each entry point
of the ``rcmcal`` group is imported, and its hooks called, in a Python process of its own, so
the one that does is named with how its process ended. Nothing is loaded in this process.
"""

from __future__ import annotations

import importlib.metadata
import json
import os
import subprocess
import sys
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

from rcmcal.errors import UnknownNameError
from rcmcal.plugin.manager import ENTRY_POINT_GROUP

#: Seconds one plugin's child process may take (import and hooks) before it is called hung.
ISOLATE_TIMEOUT_S = 30.0
#: Child processes at once.
PARALLEL = 4
#: Starts the child's one result line on its stdout (a plugin may print too).
MARK = "@@rcmcal-isolate@@ "

#: The child: import one entry point, register it alone (strict), print one result line.
CHILD = f"""
import contextlib, importlib.metadata, io, json, sys
name, value, dist, version = sys.argv[1:5]
try:
    with contextlib.redirect_stdout(io.StringIO()):
        from rcmcal.plugin.manager import build_registry
        module = importlib.metadata.EntryPoint(name, value, {ENTRY_POINT_GROUP!r}).load()
        registry = build_registry([(module, name, dist, version)], entry_points=False)
    result = {{"status": "loaded", "provides": sorted(f"{{k}}:{{i}}" for k, i in registry.origin)}}
except BaseException as exc:
    lines = str(exc).strip().splitlines()
    reason = type(exc).__name__ + (": " + lines[0][:200] if lines else "")
    result = {{"status": "failed", "error": reason}}
sys.stdout.write("\\n{MARK}" + json.dumps(result) + "\\n")
sys.stdout.flush()
"""


@dataclass(frozen=True)
class IsolatedPlugin:
    """How one plugin fared in its own process."""

    name: str
    distribution: str
    version: str
    status: str  #: "loaded" or "failed"
    provides: list[str] = field(default_factory=list)
    error: str | None = None


def isolate_plugins(
    names: Sequence[str] = (), timeout_s: float | None = None
) -> list[IsolatedPlugin]:
    """Every entry point of the ``rcmcal`` group (those named ``names``; all when empty),
    each tried in a child process (at most ``timeout_s`` s each, default
    :data:`ISOLATE_TIMEOUT_S`; :data:`PARALLEL` at a time), in the listing's order.

    Raises:
        UnknownNameError: a name that no installed plugin has.
    """
    points = sorted(
        importlib.metadata.entry_points(group=ENTRY_POINT_GROUP),
        key=lambda ep: (ep.dist.name if ep.dist is not None else "", ep.name),
    )
    unknown = sorted(set(names) - {ep.name for ep in points})
    if unknown:
        known = ", ".join(sorted({ep.name for ep in points})) or "none"
        raise UnknownNameError(f"no plugin named {', '.join(unknown)} (installed: {known})")
    if names:
        points = [ep for ep in points if ep.name in names]
    limit = ISOLATE_TIMEOUT_S if timeout_s is None else timeout_s
    with ThreadPoolExecutor(max_workers=PARALLEL) as pool:
        return list(pool.map(lambda ep: _try(ep, limit), points))


def _try(ep: importlib.metadata.EntryPoint, timeout_s: float) -> IsolatedPlugin:
    dist = ep.dist.name if ep.dist is not None else "unknown"
    version = ep.dist.version if ep.dist is not None else "unknown"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in sys.path if p)}
    argv = [sys.executable, "-c", CHILD, ep.name, ep.value, dist, version]
    try:
        done = subprocess.run(
            argv,
            capture_output=True,
            text=True,
            errors="replace",
            timeout=timeout_s,
            env=env,
            stdin=subprocess.DEVNULL,
        )
    except subprocess.TimeoutExpired:
        error = f"its import did not end within {timeout_s:g} s (killed)"
        return IsolatedPlugin(ep.name, dist, version, "failed", error=error)
    result = _result(done.stdout)
    if result is None:
        error = _how_it_ended(done.returncode)
        return IsolatedPlugin(ep.name, dist, version, "failed", error=error)
    return IsolatedPlugin(
        ep.name,
        dist,
        version,
        result.get("status", "failed"),
        list(result.get("provides", [])),
        result.get("error"),
    )


def _result(stdout: str) -> dict | None:
    """The child's result line (the last one marked), or None when it never printed one."""
    for line in reversed(stdout.splitlines()):
        if line.startswith(MARK):
            try:
                return json.loads(line[len(MARK) :])
            except ValueError:
                return None
    return None


def _how_it_ended(returncode: int) -> str:
    if returncode < 0:
        return f"its import killed the process (signal {-returncode}), with no Python error"
    return (
        f"its import ended the process (exit code {returncode}) with no Python error: "
        "os._exit or exit() from C code; uninstall it, or ask its authors"
    )
