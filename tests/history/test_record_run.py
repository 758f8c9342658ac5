"""A store that fails never costs the run: one warning line, its password masked."""

from __future__ import annotations

from rcmcal.cli.commands.history_args import record_run
from rcmcal.history.location import resolve_location
from tests.history.helpers import rcm_record


def test_a_store_in_a_folder_that_cannot_exist_gives_one_warning(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    location = resolve_location(str(blocker / "h.sqlite"))
    assert record_run(location, rcm_record({"xz": 0.1})) is None
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(blocker / "h.sqlite") in err[0] and "warning" in err[0]


def test_an_unreachable_server_is_named_without_its_password(capsys):
    location = resolve_location("postgresql://lab:pa55word@127.0.0.1:9/rcm?connect_timeout=2")
    assert record_run(location, rcm_record({"xz": 0.1})) is None
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "pa55word" not in err[0]
    assert "postgresql://lab:***@127.0.0.1:9/rcm" in err[0]


def test_no_history_records_nothing(capsys):
    assert record_run(None, rcm_record({"xz": 0.1})) is None
    assert capsys.readouterr().err == ""


def test_a_good_store_returns_the_run(tmp_path):
    location = resolve_location(str(tmp_path / "h.sqlite"))
    done = record_run(location, rcm_record({"xz": 0.1}))
    assert done == {"store": str(tmp_path / "h.sqlite"), "run_id": 1}
