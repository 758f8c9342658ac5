"""A fake robot controller speaking the ``example-tcp`` protocol, for tests and for trying the
driver without a robot.

It answers ``hello`` with its joint names, "executes" a trajectory by answering with the
commanded states (optionally trailing by ``lag_samples`` points, and optionally taking the
motion's time, ``realtime``), and acknowledges ``stop`` (which cuts a running motion short:
that request is answered ``{"ok": false, "error": "stopped"}``). ``refuse`` makes it refuse
every trajectory with that message; ``hang`` makes it never answer one.

Run it (the joints of a registered rcmcal robot, or given by hand)::

    python -m rcmcal_example_tcp_robot.fake_server --robot eye5dof --port 5555
    python -m rcmcal_example_tcp_robot.fake_server --joints j1,j2,j3 --port 5555

In Python (port 0: the system picks a free one)::

    with FakeController(["j1", "j2"]) as server:
        robot = TcpRobot(host=server.host, port=server.port)
"""

from __future__ import annotations

import argparse
import json
import socketserver
import threading
from collections.abc import Sequence
from typing import Any


class _Handler(socketserver.StreamRequestHandler):
    server: _Server

    def handle(self) -> None:
        for line in self.rfile:
            try:
                request = json.loads(line)
                reply = self.server.controller.answer(request)
            except ValueError:
                reply = {"ok": False, "error": "not a JSON line"}
            if reply is None:  # hang: never answer
                self.server.controller.closing.wait(self.server.controller.hang_s)
                return
            self.wfile.write(json.dumps(reply).encode() + b"\n")
            self.wfile.flush()


class _Server(socketserver.ThreadingTCPServer):
    daemon_threads = True
    allow_reuse_address = True
    controller: FakeController


class FakeController:
    """A fake controller on ``host:port`` (see the module docstring); a context manager."""

    def __init__(
        self,
        joint_names: Sequence[str],
        host: str = "127.0.0.1",
        port: int = 0,
        lag_samples: int = 0,
        realtime: bool = False,
        refuse: str | None = None,
        hang: bool = False,
        name: str = "rcmcal example fake controller",
    ) -> None:
        self.joint_names = list(joint_names)
        self.lag_samples, self.realtime = int(lag_samples), realtime
        self.refuse, self.hang, self.name = refuse, hang, name
        self.hang_s = 60.0
        self.requests: list[dict] = []  #: every request received, in order
        self.stopped = threading.Event()
        self.closing = threading.Event()  #: set by close(): hung handlers return
        self._server = _Server((host, port), _Handler)
        self._server.controller = self
        self.host, self.port = self._server.server_address[:2]
        self._thread: threading.Thread | None = None

    # -- the protocol ---------------------------------------------------------------------

    def answer(self, request: Any) -> dict | None:
        if not isinstance(request, dict):
            return {"ok": False, "error": "a request is a JSON object"}
        self.requests.append(request)
        command = request.get("cmd")
        if command == "hello":
            return {
                "ok": True,
                "protocol": 1,
                "controller": self.name,
                "joint_names": self.joint_names,
            }
        if command == "stop":
            self.stopped.set()
            return {"ok": True}
        if command == "trajectory":
            return self._trajectory(request)
        return {"ok": False, "error": f"unknown command {command!r}"}

    def _trajectory(self, request: dict) -> dict | None:
        if self.refuse is not None:
            return {"ok": False, "error": self.refuse}
        if self.hang:
            return None
        names, points = request.get("joint_names"), request.get("points")
        if not isinstance(names, list) or sorted(names) != sorted(self.joint_names):
            return {"ok": False, "error": f"joints {names!r} are not {self.joint_names!r}"}
        if not isinstance(points, list) or not points:
            return {"ok": False, "error": "no points"}
        try:
            times = [float(p["t"]) for p in points]
            q = [[float(v) for v in p["q"]] for p in points]
        except (KeyError, TypeError, ValueError):
            return {"ok": False, "error": "a point is not {'t': s, 'q': [...]}"}
        if any(len(row) != len(names) for row in q):
            return {"ok": False, "error": "a point has the wrong number of joint values"}
        self.stopped.clear()
        if self.realtime and self.stopped.wait(times[-1] - times[0]):
            return {"ok": False, "error": "stopped"}
        reached = [q[max(k - self.lag_samples, 0)] for k in range(len(q))]
        return {"ok": True, "reached": reached}

    # -- the server -----------------------------------------------------------------------

    def start(self) -> FakeController:
        self._thread = threading.Thread(target=self._server.serve_forever, daemon=True)
        self._thread.start()
        return self

    def close(self) -> None:
        self.closing.set()
        if self._thread is not None:
            self._server.shutdown()
            self._thread.join()
            self._thread = None
        self._server.server_close()

    def __enter__(self) -> FakeController:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.close()


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m rcmcal_example_tcp_robot.fake_server",
        description="a fake robot controller speaking the example-tcp protocol",
    )
    joints = parser.add_mutually_exclusive_group(required=True)
    joints.add_argument("--robot", help="take the joints of this rcmcal robot (e.g. eye5dof)")
    joints.add_argument("--joints", help="comma-separated joint names")
    parser.add_argument("--host", default="127.0.0.1")
    parser.add_argument("--port", type=int, default=5555)
    parser.add_argument("--lag-samples", type=int, default=0, help="reached trails by N points")
    parser.add_argument("--realtime", action="store_true", help="take the motion's duration")
    parser.add_argument("--refuse", metavar="MESSAGE", help="refuse every trajectory")
    args = parser.parse_args(argv)
    if args.robot:
        from rcmcal.testing import robot_setup

        names = list(robot_setup(args.robot).model.joint_names)
    else:
        names = [n.strip() for n in args.joints.split(",") if n.strip()]
    server = FakeController(
        names, args.host, args.port, args.lag_samples, args.realtime, args.refuse
    )
    print(f"fake controller on {server.host}:{server.port}, joints {', '.join(names)}", flush=True)
    try:
        server._server.serve_forever()
    except KeyboardInterrupt:
        pass
    finally:
        server._server.server_close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
