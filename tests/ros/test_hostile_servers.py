"""The ``ros`` drivers against servers that are not rosbridges (issue 36): one line naming the
URL, exit code 2, within seconds, no traceback and nothing left behind; a URL and a timeout
checked before any connection. ``rcmcal record`` against each server: tests/cli/test_fuzz_edge3.py."""

from __future__ import annotations

import time

import pytest

from rcmcal.ros.bridge import MAX_TIMEOUT_S, BridgeError
from tests.ros.hostile_servers import HostileServer

pytest.importorskip("roslibpy")

#: What each server makes the driver say (after the URL).
REASONS = {
    "closed": "closed the connection before the WebSocket opened",
    "garbage_handshake": "its handshake broke the WebSocket protocol",
    "binary": "sent a binary frame",
    "malformed_json": "not rosbridge's JSON",
    "silent": "no rosbridge answers at",
}


def _one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err[-2000:]
    assert "Traceback" not in err
    return lines[0]


@pytest.mark.parametrize("kind", ["binary", "malformed_json", "garbage_handshake"])
def test_the_robot_driver_against_a_hostile_server_is_one_line(eye5dof, kind):
    from rcmcal.ros.robot import RosRobot

    with HostileServer(kind) as server:
        robot = RosRobot(eye5dof, url=server.url, timeout_s=2.0)
        started = time.monotonic()
        with pytest.raises(BridgeError, match=REASONS[kind]) as caught:
            robot.connect()
        robot.close()
    assert time.monotonic() - started < 3 and server.url in str(caught.value)


@pytest.mark.parametrize(
    "url",
    ["ws://[::1", "ws://", "ws://host:99999", "ws://host:port", "http://host:9090", "ws://a b:1"],
)
def test_a_malformed_url_is_refused_before_connecting(eye5dof, url):
    from rcmcal.ros.robot import RosRobot

    with pytest.raises(BridgeError, match="is not ws://HOST:PORT"):
        RosRobot(eye5dof, url=url)


@pytest.mark.parametrize("value", ["1e9", "601", "nan", "inf"])
def test_a_timeout_beyond_the_bound_is_refused(cli, tmp_path, value):
    result = cli(
        "record",
        "--camera-driver",
        "ros",
        "--camera-option",
        "url=ws://127.0.0.1:9",
        "--camera-option",
        "topic=/cam/image_raw",
        "--camera-option",
        f"timeout_s={value}",
        "--frames",
        "1",
        "-o",
        tmp_path / "out",
    )
    line = _one_line(result.err)
    assert result.code == 2 and "timeout_s" in line, line
    assert f"{MAX_TIMEOUT_S:g}" in line or "finite" in line or "number" in line, line


def test_the_bridge_refuses_a_timeout_beyond_the_bound_itself():
    from rcmcal.ros.bridge import Bridge

    with pytest.raises(BridgeError, match=f"at most {MAX_TIMEOUT_S:g} s"):
        Bridge("ws://127.0.0.1:9", "robot driver 'ros'", 1e9)
