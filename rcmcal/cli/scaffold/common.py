"""What every kind's scaffold shares: the names of the package, the refusal of a used output
folder, the write of the whole package at once, the pyproject, and literals safe for any name.

Names are data, never code: they enter generated Python only as ``repr`` literals (:func:`q`),
comments and READMEs only as ``ascii`` literals (:func:`shown`).
"""

from __future__ import annotations

import ast
import keyword
import os
import re
import shutil
import tempfile
from pathlib import Path

from rcmcal.errors import RcmcalError

NAME_PATTERN = re.compile(r"^[a-z][a-z0-9]*([-_][a-z0-9]+)*$")
#: Longest plugin name accepted: it names a folder, a distribution and a module.
MAX_NAME_LENGTH = 64


class ScaffoldError(RcmcalError):
    """The plugin cannot be scaffolded: bad name, unusable URDF, output folder not empty."""


def names_for(name: str, kind: str = "robot") -> tuple[str, str]:
    """(distribution, import name) of the plugin package for the ``kind`` named ``name``."""
    if len(name) > MAX_NAME_LENGTH:
        raise ScaffoldError(
            f"{kind} name {name[:20]!r}... is {len(name)} characters long; use at most "
            f"{MAX_NAME_LENGTH}"
        )
    if not NAME_PATTERN.match(name):
        raise ScaffoldError(
            f"{kind} name {name!r}: use lowercase letters and digits, words joined by - or _ "
            "(e.g. ur5-needle), starting with a letter"
        )
    stem = name.replace("_", "-")
    distribution = f"rcmcal-{stem}"
    module = "rcmcal_" + stem.replace("-", "_")
    if keyword.iskeyword(module) or not module.isidentifier():  # pragma: no cover - defensive
        raise ScaffoldError(f"{kind} name {name!r} gives no valid Python module name")
    return distribution, module


def check_output(directory: Path) -> None:
    """Refuse an output that is a file or a folder that is not empty."""
    if directory.exists():
        if not directory.is_dir():
            raise ScaffoldError(f"{directory} exists and is not a folder; choose another with -o")
        if any(directory.iterdir()):
            raise ScaffoldError(
                f"{directory} exists and is not empty; refusing to overwrite it "
                "(choose another folder with -o, or remove it)"
            )


def write_package(directory: Path, files: dict[Path, str | bytes]) -> list[Path]:
    """Write ``files`` (relative paths: text or bytes) into a temporary folder beside
    ``directory``, then move it into place: a failure leaves nothing behind."""
    parent = directory.absolute().parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
        staging = Path(tempfile.mkdtemp(prefix=f".{directory.name[:40]}.", dir=parent))
    except OSError as exc:
        raise ScaffoldError(f"cannot write {directory}: {exc.strerror or exc}") from None
    try:
        for relative, content in files.items():
            (staging / relative).parent.mkdir(parents=True, exist_ok=True)
            if isinstance(content, bytes):
                (staging / relative).write_bytes(content)
            else:
                (staging / relative).write_text(content, encoding="utf-8")
        if directory.is_dir():  # empty (checked): replaced by the finished package
            directory.rmdir()
        os.replace(staging, directory)
    except OSError as exc:
        shutil.rmtree(staging, ignore_errors=True)
        raise ScaffoldError(f"cannot write {directory}: {exc.strerror or exc}") from None
    return [directory / relative for relative in files]


def pyproject(name: str, distribution: str, module: str, kind: str, package_data: str = "") -> str:
    """A complete ``pyproject.toml``: setuptools, the ``rcmcal`` entry point, a test extra;
    ``package_data`` a glob of files shipped beside the module (a robot's ``urdf/*.urdf``)."""
    data = (
        f'\n[tool.setuptools.package-data]\n{module} = ["{package_data}"]\n' if package_data else ""
    )
    return f"""\
[build-system]
requires = ["setuptools>=61"]
build-backend = "setuptools.build_meta"

[project]
name = "{distribution}"
version = "0.1.0"
description = "rcmcal {kind} plugin: {name}"
readme = "README.md"
requires-python = ">=3.10"
dependencies = ["rcmcal>=0.1"]

[project.optional-dependencies]
test = ["pytest>=7"]

# The entry point rcmcal discovers: `rcmcal plugins` lists the plugin once this is installed.
[project.entry-points.rcmcal]
{name} = "{module}"

[tool.setuptools.packages.find]
where = ["src"]
{data}"""


def q(text: str) -> str:
    """A Python string literal of ``text`` (``repr``: one line, every quote and control
    character escaped), safe for any name; double-quoted when that needs no escape, as
    ``ruff format`` writes it."""
    literal = repr(str(text))
    if literal.startswith("'") and "'" not in text and '"' not in text:
        literal = f'"{literal[1:-1]}"'
    return literal


def shown(text: str) -> str:
    """``text`` for comments and READMEs: quoted, escaped, ASCII, on one line."""
    return ascii(str(text))


def parses(text: str, what: str) -> ast.Module:
    """The generated module ``text`` parsed (a template bug otherwise, never the user's)."""
    try:
        return ast.parse(text)
    except SyntaxError as exc:  # pragma: no cover - a template bug
        raise ScaffoldError(f"generated {what} does not parse: {exc}") from None
