"""Shared fixtures: the shipped robots, resolved once per test session."""

from __future__ import annotations

import pytest

from rcmcal.setup import resolve_robot


@pytest.fixture(scope="session")
def eye5dof():
    return resolve_robot("eye5dof")


@pytest.fixture(scope="session")
def vs060():
    return resolve_robot("vs060")
