"""The WebSocket layers under ``roslibpy`` kept quiet and strict (used by :mod:`rcmcal.ros.bridge`).

- Their loggers (``roslibpy``, ``autobahn``, ``txaio``, ``asyncio``) get a handler that drops
  every record and no longer propagate: what they would print from the connection's thread,
  tracebacks included (1,493 lines for a server flooding malformed JSON), never reaches
  stderr. What matters reaches the driver instead, as one reason per connection:
- roslibpy's asyncio protocol is replaced by :class:`GuardedProtocol`, which notes the first
  thing a server does that no rosbridge does (a handshake that breaks the WebSocket protocol, a
  connection closed before it opened, a binary frame, text that is not a JSON object with an
  ``op``), drops that connection and stops roslibpy reconnecting. :func:`failure_of` reads the
  reason from the connection's factory; the driver's one line names it with the URL.
"""

from __future__ import annotations

import logging
import threading
from typing import Any

#: The loggers of the layers under roslibpy (what they log is dropped).
QUIET_LOGGERS = ("roslibpy", "autobahn", "txaio", "asyncio")
_ATTRIBUTE = "_rcmcal_failure"
_LOCK = threading.Lock()
_installed = False


def failure_of(factory: Any) -> str | None:
    """What the server behind ``factory`` did wrong (None: nothing, or no factory)."""
    return getattr(factory, _ATTRIBUTE, None)


def note_failure(factory: Any, reason: str) -> None:
    """Keep the first failure of a connection and stop roslibpy reconnecting to it."""
    if factory is None:
        return
    with _LOCK:
        if getattr(factory, _ATTRIBUTE, None) is None:
            setattr(factory, _ATTRIBUTE, reason)
    if hasattr(factory, "_stop"):
        factory._stop = True


def install() -> None:
    """Quiet the loggers and guard roslibpy's asyncio protocol (once per process)."""
    global _installed
    with _LOCK:
        if _installed:
            return
        for name in QUIET_LOGGERS:
            logger = logging.getLogger(name)
            logger.addHandler(logging.NullHandler())
            logger.propagate = False
        from roslibpy.comm import comm_asyncio

        comm_asyncio.AsyncioRosBridgeClientFactory.protocol = _guarded(
            comm_asyncio.AsyncioRosBridgeProtocol
        )
        _installed = True


def _short(exc: BaseException) -> str:
    text = " ".join(str(exc).split())[:120]
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def _guarded(base: type) -> type:
    class GuardedProtocol(base):  # type: ignore[misc, valid-type]
        """roslibpy's protocol, failing a connection on what no rosbridge sends."""

        _rcmcal_opened = False

        def _refuse(self, reason: str) -> None:
            note_failure(self.factory, reason)
            try:
                self.dropConnection(abort=True)
            except Exception:  # noqa: BLE001 - a connection going anyway
                pass

        def _dataReceived(self, data: bytes) -> None:  # noqa: N802 - autobahn's name
            try:
                super()._dataReceived(data)
            except Exception as exc:
                if not self._rcmcal_opened:
                    note_failure(
                        self.factory, f"its handshake broke the WebSocket protocol ({_short(exc)})"
                    )
                raise  # autobahn drops the connection (and logs, quietly)

        def onOpen(self) -> None:  # noqa: N802
            self._rcmcal_opened = True
            super().onOpen()

        def onMessage(self, payload: bytes, isBinary: bool) -> None:  # noqa: N802, N803
            if isBinary:
                self._refuse(f"it sent a binary frame ({len(payload)} bytes), not rosbridge's JSON")
                return
            try:
                self.on_message(payload)
            except (ValueError, KeyError, TypeError, AttributeError) as exc:
                self._refuse(f"it sent a message that is not rosbridge's JSON ({_short(exc)})")
            except Exception:  # noqa: BLE001, S110 - a handler's own failure: roslibpy skips it
                pass

        def onClose(self, wasClean: bool, code: Any, reason: Any) -> None:  # noqa: N802, N803
            if not self._rcmcal_opened:
                why = f" ({reason})" if reason else ""
                note_failure(
                    self.factory, f"it closed the connection before the WebSocket opened{why}"
                )
            super().onClose(wasClean, code, reason)

    return GuardedProtocol
