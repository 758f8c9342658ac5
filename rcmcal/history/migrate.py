"""The history's schema, brought to :data:`~rcmcal.history.schema.HEAD` with Alembic.

The migration scripts ship inside the package (``migrations/``); they run on the caller's
connection, no ``alembic.ini`` needed. :func:`current_revision` is one ``SELECT`` (a normal run
pays only that); a new store is created at the newest schema and stamped
(:func:`create_or_upgrade`); :func:`upgrade` imports Alembic and runs only for an older store.
``tests/history`` checks that both paths give the same schema.
Two processes migrating one store at once are serialised: on PostgreSQL by an advisory lock
held for the migration's transaction, on SQLite by ``BEGIN IMMEDIATE``
(:mod:`rcmcal.history.store`); the second then finds the schema current and does nothing.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from sqlalchemy.engine import Connection, Engine

#: The key of the PostgreSQL advisory lock that serialises migrations ("rcmcal" in ASCII).
LOCK_KEY = 0x7263_6D63_616C


def scripts() -> Path:
    """The folder of the migration scripts (``env.py``, ``versions/``) inside the package."""
    return Path(str(resources.files("rcmcal.history") / "migrations"))


def current_revision(engine: Engine) -> str | None:
    """The store's schema revision; None when it has none yet (a new store)."""
    from sqlalchemy import text
    from sqlalchemy.exc import DBAPIError

    with engine.connect() as connection:
        try:
            return connection.execute(text("SELECT version_num FROM alembic_version")).scalar()
        except DBAPIError:  # no such table: a new store
            return None


def known_revisions() -> set[str]:
    """Every revision the shipped scripts know (a store beyond them is a newer rcmcal's)."""
    from alembic.script import ScriptDirectory

    return {s.revision for s in ScriptDirectory(str(scripts())).walk_revisions()}


def create_or_upgrade(engine: Engine) -> None:
    """A new store: the newest schema created at once and stamped with its revision (Alembic's
    "create, then stamp" for a new database; no migration runs, Alembic is not imported). A
    store with a schema: :func:`upgrade`. Both inside the lock of the module docstring, so of
    two processes on one new store the second finds the first's schema."""
    from sqlalchemy import inspect, text

    from rcmcal.history.schema import HEAD, metadata

    with engine.begin() as connection:
        _lock(connection)
        tables = set(inspect(connection).get_table_names())
        if not tables & {"alembic_version", *metadata.tables}:
            metadata.create_all(connection)
            connection.execute(
                text(
                    "CREATE TABLE alembic_version (version_num VARCHAR(32) NOT NULL, "
                    "CONSTRAINT alembic_version_pkc PRIMARY KEY (version_num))"
                )
            )
            connection.execute(text("INSERT INTO alembic_version VALUES (:v)"), {"v": HEAD})
            return
    upgrade(engine)


def upgrade(engine: Engine) -> None:
    """Migrate the store to the newest revision, in one transaction (see the docstring)."""
    from alembic import command
    from alembic.config import Config

    config = Config()
    config.set_main_option("script_location", str(scripts()))
    with engine.begin() as connection:
        _lock(connection)
        config.attributes["connection"] = connection
        command.upgrade(config, "head")


def _lock(connection: Connection) -> None:
    if connection.dialect.name == "postgresql":
        from sqlalchemy import text

        connection.execute(text("SELECT pg_advisory_xact_lock(:key)"), {"key": LOCK_KEY})
