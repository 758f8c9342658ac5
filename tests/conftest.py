"""Shared fixtures: the shipped robots, resolved once per test session, and the CLI runner."""

from __future__ import annotations

from dataclasses import dataclass

import pytest

from rcmcal.cli.main import main
from rcmcal.plugin.manager import default_registry
from rcmcal.robot.resolve import resolve_robot


@pytest.fixture(autouse=True, scope="session")
def _session_history_in_tmp(tmp_path_factory):
    """The same for what runs before a test's own fixture (module and session fixtures)."""
    folder = tmp_path_factory.mktemp("session-history")
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("RCMCAL_HISTORY", str(folder / "history.sqlite"))
        patch.setenv("XDG_DATA_HOME", str(folder / "xdg"))
        yield


@pytest.fixture(autouse=True)
def _history_in_tmp(tmp_path_factory, monkeypatch):
    """Every test records into its own SQLite history, never the user's (subprocesses
    inherit the variable); a test that wants another store sets ``RCMCAL_HISTORY`` itself."""
    folder = tmp_path_factory.mktemp("history")
    monkeypatch.setenv("RCMCAL_HISTORY", str(folder / "history.sqlite"))
    monkeypatch.setenv("XDG_DATA_HOME", str(folder / "xdg"))


@pytest.fixture(scope="session")
def eye5dof():
    return resolve_robot("eye5dof", default_registry().robots)


@pytest.fixture(scope="session")
def vs060():
    return resolve_robot("vs060", default_registry().robots)


@pytest.fixture(scope="module")
def fast_config():
    """A fast-model study of eye5dof at the default tolerances (:class:`StudyConfig`)."""
    from rcmcal.study.fast_model import load_fast_model
    from rcmcal.study.runner import StudyConfig, build_protocol
    from rcmcal.study.tolerances import default_tolerances, to_document

    protocol, setup = build_protocol("eye5dof", None, 0.5, 1.0, default_registry().robots)
    return StudyConfig(
        "eye5dof",
        setup.spec.urdf,
        protocol,
        to_document(default_tolerances(setup)),
        "fast",
        load_fast_model().to_document(),
    )


@dataclass(frozen=True)
class CliResult:
    """What one in-process ``rcmcal`` call returned and printed."""

    code: int
    out: str
    err: str

    @property
    def err_lines(self) -> list[str]:
        return [line for line in self.err.splitlines() if line.strip()]


@pytest.fixture()
def cli(capsys):
    """Run ``rcmcal ARGV...`` in this process: ``cli("robots", "--json").code``."""

    def run(*argv: str) -> CliResult:
        capsys.readouterr()
        try:
            code = main([str(a) for a in argv])
        except SystemExit as exc:  # argparse usage errors and --help
            code = exc.code if isinstance(exc.code, int) else 2
        out, err = capsys.readouterr()
        return CliResult(code, out, err)

    return run
