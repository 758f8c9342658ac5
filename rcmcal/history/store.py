"""The history's database: open it, keep its schema current, add a run, read runs back.

One run is one transaction (:meth:`Store.add`): its ``runs`` row, its results and its devices
land together or not at all, so a process killed while writing leaves no half record (SQLite
rolls the journal back, PostgreSQL the transaction). SQLite runs with ``BEGIN IMMEDIATE``
(the write lock is taken when the transaction starts, so two writers queue instead of failing
to upgrade a read lock) and waits up to :data:`SQLITE_TIMEOUT_S` for it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from rcmcal.history.location import HistoryError, StoreLocation

if TYPE_CHECKING:
    from sqlalchemy.engine import Engine

    from rcmcal.history.record import RunRecord

#: Seconds a writer waits for another's SQLite write lock.
SQLITE_TIMEOUT_S = 30.0
#: Seconds to wait for a PostgreSQL server to answer.
CONNECT_TIMEOUT_S = 10


class Store:
    """An open history (see the module docstring). ``write=False`` opens it for reading only
    (SQLite: deferred transactions, so a read-only file can be read)."""

    def __init__(self, location: StoreLocation, write: bool = True) -> None:
        self.location = location
        self.engine = _engine(location, write)

    def __enter__(self) -> Store:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        self.engine.dispose()

    def ensure_schema(self) -> None:
        """Bring the schema to :data:`~rcmcal.history.schema.HEAD` (one ``SELECT`` when it is
        already there). Raises :class:`HistoryError` for a store of a newer rcmcal."""
        from rcmcal.history import migrate
        from rcmcal.history.schema import HEAD

        revision = migrate.current_revision(self.engine)
        if revision == HEAD:
            return
        if revision is not None and revision not in migrate.known_revisions():
            raise HistoryError(
                f"the history {self.location.shown} has schema revision {revision}, newer than "
                f"this rcmcal's ({HEAD}): upgrade rcmcal to use it"
            )
        migrate.create_or_upgrade(self.engine)

    def add(self, record: RunRecord) -> int:
        """Write one run (its row, results and devices) in one transaction; its id."""
        from rcmcal.history.schema import devices, results, runs

        with self.engine.begin() as connection:
            inserted = connection.execute(runs.insert().values(**_finite(record.run_row())))
            run_id = int(inserted.inserted_primary_key[0])
            rows = [{**_finite(row), "run_id": run_id} for row in record.result_rows()]
            if rows:
                connection.execute(results.insert(), rows)
            devs = [{**row, "run_id": run_id} for row in record.device_rows()]
            if devs:
                connection.execute(devices.insert(), devs)
        return run_id

    def runs(
        self,
        robot: str | None = None,
        instrument: str | None = None,
        since_utc: str | None = None,
        kinds: Sequence[str] = (),
    ) -> list[dict[str, Any]]:
        """The runs, newest first, as ``rcmcal history --json`` shows them (filters: the
        robot's name or serial, the instrument id, runs at or after ``since_utc``, kinds)."""
        from sqlalchemy import or_, select

        from rcmcal.history.schema import devices, results, runs

        query = select(runs).order_by(runs.c.utc.desc(), runs.c.id.desc())
        if robot is not None:
            query = query.where(or_(runs.c.robot == robot, runs.c.robot_serial == robot))
        if instrument is not None:
            query = query.where(runs.c.instrument_id == instrument)
        if since_utc is not None:
            query = query.where(runs.c.utc >= since_utc)
        if kinds:
            query = query.where(runs.c.kind.in_(list(kinds)))
        with self.engine.connect() as connection:
            found = [dict(row._mapping) for row in connection.execute(query)]
            ids = [row["id"] for row in found]
            by_run: dict[int, list[dict]] = {i: [] for i in ids}
            devs: dict[int, list[dict]] = {i: [] for i in ids}
            if ids:
                for row in connection.execute(select(results).where(results.c.run_id.in_(ids))):
                    by_run[row.run_id].append(dict(row._mapping))
                for row in connection.execute(select(devices).where(devices.c.run_id.in_(ids))):
                    devs[row.run_id].append(dict(row._mapping))
        return [_run_document(row, by_run[row["id"]], devs[row["id"]]) for row in found]


def open_store(location: StoreLocation, write: bool = True) -> Store:
    """The store at ``location``, its schema current (migrated when new or older)."""
    store = Store(location, write)
    try:
        store.ensure_schema()
    except BaseException:
        store.close()
        raise
    return store


def exists(location: StoreLocation) -> bool:
    """False only for a SQLite file not created yet (a server's store is assumed to exist)."""
    if not location.is_sqlite:
        return True
    return Path(location.url.removeprefix("sqlite:///")).is_file()


def _engine(location: StoreLocation, write: bool) -> Engine:
    from sqlalchemy import create_engine, event
    from sqlalchemy.pool import NullPool

    if not location.is_sqlite:
        return create_engine(
            location.url, poolclass=NullPool, connect_args={"connect_timeout": CONNECT_TIMEOUT_S}
        )
    path = Path(location.url.removeprefix("sqlite:///"))
    if write:
        path.parent.mkdir(parents=True, exist_ok=True)
    engine = create_engine(
        location.url, poolclass=NullPool, connect_args={"timeout": SQLITE_TIMEOUT_S}
    )

    # pysqlite's own transaction handling defers BEGIN and commits before DDL: take it over
    @event.listens_for(engine, "connect")
    def _connect(dbapi_connection: Any, record: Any) -> None:
        dbapi_connection.isolation_level = None
        dbapi_connection.execute("PRAGMA foreign_keys = ON")

    @event.listens_for(engine, "begin")
    def _begin(connection: Any) -> None:
        connection.exec_driver_sql("BEGIN IMMEDIATE" if write else "BEGIN")

    return engine


def _finite(row: Mapping[str, Any]) -> dict[str, Any]:
    """``row`` with non-finite floats (also inside JSON values) as None: JSON has no NaN."""
    return {key: _clean(value) for key, value in row.items()}


def _clean(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, Mapping):
        return {str(k): _clean(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_clean(v) for v in value]
    return value


def _run_document(
    row: Mapping[str, Any], result_rows: list[dict], device_rows: list[dict]
) -> dict[str, Any]:
    """One run as ``history --json`` shows it (keys in docs/history.md)."""
    results: dict[str, Any] = {}
    for r in sorted(result_rows, key=lambda r: r["id"]):
        results[r["plane"] or "result"] = _result_document(r)
    return {
        "id": row["id"],
        "utc": row["utc"],
        "command": row["command"],
        "kind": row["kind"],
        "robot": row["robot"],
        "robot_serial": row["robot_serial"],
        "instrument_id": row["instrument_id"],
        "mode": row["mode"],
        "verdict": row["verdict"],
        "exit_code": row["exit_code"],
        "results": results,
        "devices": [
            {k: d[k] for k in ("role", "driver", "label", "serial")}
            for d in sorted(device_rows, key=lambda d: d["id"])
        ],
        "provenance": row["provenance"],
    }


def _result_document(row: Mapping[str, Any]) -> dict[str, Any]:
    doc: dict[str, Any] = dict(row["quantities"] or {})
    if row["position_error_mm"] is not None or row["deviation_deg"] is not None:
        doc.update(
            position_error_mm=row["position_error_mm"],
            deviation_deg=row["deviation_deg"],
            uncertainty={
                "position_mm": row["position_uncertainty_mm"],
                "deviation_deg": row["deviation_uncertainty_deg"],
                "kind": row["uncertainty_kind"],
            },
            tolerance={"position_mm": row["tolerance_mm"], "deviation_deg": row["tolerance_deg"]},
        )
    return doc
