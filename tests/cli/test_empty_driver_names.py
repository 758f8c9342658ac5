"""An empty driver or segmenter name is refused, never read as "none given" (issue 36, item 3):
``--tracker-driver ''`` once ran the simulated cameras instead of the tracker meant."""

from __future__ import annotations

import pytest

from tests.cli.test_fuzz_files import cli  # noqa: F401 - the in-process CLI, bounded

CASES = [
    ["calibrate", "eye5dof", "--tracker-driver", ""],
    ["calibrate", "eye5dof", "--tracker-driver", " "],
    ["calibrate", "eye5dof", "--robot-driver", ""],
    ["calibrate", "eye5dof", "--driver", ""],
    ["calibrate", "eye5dof", "--camera-driver", ""],
    ["calibrate", "eye5dof", "--segmenter", ""],
    ["calibrate", "eye5dof", "--tracker-driver", " sim"],
    ["record", "--camera-driver", "", "--frames", "1", "-o", "unused"],
    ["evaluate", "unused", "--pixel-size-mm", "0.016", "--needle-length-mm", "35",
     "--segmenter", ""],
    ["study", "eye5dof", "--samples", "1", "--segmenter", "", "-o", "unused"],
]  # fmt: skip


@pytest.mark.parametrize("argv", CASES, ids=[" ".join(repr(a) for a in c[:4]) for c in CASES])
def test_an_empty_name_is_one_line(cli, tmp_path, monkeypatch, argv):  # noqa: F811
    monkeypatch.chdir(tmp_path)
    result = cli(*argv)
    assert result.code == 2, result.err
    assert len(result.err_lines) == 1, result.err
    assert "empty name" in result.err or "blanks" in result.err, result.err
    assert result.out == "" and list(tmp_path.iterdir()) == []
