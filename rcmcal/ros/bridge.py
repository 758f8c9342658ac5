"""One rosbridge connection (``roslibpy``, asyncio transport) and the waits around it.

A driver's thread waits on events in short slices (:data:`POLL_S`), so Ctrl-C and SIGTERM reach
it at once, and every wait also ends when the connection is lost: the driver then fails with
one line naming the URL and what it was waiting for. ``roslibpy`` reconnects forever by
itself; rcmcal turns that off once a connection is lost or never made (a run does not go on
against a bridge that came back in another state).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import Any

from rcmcal.errors import RcmcalError
from rcmcal.ros import require

#: Slice of every wait (s): how soon an interrupt or a lost connection is seen.
POLL_S = 0.05
LAUNCH_HINT = "ros2 launch rosbridge_server rosbridge_websocket_launch.xml"


class BridgeError(RcmcalError):
    """rosbridge unreachable or lost, or a topic or action that does not answer."""


class Bridge:
    """A rosbridge connection to ``url`` (``ws://HOST:PORT``); ``who`` names the driver in
    messages (``robot driver 'ros'``)."""

    def __init__(self, url: str, who: str, timeout_s: float = 5.0) -> None:
        if not url.startswith(("ws://", "wss://")):
            raise BridgeError(f"{who}: url {url!r} is not ws://HOST:PORT (rosbridge's WebSocket)")
        self.url, self.who, self.timeout_s = url, who, timeout_s
        self.lost = threading.Event()
        self.ros: Any = None

    def connect(self) -> Any:
        """The connected ``roslibpy.Ros`` (connecting on the first call)."""
        if self.ros is not None:
            if self.lost.is_set():
                raise self.lost_error("the connection")
            return self.ros
        roslibpy = require("roslibpy", f"{self.who}")
        from roslibpy.core import RosTimeoutError

        ros = roslibpy.Ros(host=self.url, transport="asyncio")
        try:
            ros.run(timeout=self.timeout_s)
        except RosTimeoutError:
            _no_reconnect(ros)
            raise BridgeError(
                f"{self.who}: no rosbridge answers at {self.url} within {self.timeout_s:g} s; "
                f"start it on the robot's computer ({LAUNCH_HINT})"
            ) from None
        ros.on("close", lambda *_: self._on_close())
        self.ros = ros
        return ros

    def _on_close(self) -> None:
        self.lost.set()
        _no_reconnect(self.ros)

    def lost_error(self, what: str) -> BridgeError:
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
