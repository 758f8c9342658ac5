"""The ``example-tcp`` robot driver: a client of a robot controller speaking JSON lines over TCP.

The protocol (version 1). Every message is one JSON object on one line (UTF-8, ``\\n``); the
client sends a request and reads exactly one reply. Angles in rad, lengths in m, times in s.

- ``{"cmd": "hello"}`` -> ``{"ok": true, "protocol": 1, "controller": "...", "joint_names":
  [...]}``: who the controller is and which joints it drives.
- ``{"cmd": "trajectory", "joint_names": [...], "points": [{"t": 0.0, "q": [...]}, ...]}`` ->
  ``{"ok": true, "reached": [[...], ...]}`` once the motion is done: the joint states measured
  at each point, in the order of ``joint_names``.
- ``{"cmd": "stop"}`` -> ``{"ok": true}``: stop now (sent on its own connection, so it reaches
  the controller while another connection waits for a motion).
- Any refusal: ``{"ok": false, "error": "..."}``.

The driver connects on the first motion, checks the controller's joints against the
trajectory's before anything moves, and turns a refused connection, a timeout, a malformed or
refused reply into one line, an :class:`~rcmcal.plugin.RcmcalError` naming ``host:port``.
It is a :class:`~rcmcal.plugin.RobotDriver`: ``execute``, ``stop`` and ``close``.
"""

from __future__ import annotations

import json
import socket
from collections.abc import Sequence
from typing import Any

import numpy as np

from rcmcal.plugin import RcmcalError, RobotSetup, check_trajectory

PROTOCOL_VERSION = 1

#: Longest reply line accepted, bytes (a trajectory of a few thousand points fits easily).
MAX_LINE_BYTES = 64 * 1024 * 1024


class TcpRobot:
    """A robot behind a controller at ``host:port`` (see the module docstring)."""

    def __init__(
        self,
        setup: RobotSetup | None = None,  # None: no model checks
        host: str = "127.0.0.1",
        port: int = 5555,
        timeout_s: float = 5.0,
        speed_scale: float = 1.0,
    ) -> None:
        if not 0.0 < speed_scale <= 1.0:
            raise RcmcalError(f"example-tcp: speed_scale {speed_scale!r} is not in (0, 1]")
        self.setup = setup
        self.host, self.port = host, int(port)
        self.timeout_s = float(timeout_s)
        self.speed_scale = float(speed_scale)
        self.controller_joints: tuple[str, ...] | None = None  #: from the hello reply
        self.controller_name = ""
        self.reached: np.ndarray | None = None  #: the states of the last motion
        self._sock: socket.socket | None = None
        self._reader = None

    @property
    def address(self) -> str:
        return f"{self.host}:{self.port}"

    # -- connection ---------------------------------------------------------------------

    def _fail(self, what: str) -> RcmcalError:
        return RcmcalError(f"robot controller at {self.address}: {what}")

    def _open(self) -> tuple[socket.socket, Any]:
        try:
            sock = socket.create_connection((self.host, self.port), timeout=self.timeout_s)
        except ConnectionRefusedError:
            raise self._fail("connection refused (is the controller running?)") from None
        except TimeoutError:
            raise self._fail(f"no connection within {self.timeout_s:g} s") from None
        except OSError as exc:
            raise self._fail(f"cannot connect ({exc.strerror or exc})") from None
        return sock, sock.makefile("rb")

    def connect(self) -> None:
        """Connect and shake hands (``hello``); done by the first :meth:`execute`."""
        if self._sock is not None:
            return
        self._sock, self._reader = self._open()
        try:
            reply = self._request({"cmd": "hello"}, self.timeout_s)
            joints = reply.get("joint_names")
            if not isinstance(joints, list) or not all(isinstance(j, str) for j in joints):
                raise self._fail(f"hello reply has no list of joint_names: {reply!r:.200}")
            if reply.get("protocol", PROTOCOL_VERSION) != PROTOCOL_VERSION:
                raise self._fail(
                    f"speaks protocol {reply.get('protocol')!r}, this driver {PROTOCOL_VERSION}"
                )
        except BaseException:
            self.close()
            raise
        self.controller_joints = tuple(joints)
        self.controller_name = str(reply.get("controller", ""))

    def close(self) -> None:
        if self._sock is not None:
            self._reader.close()
            self._sock.close()
        self._sock = self._reader = None

    def __enter__(self) -> TcpRobot:
        self.connect()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _request(self, message: dict, timeout_s: float) -> dict:
        """Send one request and read its reply (``ok`` true), on the open connection."""
        try:
            self._sock.settimeout(timeout_s)
            self._sock.sendall(json.dumps(message).encode() + b"\n")
            line = self._reader.readline(MAX_LINE_BYTES)
        except TimeoutError:
            self.close()  # a late reply would answer the wrong request
            raise self._fail(f"no reply to {message['cmd']!r} within {timeout_s:g} s") from None
        except OSError as exc:
            self.close()
            raise self._fail(f"connection lost ({exc.strerror or exc})") from None
        if not line:
            self.close()
            raise self._fail(f"closed the connection instead of answering {message['cmd']!r}")
        try:
            reply = json.loads(line)
        except ValueError:
            self.close()
            raise self._fail(f"sent a line that is not JSON: {line[:200]!r}") from None
        if not isinstance(reply, dict):
            self.close()
            raise self._fail(f"sent {reply!r:.200} instead of a JSON object")
        if reply.get("ok") is not True:
            error = str(reply.get("error") or "no reason given").replace("\n", " ")
            raise self._fail(f"refused {message['cmd']!r}: {error}")
        return reply

    # -- motion -------------------------------------------------------------------------

    def check_joints(self, joint_names: Sequence[str]) -> None:
        """Refuse a trajectory whose joints are not exactly the controller's (any order)."""
        if self.controller_joints is None:
            self.connect()
        mine, theirs = list(joint_names), list(self.controller_joints)
        if len(set(mine)) != len(mine) or set(mine) != set(theirs):
            missing = [j for j in theirs if j not in mine]
            unknown = [j for j in mine if j not in theirs]
            raise self._fail(
                f"drives joints {theirs}, the trajectory has {mine} "
                f"(unknown to the controller: {unknown}; not commanded: {missing})"
            )

    def execute(
        self, joint_names: Sequence[str], times_s: Sequence[float], q: np.ndarray
    ) -> np.ndarray:
        """Move along ``q[k]`` (rad or m per joint) at ``times_s[k]``; the states reached."""
        q = np.asarray(q, dtype=float)
        times = np.asarray(times_s, dtype=float) / self.speed_scale
        if q.ndim != 2 or q.shape != (len(times), len(joint_names)):
            raise RcmcalError(
                f"example-tcp: q has shape {q.shape}, expected ({len(times)}, {len(joint_names)})"
            )
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(times))):
            raise RcmcalError("example-tcp: the trajectory holds a value that is not finite")
        if len(times) > 1 and np.any(np.diff(times) <= 0):
            raise RcmcalError("example-tcp: trajectory times must increase")
        self.check_joints(joint_names)  # before anything moves
        if self.setup is not None:
            check_trajectory(self.setup.model, joint_names, q)  # limits and jumps, again
        points = [{"t": float(t), "q": row.tolist()} for t, row in zip(times, q)]
        message = {"cmd": "trajectory", "joint_names": list(joint_names), "points": points}
        duration = float(times[-1] - times[0]) if len(times) else 0.0
        reply = self._request(message, duration + self.timeout_s)
        self.reached = self._reached(reply, q.shape)
        return self.reached

    def _reached(self, reply: dict, shape: tuple[int, int]) -> np.ndarray:
        try:
            reached = np.asarray(reply.get("reached"), dtype=float)
        except (TypeError, ValueError):
            reached = np.empty(0)
        if reached.shape != shape or not np.all(np.isfinite(reached)):
            raise self._fail(
                f"reported reached states of shape {reached.shape}, expected {shape} finite values"
            )
        return reached

    def stop(self) -> None:
        """Stop the robot now: ``stop`` on a connection of its own, so it is heard while a motion
        request waits on the main one (e.g. after Ctrl-C)."""
        sock, reader = self._open()
        try:
            sock.settimeout(self.timeout_s)
            sock.sendall(b'{"cmd": "stop"}\n')
            line = reader.readline(MAX_LINE_BYTES)
        except OSError as exc:
            raise self._fail(f"stop not acknowledged ({exc.strerror or exc})") from None
        finally:
            reader.close()
            sock.close()
        try:
            reply = json.loads(line) if line else {}
        except ValueError:
            reply = {}
        if not isinstance(reply, dict) or reply.get("ok") is not True:
            raise self._fail(f"stop not acknowledged: {line[:200]!r}")
