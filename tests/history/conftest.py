"""The history tests' PostgreSQL server (:mod:`tests.history.postgres_server`): skipped where
there is none, but a failure in CI (``RCMCAL_CI=1``), where ``.ci/run`` starts one."""

from __future__ import annotations

import itertools
import os

import pytest

from tests.history import postgres_server

_names = itertools.count()


def _unavailable(reason: str) -> None:
    if os.environ.get("RCMCAL_CI"):
        pytest.fail(f"{reason}: in CI the PostgreSQL tests must run (.ci/run starts a server)")
    pytest.skip(reason)


@pytest.fixture(scope="session")
def postgres_server_url():
    try:
        import psycopg  # noqa: F401
    except ImportError:
        _unavailable("psycopg is not installed (the postgres extra)")
    given = os.environ.get(postgres_server.VARIABLE)
    if given:
        yield given
        return
    if postgres_server.binaries() is None:
        _unavailable(f"no PostgreSQL server binaries and no {postgres_server.VARIABLE}")
    with postgres_server.cluster() as url:
        yield url


@pytest.fixture()
def postgres_url(postgres_server_url):
    """The URL of a new, empty database of its own for one test."""
    name = f"rcmcal_test_{os.getpid()}_{next(_names)}"
    return postgres_server.create_database(postgres_server_url, name)
