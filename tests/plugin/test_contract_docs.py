"""docs/plugins.md and help(rcmcal.plugin) read the one declaration of the contracts: every
kind from the opening, every required and optional member, every tool-file key, and a complete
pyproject.toml per kind."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
import tomllib

import rcmcal.plugin
from rcmcal.contracts import KINDS, OPTIONAL, REQUIRED
from rcmcal.tracking.tool import KEYS

GUIDE = (Path(__file__).resolve().parents[2] / "docs" / "plugins.md").read_text()
TOML_BLOCK = re.compile(r"^```toml\n(.*?)^```", re.M | re.S)
ALL_KINDS = ("robot", *KINDS)


def _opening() -> str:
    return GUIDE.split("\n## ", 1)[0]


@pytest.mark.parametrize("kind", ALL_KINDS)
def test_the_opening_and_its_table_name_every_kind(kind):
    opening = _opening()
    assert re.search(rf"\*\*{kind}s\*\*", opening), kind
    assert re.search(rf"^\| {kind} \| `rcmcal_{kind.replace(' ', '_')}s` \|", opening, re.M)


@pytest.mark.parametrize("kind", KINDS)
def test_every_member_of_the_contracts_is_documented(kind):
    # the row of the contracts' table: it ends with the kind's base class
    (row,) = [x for x in GUIDE.splitlines() if x.startswith(f"| {kind} | `") and "Base`" in x]
    for name in REQUIRED[kind]:
        assert f"`{name}(" in row, (kind, name)
    for member in OPTIONAL[kind]:
        assert f"`{member.name}" in row, (kind, member.name)
    # help(rcmcal.plugin) names them too
    for name in (*REQUIRED[kind], *(m.name for m in OPTIONAL[kind])):
        assert name in rcmcal.plugin.__doc__, (kind, name)


def test_help_describes_todays_camera_not_the_old_one():
    doc = rcmcal.plugin.__doc__
    assert "frames() -> Iterator[Frame]" in doc and "stop() -> [Frame]" not in doc
    assert "ToolDefinition" in rcmcal.plugin.__all__


def test_every_key_of_the_tool_file_is_documented():
    for key in KEYS:
        assert f"| `{key}` |" in GUIDE, key


def test_a_complete_pyproject_for_every_kind():
    documents = [tomllib.loads(block) for block in TOML_BLOCK.findall(GUIDE)]
    complete = [d for d in documents if "build-system" in d and "project" in d]
    described = {d["project"]["description"].split(" plugin:")[0] for d in complete}
    assert described == {f"rcmcal {kind}" for kind in ALL_KINDS}
    for document in complete:
        (entry,) = document["project"]["entry-points"]["rcmcal"].values()
        assert entry.startswith("rcmcal_") and document["project"]["dependencies"]
