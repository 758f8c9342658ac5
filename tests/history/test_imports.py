"""The history costs nothing to commands that do not record: no SQLAlchemy at start-up."""

from __future__ import annotations

import pytest

from tests.architecture.test_imports import _imported_by


@pytest.mark.slow
def test_help_and_robots_import_neither_sqlalchemy_nor_alembic():
    for argv in (["--help"], ["robots"], ["history", "--help"], ["verify", "--help"]):
        loaded = _imported_by(*argv)
        assert "sqlalchemy" not in loaded and "alembic" not in loaded, argv
