"""Where the history is kept, and how its name is shown.

The store is ``--history PATH|URL``, else the ``RCMCAL_HISTORY`` environment variable, else
SQLite at the per-user path :func:`default_path`: ``$XDG_DATA_HOME/rcmcal/history.sqlite``,
``~/.local/share/rcmcal/history.sqlite`` when ``XDG_DATA_HOME`` is unset or not absolute (the
XDG base directory rule). A value holding ``://`` is a SQLAlchemy URL (``postgresql://user@host/
db``, ``sqlite:////abs/path.sqlite``); anything else is a file path for SQLite.

A password in a URL is never shown nor recorded: :attr:`StoreLocation.shown` masks it, and
:func:`mask_secrets` masks it in any text (a command line, an error message). Parsing a URL uses
only the standard library, so resolving a store costs nothing until a run is written.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import unquote, urlsplit

from rcmcal.errors import RcmcalError

#: The environment variable naming the store (a path or a URL).
ENVIRONMENT = "RCMCAL_HISTORY"
#: The file name of the default SQLite store under the per-user data folder.
DEFAULT_FILE = "history.sqlite"
#: URL schemes accepted, and the SQLAlchemy driver each one is opened with.
DRIVERS = {
    "sqlite": "sqlite",
    "postgresql": "postgresql+psycopg",
    "postgres": "postgresql+psycopg",
    "postgresql+psycopg": "postgresql+psycopg",
}
#: ``scheme://user:PASSWORD@host`` anywhere in a text.
_URL_PASSWORD = re.compile(r"([A-Za-z][A-Za-z0-9+.-]*://[^:/@\s]*:)([^@\s]*)(@)")
MASK = "***"


class HistoryError(RcmcalError):
    """A store that cannot be named (a malformed ``--history`` or ``RCMCAL_HISTORY``)."""


@dataclass(frozen=True)
class StoreLocation:
    """A store: ``url`` to open (the password included), ``shown`` to print (masked)."""

    url: str
    shown: str
    password: str | None = None

    @property
    def is_sqlite(self) -> bool:
        return self.url.startswith("sqlite")

    def mask(self, text: str) -> str:
        """``text`` with this store's password (and any URL's) masked."""
        if self.password:
            text = text.replace(self.password, MASK)
        return mask_secrets(text)


def default_path() -> Path:
    """The per-user SQLite file (the XDG base directory rule; see the module docstring)."""
    base = os.environ.get("XDG_DATA_HOME", "")
    root = Path(base) if base and os.path.isabs(base) else Path.home() / ".local" / "share"
    return root / "rcmcal" / DEFAULT_FILE


def mask_secrets(text: str) -> str:
    """``text`` with the password of every ``scheme://user:password@host`` in it masked."""
    return _URL_PASSWORD.sub(lambda m: m.group(1) + MASK + m.group(3), text)


def resolve_location(
    given: str | None, no_history: bool = False, flag: str = "--history"
) -> StoreLocation | None:
    """The store of a run: ``given`` (the flag), else ``$RCMCAL_HISTORY``, else the default
    SQLite file; None with ``no_history``.

    Raises:
        HistoryError: the flag or the variable is empty or an unknown or malformed URL.
    """
    if no_history:
        return None
    source = flag
    if given is None:
        given, source = os.environ.get(ENVIRONMENT), ENVIRONMENT
    if given is None:
        return _sqlite(default_path())
    if not given.strip():
        raise HistoryError(f"{source} is empty: give a file path or a database URL")
    if "://" not in given:
        return _sqlite(Path(given).expanduser())
    return _url(given, source)


def _sqlite(path: Path) -> StoreLocation:
    path = Path(os.path.abspath(path))
    return StoreLocation(f"sqlite:///{path}", str(path))


def _url(text: str, source: str) -> StoreLocation:
    parts = urlsplit(text)
    scheme = parts.scheme.lower()
    if scheme not in DRIVERS:
        known = ", ".join(sorted({s.split("+")[0] for s in DRIVERS}))
        raise HistoryError(
            f"{source}: {mask_secrets(text)!r} is not a database URL rcmcal opens "
            f"(schemes: {known}; or give a file path for SQLite)"
        )
    if scheme == "sqlite":
        path = parts.path[1:] if parts.path.startswith("//") else parts.path
        if not path or path == "/":
            raise HistoryError(f"{source}: {text!r} names no file (sqlite:////abs/path.sqlite)")
        return _sqlite(Path(unquote(path)))
    if not parts.hostname and "host=" not in parts.query:
        raise HistoryError(
            f"{source}: {mask_secrets(text)!r} names no server "
            "(postgresql://USER@HOST[:PORT]/DATABASE, or ?host=/socket/folder)"
        )
    if not parts.path.strip("/"):
        raise HistoryError(f"{source}: {mask_secrets(text)!r} names no database (…/DATABASE)")
    url = DRIVERS[scheme] + text[len(parts.scheme) :]
    password = unquote(parts.password) if parts.password else None
    return StoreLocation(url, mask_secrets(text), password)
