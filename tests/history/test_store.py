"""The SQLite store: runs in and out, newest first; one transaction per run; migrations."""

from __future__ import annotations

import os
import signal
import sqlite3
import subprocess
import sys
import time

import pytest

from rcmcal.history import migrate
from rcmcal.history.location import HistoryError, resolve_location
from rcmcal.history.schema import HEAD
from rcmcal.history.store import Store, open_store
from tests.history.helpers import rcm_record


@pytest.fixture()
def location(tmp_path):
    return resolve_location(str(tmp_path / "sub" / "h.sqlite"))


def _count(path, table="runs") -> int:
    with sqlite3.connect(path) as db:
        return db.execute(f"SELECT count(*) FROM {table}").fetchone()[0]


def test_runs_come_back_newest_first_with_their_results(location):
    with open_store(location) as store:
        first = store.add(rcm_record({"xz": 0.1, "xy": -0.2}, utc="2026-01-01T10:00:00Z"))
        second = store.add(
            rcm_record({"xz": 0.3}, kind="verify", utc="2026-01-02T10:00:00Z", instrument="N7")
        )
        other = store.add(rcm_record({"xz": 0.0}, robot="vs060", utc="2026-01-03T10:00:00Z"))
        runs = store.runs()
        assert [r["id"] for r in runs] == [other, second, first]
        xz = runs[2]["results"]["xz"]
        assert xz["position_error_mm"] == pytest.approx(0.1)
        assert xz["uncertainty"] == {
            "position_mm": 0.02,
            "deviation_deg": 0.05,
            "kind": "bootstrap_sigma",
        }
        assert xz["tolerance"] == {"position_mm": 0.5, "deviation_deg": 1.0}
        assert runs[2]["provenance"]["mode"] == "simulation"
        assert [r["id"] for r in store.runs(robot="eye5dof")] == [second, first]
        assert [r["id"] for r in store.runs(instrument="N7")] == [second]
        assert [r["id"] for r in store.runs(since_utc="2026-01-02T00:00:00Z")] == [other, second]


def test_the_schema_head_is_the_newest_migration_and_a_current_store_is_not_migrated(
    location, monkeypatch
):
    assert HEAD in migrate.known_revisions()
    from alembic.script import ScriptDirectory

    assert ScriptDirectory(str(migrate.scripts())).get_current_head() == HEAD
    open_store(location).close()
    calls = []
    monkeypatch.setattr(migrate, "upgrade", lambda engine: calls.append(engine))
    with open_store(location) as store:
        store.add(rcm_record({"xz": 0.1}))
    assert calls == []  # one SELECT of the revision, no migration


def test_a_store_of_a_newer_rcmcal_is_refused(location):
    open_store(location).close()
    path = location.url.removeprefix("sqlite:///")
    with sqlite3.connect(path) as db:
        db.execute("UPDATE alembic_version SET version_num = '9999'")
    with pytest.raises(HistoryError, match="newer than this rcmcal"):
        open_store(location)


def test_a_failure_between_the_rows_leaves_no_half_record(location, monkeypatch):
    from rcmcal.history.record import RunRecord

    with open_store(location) as store:
        store.add(rcm_record({"xz": 0.1}))
        monkeypatch.setattr(RunRecord, "device_rows", lambda self: 1 / 0)
        with pytest.raises(ZeroDivisionError):
            store.add(rcm_record({"xz": 0.2, "xy": 0.3}))
    path = location.url.removeprefix("sqlite:///")
    assert _count(path) == 1 and _count(path, "results") == 1


KILLED_WRITER = """
import sys, time
from pathlib import Path
from rcmcal.history.location import resolve_location
from rcmcal.history.record import RunRecord
from rcmcal.history.store import open_store
from tests.history.helpers import rcm_record

original = RunRecord.device_rows
def paused(self):  # the run's row and results are written, inside the open transaction
    Path(sys.argv[2]).write_text("inside")
    time.sleep(60)
    return original(self)
RunRecord.device_rows = paused
with open_store(resolve_location(sys.argv[1])) as store:
    store.add(rcm_record({"xz": 0.1, "xy": 0.2}))
"""


def test_a_sigkill_in_the_middle_of_a_write_leaves_the_store_consistent(location, tmp_path):
    """A writer killed between its run's rows: the run is not there, the store opens, the
    next run is written whole."""
    path = location.url.removeprefix("sqlite:///")
    open_store(location).close()
    marker = tmp_path / "inside"
    child = subprocess.Popen(
        [sys.executable, "-c", KILLED_WRITER, path, str(marker)],
        cwd=os.path.dirname(os.path.dirname(os.path.dirname(__file__))),
    )
    deadline = time.monotonic() + 60
    while not marker.exists() and child.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    assert marker.exists(), "the writer never reached the middle of its transaction"
    os.kill(child.pid, signal.SIGKILL)
    child.wait(timeout=30)
    assert child.returncode == -signal.SIGKILL
    assert _count(path) == 0 and _count(path, "results") == 0
    with open_store(location) as store:
        store.add(rcm_record({"xz": 0.1, "xy": 0.2}))
        (run,) = store.runs()
    assert set(run["results"]) == {"xz", "xy"}
    with sqlite3.connect(path) as db:
        assert db.execute("PRAGMA integrity_check").fetchone()[0] == "ok"


def test_reading_a_store_that_does_not_exist_creates_nothing(tmp_path):
    from rcmcal.history.reading import read_runs

    location = resolve_location(str(tmp_path / "never" / "h.sqlite"))
    assert read_runs(location) == []
    assert not (tmp_path / "never").exists()


def test_a_read_only_store_is_read(location):
    with open_store(location) as store:
        store.add(rcm_record({"xz": 0.1}))
    path = location.url.removeprefix("sqlite:///")
    os.chmod(path, 0o444)
    try:
        from rcmcal.history.reading import read_runs

        with Store(location, write=False) as store:
            assert len(store.runs()) == 1
        assert len(read_runs(location)) == 1
    finally:
        os.chmod(path, 0o644)


def _schema(location) -> dict:
    from sqlalchemy import create_engine, inspect

    engine = create_engine(location.url)
    try:
        found = inspect(engine)
        return {
            table: (
                [(c["name"], str(c["type"]), c["nullable"]) for c in found.get_columns(table)],
                sorted((i["name"], tuple(i["column_names"])) for i in found.get_indexes(table)),
                [
                    (f["constrained_columns"], f["referred_table"])
                    for f in found.get_foreign_keys(table)
                ],
            )
            for table in sorted(found.get_table_names())
        }
    finally:
        engine.dispose()


def test_a_new_store_has_the_schema_the_migrations_make(tmp_path, monkeypatch):
    """A new store is created at the newest schema and stamped, without running Alembic; the
    migrations from nothing give the same tables, columns, indexes and keys."""
    from sqlalchemy import create_engine

    created = resolve_location(str(tmp_path / "created.sqlite"))
    with monkeypatch.context() as patch:
        patch.setattr(migrate, "upgrade", lambda engine: pytest.fail("Alembic ran"))
        open_store(created).close()
    migrated = resolve_location(str(tmp_path / "migrated.sqlite"))
    engine = create_engine(migrated.url)
    migrate.upgrade(engine)
    engine.dispose()
    assert _schema(created) == _schema(migrated)
    assert set(_schema(created)) == {"alembic_version", "runs", "results", "devices"}
    assert migrate.current_revision(create_engine(created.url)) == HEAD
