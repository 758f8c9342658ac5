"""``rcmcal calibrate eye5dof --robot-driver ros --camera-driver ros`` against the loopback
rosbridge converges like ``sim`` on the same hidden assembly and the same frames; every fault
is one line, exit 2, no URDF written, and the robot told to stop."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from rcmcal.sim.scene import CameraSettings
from rcmcal.sim.world import random_assembly
from tests.ros.conftest import HEIGHT, PIXEL_SIZE_MM, WIDTH
from tests.ros.rosbridge_server import LoopbackRosbridge

pytest.importorskip("roslibpy")
pytest.importorskip("websockets")

SEED = 3


@pytest.fixture(scope="module")
def protocol_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from rcmcal.cli.main import main

    path = tmp_path_factory.mktemp("protocol") / "eye5dof.yaml"
    assert main(["protocol", "eye5dof", "-o", str(path)]) == 0
    return path


def _server(setup, faults=()):
    physical = setup.model.with_deltas(random_assembly(setup, SEED))
    settings = CameraSettings(WIDTH, HEIGHT, PIXEL_SIZE_MM, look_seed=SEED)
    return LoopbackRosbridge(setup, physical, settings, faults=faults)


def _ros_args(url: str, *extra: str, timeout_s: float = 120) -> list[str]:
    """The ros drivers on ``url`` (the loopback renders slower than real time on a loaded
    machine: a long ``timeout_s`` gives its goals time)."""
    return [
        "--robot-driver",
        "ros",
        "--robot-option",
        f"url={url}",
        "--robot-option",
        f"timeout_s={timeout_s}",
        "--camera-driver",
        "ros",
        "--camera-option",
        f"url={url}",
        "--camera-option",
        f"pixel_size_mm={PIXEL_SIZE_MM}",
        "--camera-option",
        f"timeout_s={timeout_s}",
        *extra,
    ]


def protocol_setup(protocol_file: Path):
    """The robot as ``calibrate --protocol`` resolves it (its instrument parameters in the
    protocol's order, which ``random_assembly`` draws in)."""
    from rcmcal.cli.commands.calibrate import _load_protocol_and_setup

    return _load_protocol_and_setup("eye5dof", str(protocol_file), None)[1]


def true_final(setup, protocol_file: Path, physical, urdf: Path) -> dict:
    from rcmcal.analysis.protocol import with_software_urdf
    from rcmcal.analysis.protocol_io import load_protocol
    from rcmcal.sim.world import simulation_truth

    software = with_software_urdf(setup, urdf).model
    return simulation_truth(setup, load_protocol(protocol_file), physical, software)["true_final"]


@pytest.mark.slow
def test_the_loopback_calibration_converges_like_sim(cli, tmp_path, protocol_file):
    small = ["--width", WIDTH, "--height", HEIGHT, "--pixel-size-mm", PIXEL_SIZE_MM]
    sim = cli(
        "calibrate",
        "eye5dof",
        "--protocol",
        protocol_file,
        "--assembly-seed",
        SEED,
        "--noise-seed",  # the loopback renders with look_seed=SEED too
        SEED,
        *small,
        "-o",
        tmp_path / "sim.urdf",
        "--json",
    )
    assert sim.code == 0, sim.err
    sim_doc = json.loads(sim.out)
    out = tmp_path / "ros.urdf"
    setup = protocol_setup(protocol_file)  # the assembly sim draws from the protocol's robot
    with _server(setup) as server:
        ros = cli(
            "calibrate",
            "eye5dof",
            "--protocol",
            protocol_file,
            *_ros_args(server.url),
            "-o",
            out,
            "--json",
        )
    assert ros.code == 0, ros.err
    doc = json.loads(ros.out)
    assert doc["converged"] and doc["maneuvers"] == sim_doc["maneuvers"]
    truth = true_final(setup, protocol_file, server.scene.robot.model, out)
    for plane, true in sim_doc["simulation"]["true_final"].items():
        assert abs(truth[plane]["position_error_mm"] - true["position_error_mm"]) < 0.005, plane
        assert abs(truth[plane]["deviation_deg"] - true["deviation_deg"]) < 0.005, plane
    for ours, theirs in zip(doc["iterations"], sim_doc["iterations"]):
        assert ours["position_error_mm"] == pytest.approx(theirs["position_error_mm"], abs=1e-6)


@pytest.mark.slow
@pytest.mark.parametrize(
    "fault, message",
    [
        ("disconnect", "lost the rosbridge connection"),
        ("reject", "rejected the goal"),
        ("abort", "goal aborted"),
        ("missing_joint", "/joint_states lacks joint(s) theta4"),
        ("encoding", "image encoding 'yuv422'"),
        ("silent_camera", "no frame on /cam_xz/image_raw"),
    ],
)
def test_each_fault_is_one_line_and_no_urdf(
    cli, tmp_path, monkeypatch, eye5dof, protocol_file, fault, message
):
    from rcmcal.ros.robot import RosRobot

    stops: list[bool] = []
    stop = RosRobot.stop
    monkeypatch.setattr(RosRobot, "stop", lambda self: (stops.append(True), stop(self))[1])
    out = tmp_path / "calibrated.urdf"
    with _server(eye5dof, faults=[fault]) as server:
        result = cli(
            "calibrate", "eye5dof", "--protocol", protocol_file, *_ros_args(server.url), "-o", out
        )
    errors = [line for line in result.err_lines if line.startswith("rcmcal: ")]
    assert result.code == 2 and len(errors) == 1, result.err
    assert message in errors[0]
    assert not out.exists()
    assert stops, "the robot driver's stop() was not called"
