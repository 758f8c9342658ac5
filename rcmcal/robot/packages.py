"""Finding ROS packages for ``$(find PKG)``: the package paths given, then ``ROS_PACKAGE_PATH``
and ``AMENT_PREFIX_PATH``. Standard library only: the xacro sandbox's child process imports it.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from collections.abc import Iterable
from pathlib import Path

from rcmcal.errors import ArgumentError
from rcmcal.files import read_file_bytes

#: How many folder levels below a search root a package is looked for.
SEARCH_DEPTH = 2
#: Largest ``package.xml`` read, bytes (a manifest is a few kB).
MANIFEST_BYTES = 1_000_000


def search_roots(package_paths: Iterable[str]) -> list[tuple[str, Path]]:
    """The folders searched for packages, in order, each with where it came from."""
    roots = [("package path", Path(p)) for p in package_paths]
    for entry in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep):
        if entry:
            roots.append(("ROS_PACKAGE_PATH", Path(entry)))
    for entry in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        if entry:
            roots.append(("AMENT_PREFIX_PATH", Path(entry) / "share"))
    return roots


class _Unreadable(Exception):
    """A manifest that is no regular file, or too large: the folder is no package."""


def package_name(folder: Path) -> str | None:
    """The name a folder's ``package.xml`` gives, or None (no manifest, or unreadable: not a
    regular file, over :data:`MANIFEST_BYTES`, not XML). A FIFO or a device is never opened."""
    manifest = folder / "package.xml"
    if not manifest.is_file():
        return None
    try:
        data = read_file_bytes(manifest, "package.xml", _Unreadable, limit=MANIFEST_BYTES)
        name = ET.fromstring(data).find("name")
    except (_Unreadable, ET.ParseError):
        return None
    return None if name is None or not name.text else name.text.strip()


def _package_in(root: Path, name: str) -> Path | None:
    """``root`` itself, or a folder up to :data:`SEARCH_DEPTH` levels below it, that is ``name``."""
    level = [root]
    for _ in range(SEARCH_DEPTH + 1):
        for folder in level:
            if folder.name == name or package_name(folder) == name:
                return folder
        level = [c for folder in level for c in sorted(folder.iterdir()) if c.is_dir()]
    return None


def find_package(name: str, package_paths: Iterable[str] = ()) -> Path:
    """The folder of ROS package ``name``. Raises :class:`ArgumentError` naming it."""
    roots = search_roots(package_paths)
    for _, root in roots:
        found = _package_in(root, name) if root.is_dir() else None
        if found is not None:
            return found
    searched = ", ".join(f"{kind} {root}" for kind, root in roots[:4]) or (
        "no package path given; ROS_PACKAGE_PATH and AMENT_PREFIX_PATH are unset"
    )
    raise ArgumentError(
        "package_path",
        f"ROS package {name!r} not found (searched: {searched}); give the folder that holds it",
    )


def enclosing_package(path: Path, levels: int = 4) -> Path | None:
    """The nearest folder above ``path`` (up to ``levels`` up) that holds a ``package.xml``."""
    for folder in list(path.parents)[:levels]:
        if (folder / "package.xml").is_file():
            return folder
    return None
