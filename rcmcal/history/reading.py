"""Reading the history for ``rcmcal history``: the runs that match, newest first.

A store that does not exist yet has no runs (reading creates nothing); a store of an older
schema is migrated first; any failure to reach or read it is one :class:`HistoryError` line.
"""

from __future__ import annotations

from typing import Any

from rcmcal.history.location import HistoryError, StoreLocation


def read_runs(
    location: StoreLocation,
    robot: str | None = None,
    instrument: str | None = None,
    since_utc: str | None = None,
) -> list[dict[str, Any]]:
    """The runs of ``location`` that match the filters, newest first."""
    from sqlalchemy.exc import SQLAlchemyError

    from rcmcal.history import migrate
    from rcmcal.history.schema import HEAD
    from rcmcal.history.store import Store, exists, open_store

    if not exists(location):
        return []
    try:
        with Store(location, write=False) as store:
            revision = migrate.current_revision(store.engine)
            if revision is None:
                return []
            if revision == HEAD:
                return store.runs(robot, instrument, since_utc)
        with open_store(location) as store:  # older (migrated) or newer (refused)
            return store.runs(robot, instrument, since_utc)
    except SQLAlchemyError as exc:
        inner = getattr(exc, "orig", None) or exc
        line = next((t for t in str(inner).splitlines() if t.strip()), type(inner).__name__)
        raise HistoryError(
            f"cannot read the history {location.shown}: {location.mask(line.strip())}"
        ) from None
    except ModuleNotFoundError as exc:
        if exc.name and "psycopg" in exc.name:
            raise HistoryError(
                f"cannot read the history {location.shown}: PostgreSQL needs psycopg "
                "(pip install 'rcmcal[postgres]')"
            ) from None
        raise
