"""The history on a real PostgreSQL server: runs in and out, concurrent writers, migrations."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from rcmcal.history.location import resolve_location
from rcmcal.history.store import open_store
from tests.history.helpers import rcm_record

ROOT = Path(__file__).resolve().parents[2]

WRITER = """
import sys
from rcmcal.history.location import resolve_location
from rcmcal.history.store import open_store
from tests.history.helpers import rcm_record
for i in range(int(sys.argv[3])):
    with open_store(resolve_location(sys.argv[1])) as store:
        store.add(rcm_record({"xz": i / 100, "xy": 0.0}, instrument=sys.argv[2]))
"""


def test_runs_go_in_and_come_back_out(postgres_url):
    location = resolve_location(postgres_url)
    with open_store(location) as store:
        first = store.add(rcm_record({"xz": 0.1, "xy": -0.2}, utc="2026-01-01T00:00:00Z"))
        second = store.add(rcm_record({"xz": 0.2}, kind="verify", utc="2026-01-02T00:00:00Z"))
        runs = store.runs()
    assert [r["id"] for r in runs] == [second, first]
    assert runs[1]["results"]["xy"]["position_error_mm"] == pytest.approx(-0.2)
    assert runs[1]["provenance"]["mode"] == "simulation"


def _writers(url: str, count: int, runs_each: int) -> list[subprocess.Popen]:
    return [
        subprocess.Popen(
            [sys.executable, "-c", WRITER, url, f"writer{i}", str(runs_each)],
            cwd=ROOT,
            stderr=subprocess.PIPE,
            text=True,
        )
        for i in range(count)
    ]


@pytest.mark.parametrize("backend", ["postgresql", "sqlite"])
def test_writers_at_once_on_a_new_store_all_land(backend, request, tmp_path):
    """Several processes migrate a new store at once (one does, the others wait and find it
    current) and write their runs side by side; every run lands whole."""
    if backend == "postgresql":
        url = request.getfixturevalue("postgres_url")
    else:
        url = str(tmp_path / "h.sqlite")
    children = _writers(url, 3, 4)
    for child in children:
        _, err = child.communicate(timeout=120)
        assert child.returncode == 0, err[-2000:]
    with open_store(resolve_location(url)) as store:
        runs = store.runs()
    assert len(runs) == 12
    assert {r["instrument_id"] for r in runs} == {"writer0", "writer1", "writer2"}
    assert all(set(r["results"]) == {"xz", "xy"} for r in runs)


@pytest.mark.slow
def test_two_calibrations_writing_into_one_postgres_at_once_both_land(postgres_url, tmp_path):
    argv = ["calibrate", "eye5dof", "--width", "640", "--height", "480", "--pixel-size-mm",
            "0.1", "--max-iterations", "1", "--history", postgres_url, "--json"]  # fmt: skip
    env = {**os.environ, "RCMCAL_HISTORY": str(tmp_path / "not-this.sqlite")}
    children = [
        subprocess.Popen(
            [sys.executable, "-m", "rcmcal", *argv, "--instrument-id", f"needle{i}"],
            cwd=tmp_path,
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for i in range(2)
    ]
    documents = []
    for child in children:
        out, err = child.communicate(timeout=300)
        assert child.returncode in (0, 1), err[-2000:]
        assert "warning" not in err, err
        documents.append(json.loads(out))
    with open_store(resolve_location(postgres_url)) as store:
        runs = store.runs()
    assert sorted(r["instrument_id"] for r in runs) == ["needle0", "needle1"]
    assert sorted(r["id"] for r in runs) == sorted(d["history"]["run_id"] for d in documents)
    for run in runs:
        assert set(run["results"]) == {"xz", "xy"} and len(run["devices"]) == 3
        assert run["provenance"]["command"].startswith("rcmcal calibrate eye5dof")
    assert not (tmp_path / "not-this.sqlite").exists()
