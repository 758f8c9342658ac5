"""Helpers that install throw-away plugin distributions on ``sys.path`` for tests."""

from __future__ import annotations

import sys
import textwrap
from pathlib import Path


def make_distribution(
    root: Path, dist: str, module: str, source: str, entry_name: str | None = None
) -> Path:
    """Write ``module.py`` and a ``dist-info`` with an ``rcmcal`` entry point under ``root``."""
    root.mkdir(parents=True, exist_ok=True)
    (root / f"{module}.py").write_text(textwrap.dedent(source))
    info = root / f"{dist}-1.2.3.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {dist}\nVersion: 1.2.3\n")
    (info / "entry_points.txt").write_text(f"[rcmcal]\n{entry_name or module} = {module}\n")
    return root


def activate(monkeypatch, root: Path) -> None:  # noqa: ANN001
    monkeypatch.syspath_prepend(str(root))
    for name in list(sys.modules):
        if name.startswith("fake_"):
            del sys.modules[name]
