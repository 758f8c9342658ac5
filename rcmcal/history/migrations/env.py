"""Alembic's environment for the history: run on the connection the caller hands over.

:func:`rcmcal.history.migrate.upgrade` puts an open connection, inside its transaction, in
``config.attributes["connection"]``; no ``alembic.ini`` and no URL are read here.
"""

from alembic import context

connection = context.config.attributes["connection"]
context.configure(connection=connection, target_metadata=None, transactional_ddl=True)
with context.begin_transaction():
    context.run_migrations()
