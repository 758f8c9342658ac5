"""One rosbridge connection (``roslibpy``, asyncio transport) and the waits around it.

A driver's thread waits on events in short slices (:data:`POLL_S`), so Ctrl-C and SIGTERM reach
it at once, and every wait also ends when the connection is lost: the driver then fails with
one line naming the URL and what it was waiting for. ``roslibpy`` reconnects forever by
itself; rcmcal turns that off once a connection is lost or never made (a run does not go on
against a bridge that came back in another state).

What the WebSocket layers (``roslibpy``, ``autobahn``, ``txaio``, ``asyncio``) would log, with
tracebacks, from their thread is kept off stderr (:mod:`rcmcal.ros.guard`): a server that is
not a rosbridge (a broken or closed handshake, binary frames, malformed JSON) ends the wait
at once, with one line naming the URL and what the server did. The URL is checked before any
connection, and ``timeout_s`` lies within (0, :data:`MAX_TIMEOUT_S`].
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from typing import Any
from urllib.parse import urlsplit

from rcmcal.errors import RcmcalError
from rcmcal.ros import require

#: Slice of every wait (s): how soon an interrupt or a lost connection is seen.
POLL_S = 0.05
#: Longest wait a driver accepts (s): 10 minutes; beyond it, a typo (``1e9``) that would hang.
MAX_TIMEOUT_S = 600.0
LAUNCH_HINT = "ros2 launch rosbridge_server rosbridge_websocket_launch.xml"


class BridgeError(RcmcalError):
    """rosbridge unreachable or lost, or a topic or action that does not answer."""


class Bridge:
    """A rosbridge connection to ``url`` (``ws://HOST:PORT``); ``who`` names the driver in
    messages (``robot driver 'ros'``)."""

    def __init__(self, url: str, who: str, timeout_s: float = 5.0) -> None:
        check_url(url, who)
        self.url, self.who, self.timeout_s = url, who, check_timeout(timeout_s, who)
        self.lost = threading.Event()
        self.ros: Any = None

    def connect(self) -> Any:
        """The connected ``roslibpy.Ros`` (connecting on the first call)."""
        if self.ros is not None:
            if self.lost.is_set():
                raise self.lost_error("the connection")
            return self.ros
        roslibpy = require("roslibpy", f"{self.who}")
        from rcmcal.ros import guard

        guard.install()
        try:
            ros = roslibpy.Ros(host=self.url, transport="asyncio")
        except Exception as exc:  # noqa: BLE001 - autobahn refusing the URL, in its words
            raise BridgeError(f"{self.who}: cannot connect to {self.url}: {exc}") from None
        ready = threading.Event()
        ros.factory.on_ready(lambda *_: ready.set())
        deadline = time.monotonic() + self.timeout_s
        while not ready.wait(POLL_S):
            failure = guard.failure_of(ros.factory)
            if failure is not None or time.monotonic() >= deadline:
                _no_reconnect(ros)
                _close_quietly(ros)
                if failure is not None:
                    raise BridgeError(f"{self.who}: {self.url} is not a rosbridge: {failure}")
                raise BridgeError(
                    f"{self.who}: no rosbridge answers at {self.url} within {self.timeout_s:g} s; "
                    f"start it on the robot's computer ({LAUNCH_HINT})"
                )
        ros.on("close", lambda *_: self._on_close())
        self.ros = ros
        if guard.failure_of(ros.factory) is not None:  # failed between ready and on("close")
            self._on_close()
        return ros

    def _on_close(self) -> None:
        self.lost.set()
        _no_reconnect(self.ros)

    def lost_error(self, what: str) -> BridgeError:
        from rcmcal.ros import guard

        failure = guard.failure_of(getattr(self.ros, "factory", None))
        if failure:
            return BridgeError(f"{self.who}: {self.url} is not a rosbridge: {failure} ({what})")
        return BridgeError(f"{self.who}: lost the rosbridge connection to {self.url} during {what}")

    def wait(self, event: threading.Event, timeout_s: float, what: str) -> bool:
        """Wait for ``event`` at most ``timeout_s``; False on timeout. A lost connection raises
        (naming ``what``, the topic or action waited on)."""
        deadline = time.monotonic() + timeout_s
        while not event.wait(POLL_S):
            if self.lost.is_set():
                raise self.lost_error(what)
            if time.monotonic() >= deadline:
                return False
        return True

    def close(self) -> None:
        ros, self.ros = self.ros, None
        if ros is None:
            return
        _no_reconnect(ros)
        _close_quietly(ros)


def check_url(url: str, who: str) -> str:
    """``url`` if it is ``ws://HOST[:PORT][/PATH]`` or ``wss://...``; else one line."""
    hint = "is not ws://HOST:PORT (rosbridge's WebSocket)"
    if not isinstance(url, str) or not url.startswith(("ws://", "wss://")):
        raise BridgeError(f"{who}: url {url!r} {hint}")
    try:
        parts = urlsplit(url)
        parts.port  # noqa: B018 - parsing the port is the check (ValueError when malformed)
    except ValueError as exc:
        raise BridgeError(f"{who}: url {url!r} {hint} ({exc})") from None
    if not parts.hostname or any(c.isspace() or ord(c) < 32 for c in url):
        raise BridgeError(f"{who}: url {url!r} {hint} (no host, or blanks in it)")
    return url


def check_timeout(timeout_s: float, who: str) -> float:
    """``timeout_s`` (s) within (0, :data:`MAX_TIMEOUT_S`]; else one line naming the bound."""
    try:
        value = float(timeout_s)
    except (TypeError, ValueError):
        raise BridgeError(f"{who}: timeout_s {timeout_s!r} is not a number of seconds") from None
    if not (math.isfinite(value) and 0 < value <= MAX_TIMEOUT_S):
        raise BridgeError(
            f"{who}: timeout_s {timeout_s!r} must lie above 0 and at most {MAX_TIMEOUT_S:g} s"
        )
    return value


def _close_quietly(ros: Any) -> None:
    try:
        if ros.is_connected:
            ros.close(timeout=1.0)
    except Exception:  # noqa: BLE001 - closing a connection that is going anyway
        pass


def _no_reconnect(ros: Any) -> None:
    """Stop roslibpy's asyncio transport from reconnecting (it retries forever otherwise)."""
    factory = getattr(ros, "factory", None)
    if factory is not None and hasattr(factory, "_stop"):
        factory._stop = True


def guarded(
    callback: Callable[..., None], failed: Callable[[BaseException], None]
) -> Callable[..., None]:
    """``callback`` for roslibpy's thread: an exception goes to ``failed``, not to roslibpy's
    log (where it would be lost)."""

    def run(*args: Any) -> None:
        try:
            callback(*args)
        except BaseException as exc:  # noqa: BLE001 - handed to the driver's own thread
            failed(exc)

    return run
