"""The example-tcp driver against the fake controller on localhost (an ephemeral port)."""

from __future__ import annotations

import importlib.metadata
import json
import socket
import subprocess
import sys
import threading
import time
from typing import TYPE_CHECKING, Any

import numpy as np
import pytest
import rcmcal_example_tcp_robot
from rcmcal_example_tcp_robot import TcpRobot
from rcmcal_example_tcp_robot.fake_server import FakeController

from rcmcal.plugin import DriverOptionError, RcmcalError, RobotDriverSpec, hookimpl
from rcmcal.testing import driver_options, registry_with, robot_setup, sim_rig

if TYPE_CHECKING:
    from rcmcal.plugin import RobotSetup


@pytest.fixture(scope="module")
def setup():
    return robot_setup("eye5dof")


@pytest.fixture(scope="module")
def maneuver(setup):
    controller = setup.controller()
    plane = setup.planes(controller)[0]
    return controller.maneuver(plane.name, plane.normal)


@pytest.fixture
def server(setup):
    with FakeController(setup.model.joint_names) as fake:
        yield fake


def robot_for(fake: FakeController, setup=None, **options) -> TcpRobot:
    return TcpRobot(setup=setup, host=fake.host, port=fake.port, **options)


def free_port() -> int:
    """A port nobody listens on (bound, then released)."""
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


# -- the plugin ----------------------------------------------------------------------------


def test_the_plugin_registers_one_robot_driver():
    registry = registry_with(rcmcal_example_tcp_robot)  # only this plugin: no entry points
    spec = registry.robot_driver("example-tcp")
    assert [info.hooks for info in registry.plugins] == [("rcmcal_robot_drivers",)]
    assert {o.name for o in spec.options} == {"host", "port", "timeout_s", "speed_scale"}
    assert spec.available


def test_options_are_typed_and_checked():
    spec = registry_with(rcmcal_example_tcp_robot).robot_driver("example-tcp")
    values = driver_options(spec, {"port": "6000", "host": "10.0.0.2"})
    assert values == {"host": "10.0.0.2", "port": 6000, "timeout_s": 5.0, "speed_scale": 1.0}
    with pytest.raises(DriverOptionError, match="'port': 'x' is not an integer"):
        driver_options(spec, {"port": "x"})
    with pytest.raises(DriverOptionError, match="did you mean 'host'"):
        driver_options(spec, {"hots": "a"})


def test_installed_plugin_is_listed_by_rcmcal_plugins():
    try:
        importlib.metadata.distribution("rcmcal-example-tcp-robot")
    except importlib.metadata.PackageNotFoundError:
        pytest.skip("rcmcal-example-tcp-robot is not pip-installed (pip install ./examples/...)")
    out = subprocess.run(
        [sys.executable, "-m", "rcmcal", "plugins", "--json"],
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    rows = {row["name"]: row for row in json.loads(out)}
    row = rows["example-tcp"]
    assert row["status"] == "loaded", row
    assert row["distribution"] == "rcmcal-example-tcp-robot"
    drivers = {d["name"]: d for d in row["drivers"]}
    assert "example-tcp" in drivers
    assert {o["name"] for o in drivers["example-tcp"]["options"]} >= {"host", "port"}


# -- the protocol --------------------------------------------------------------------------


def test_handshake_reports_the_controllers_joints(server, setup):
    with robot_for(server) as robot:
        assert robot.controller_joints == setup.model.joint_names
        assert robot.controller_name == server.name
    assert server.requests == [{"cmd": "hello"}]


def test_the_eye5dof_maneuver_runs_on_the_fake_controller(server, setup, maneuver):
    robot = robot_for(server, setup)
    try:
        reached = robot.execute(maneuver.joint_names, maneuver.times_s, maneuver.q)
    finally:
        robot.close()
    assert isinstance(reached, np.ndarray) and reached.shape == maneuver.q.shape
    np.testing.assert_array_equal(reached, maneuver.q)
    hello, trajectory = server.requests
    assert hello == {"cmd": "hello"}
    assert trajectory["cmd"] == "trajectory"
    assert trajectory["joint_names"] == list(maneuver.joint_names)
    assert len(trajectory["points"]) == len(maneuver.times_s)
    assert trajectory["points"][-1]["t"] == pytest.approx(maneuver.times_s[-1])


def test_reached_states_come_from_the_controller(setup, maneuver):
    with FakeController(setup.model.joint_names, lag_samples=2) as fake:
        with robot_for(fake, setup) as robot:
            reached = robot.execute(maneuver.joint_names, maneuver.times_s, maneuver.q)
    np.testing.assert_array_equal(reached[2:], maneuver.q[:-2])
    assert np.abs(reached - maneuver.q).max() > 0


def test_speed_scale_stretches_the_times(server, setup, maneuver):
    with robot_for(server, setup, speed_scale=0.5) as robot:
        robot.execute(maneuver.joint_names, maneuver.times_s, maneuver.q)
    sent = [p["t"] for p in server.requests[-1]["points"]]
    np.testing.assert_allclose(sent, np.asarray(maneuver.times_s) / 0.5)


def test_wrong_joints_are_refused_before_anything_moves(setup, maneuver):
    joints = ["a", *setup.model.joint_names[1:]]
    with FakeController(joints) as fake:
        with pytest.raises(RcmcalError) as error, robot_for(fake, setup) as robot:
            robot.execute(maneuver.joint_names, maneuver.times_s, maneuver.q)
    message = str(error.value)
    assert f"127.0.0.1:{fake.port}" in message and "\n" not in message
    assert "unknown to the controller: ['" + setup.model.joint_names[0] + "']" in message
    assert [r["cmd"] for r in fake.requests] == ["hello"]  # no motion was sent


def test_an_error_reply_is_one_line_naming_the_controller(setup, maneuver):
    with FakeController(setup.model.joint_names, refuse="joint 3 over temperature") as fake:
        with pytest.raises(RcmcalError) as error, robot_for(fake, setup) as robot:
            robot.execute(maneuver.joint_names, maneuver.times_s, maneuver.q)
    assert str(error.value) == (
        f"robot controller at 127.0.0.1:{fake.port}: refused 'trajectory': joint 3 over temperature"
    )


def test_connection_refused_is_one_line_naming_host_and_port(setup, maneuver):
    port = free_port()
    robot = TcpRobot(setup=setup, host="127.0.0.1", port=port, timeout_s=2.0)
    with pytest.raises(RcmcalError) as error:
        robot.execute(maneuver.joint_names, maneuver.times_s, maneuver.q)
    assert str(error.value) == (
        f"robot controller at 127.0.0.1:{port}: connection refused (is the controller running?)"
    )


def test_a_silent_controller_times_out_at_the_handshake():
    with socket.socket() as listener:  # accepts connections (backlog), never answers
        listener.bind(("127.0.0.1", 0))
        listener.listen()
        port = listener.getsockname()[1]
        robot = TcpRobot(host="127.0.0.1", port=port, timeout_s=0.2)
        start = time.monotonic()
        with pytest.raises(RcmcalError) as error:
            robot.connect()
    assert time.monotonic() - start < 2.0
    assert (
        str(error.value)
        == f"robot controller at 127.0.0.1:{port}: no reply to 'hello' within 0.2 s"
    )


def test_a_motion_that_never_ends_times_out(setup):
    names = setup.model.joint_names
    q = np.tile(setup.home, (3, 1))
    with FakeController(names, hang=True) as fake:
        robot = robot_for(fake, setup, timeout_s=0.2)
        with pytest.raises(RcmcalError, match=r"no reply to 'trajectory' within 0\.3 s"):
            robot.execute(names, [0.0, 0.05, 0.1], q)
    assert robot._sock is None  # the connection is dropped: a late reply answers nothing


def test_stop_reaches_the_controller_during_a_motion(setup):
    names = setup.model.joint_names
    q = np.tile(setup.home, (2, 1))
    with FakeController(names, realtime=True) as fake:
        robot = robot_for(fake, setup)
        errors = []

        def move() -> None:
            try:
                robot.execute(names, [0.0, 10.0], q)
            except RcmcalError as exc:
                errors.append(str(exc))

        mover = threading.Thread(target=move)
        mover.start()
        deadline = time.monotonic() + 5.0
        while not any(r["cmd"] == "trajectory" for r in fake.requests):
            assert time.monotonic() < deadline
            time.sleep(0.01)
        robot.stop()
        mover.join(5.0)
        robot.close()
    assert not mover.is_alive()
    assert fake.stopped.is_set()
    assert errors == [f"robot controller at 127.0.0.1:{fake.port}: refused 'trajectory': stopped"]


def test_the_fake_server_runs_from_the_command_line(setup):
    port = free_port()
    process = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "rcmcal_example_tcp_robot.fake_server",
            "--joints",
            ",".join(setup.model.joint_names),
            "--port",
            str(port),
        ],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert f"127.0.0.1:{port}" in process.stdout.readline()
        with TcpRobot(host="127.0.0.1", port=port) as robot:
            assert robot.controller_joints == setup.model.joint_names
    finally:
        process.terminate()
        process.wait(10)


def test_the_readme_python_example_runs():
    from pathlib import Path

    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    (block,) = [b.split("```", 1)[0] for b in readme.split("```python\n")[1:]]
    namespace: dict = {}
    exec(compile(block, "README.md", "exec"), namespace)
    np.testing.assert_array_equal(namespace["reached"], namespace["maneuver"].q)


class _WatchedTcpRobot(TcpRobot):
    """The TCP driver with what rcmcal's simulated cameras render: the robot that moves (here the
    nominal model: the fake controller reaches what it is told) and the states it reached."""

    def __init__(self, setup: RobotSetup, **options: Any) -> None:
        super().__init__(setup, **options)
        self.physical = setup.model


class _WatchedPlugin:
    @staticmethod
    @hookimpl
    def rcmcal_robot_drivers() -> list[RobotDriverSpec]:
        return [
            RobotDriverSpec(
                name="example-tcp-watched",
                description="example-tcp, watched by simulated cameras (test)",
                factory=_WatchedTcpRobot,
                options=rcmcal_example_tcp_robot.OPTIONS,
            )
        ]


def test_a_plane_is_measured_through_the_tcp_driver(server, setup, maneuver):
    """rcmcal's rig path end to end: the driver built from its options by rcmcal, a maneuver
    over TCP, simulated cameras rendering the reached states, the RCM measured from the frames."""
    options = {"host": server.host, "port": str(server.port)}
    with sim_rig(setup, _WatchedPlugin(), "example-tcp-watched", options) as rig:
        reading = rig.measure(maneuver.plane_name, maneuver)
    assert [r["cmd"] for r in server.requests] == ["hello", "trajectory"]
    assert reading.details["tracking_error_max_deg"] == 0.0
    assert reading.rcm_to_tip_mm == pytest.approx(setup.rcm_distance_m * 1e3, abs=0.2)
