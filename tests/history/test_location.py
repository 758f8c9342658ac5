"""Which store a run goes to, and that its password is never shown."""

from __future__ import annotations

import pytest

from rcmcal.history.location import (
    ENVIRONMENT,
    HistoryError,
    default_path,
    mask_secrets,
    resolve_location,
)


def test_the_flag_wins_over_the_variable_which_wins_over_the_default(tmp_path, monkeypatch):
    monkeypatch.setenv(ENVIRONMENT, str(tmp_path / "env.sqlite"))
    assert resolve_location(str(tmp_path / "flag.sqlite")).shown == str(tmp_path / "flag.sqlite")
    assert resolve_location(None).shown == str(tmp_path / "env.sqlite")
    monkeypatch.delenv(ENVIRONMENT)
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "xdg"))
    assert resolve_location(None).url == f"sqlite:///{tmp_path}/xdg/rcmcal/history.sqlite"
    assert resolve_location(None, no_history=True) is None


def test_the_default_path_follows_the_xdg_rule(tmp_path, monkeypatch):
    monkeypatch.setenv("HOME", str(tmp_path))
    monkeypatch.delenv("XDG_DATA_HOME")
    assert default_path() == tmp_path / ".local/share/rcmcal/history.sqlite"
    monkeypatch.setenv("XDG_DATA_HOME", "relative/not/allowed")  # the spec: ignored
    assert default_path() == tmp_path / ".local/share/rcmcal/history.sqlite"


def test_a_relative_path_becomes_absolute(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    location = resolve_location("lab.sqlite")
    assert location.is_sqlite and location.url == f"sqlite:///{tmp_path / 'lab.sqlite'}"
    assert resolve_location(f"sqlite:///{tmp_path}/x.sqlite").shown == str(tmp_path / "x.sqlite")


def test_a_postgres_url_opens_with_psycopg_and_shows_no_password():
    location = resolve_location("postgresql://lab:s3cr%40t@db.example:5433/rcm")
    assert location.url == "postgresql+psycopg://lab:s3cr%40t@db.example:5433/rcm"
    assert "s3cr" not in location.shown and "***" in location.shown
    assert location.password == "s3cr@t"
    message = location.mask("FATAL: password s3cr@t was refused for postgresql://lab:s3cr%40t@h/x")
    assert "s3cr" not in message


@pytest.mark.parametrize(
    "given, words",
    [
        ("", "empty"),
        ("mysql://u@h/db", "not a database URL"),
        ("postgresql:///rcm", "names no server"),
        ("postgresql://u:pw@host", "names no database"),
        ("sqlite://", "names no file"),
    ],
)
def test_a_malformed_store_is_refused_in_one_line(given, words):
    with pytest.raises(HistoryError, match=words) as caught:
        resolve_location(given)
    assert "\n" not in str(caught.value) and ":pw@" not in str(caught.value)


def test_every_url_password_in_a_text_is_masked():
    text = "rcmcal calibrate x --history postgresql://me:hunter2@db/h and sqlite:///a:b@c"
    masked = mask_secrets(text)
    assert "hunter2" not in masked and "postgresql://me:***@db/h" in masked
