"""The ``ros`` robot and camera drivers against the loopback rosbridge: goals, the topic mode,
joint maps, frames with their stamps, CameraInfo, and every fault as one line."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rcmcal.errors import ManeuverError, RcmcalError
from rcmcal.sim.scene import CameraSettings, SimulatedCameras, SimulatedRobot
from tests.ros.conftest import HEIGHT, PIXEL_SIZE_MM, WIDTH
from tests.ros.rosbridge_server import LoopbackRosbridge

pytest.importorskip("roslibpy")
pytest.importorskip("websockets")

SETTINGS = CameraSettings(WIDTH, HEIGHT, PIXEL_SIZE_MM)
JOINT_MAP = "x=joint_x,y=joint_y,z=joint_z,theta2=joint_2,theta4=joint_4"


@pytest.fixture(scope="module")
def maneuver(eye5dof):
    """A short pivot in plane xz (20 samples)."""
    spec = eye5dof.plane_spec("xz")
    controller = eye5dof.controller()
    return controller.maneuver(
        "xz", spec.normal, amplitude_rad=math.radians(5), repetitions=1, samples_per_cycle=20
    )


def _robot(setup, server, **options):
    from rcmcal.ros.robot import RosRobot

    return RosRobot(setup, url=server.url, timeout_s=options.pop("timeout_s", 3.0), **options)


def _server(setup, faults=(), joint_map=None):
    mapping = dict(item.split("=") for item in JOINT_MAP.split(",")) if joint_map else None
    return LoopbackRosbridge(setup, setup.model, SETTINGS, mapping, faults)


def test_a_goal_moves_the_robot_through_the_joint_map(eye5dof, maneuver):
    with _server(eye5dof, joint_map=True) as server:
        robot = _robot(eye5dof, server, joint_map=JOINT_MAP)
        try:
            reached = robot.execute(maneuver.joint_names, maneuver.times_s, maneuver.q)
        finally:
            robot.close()
    assert len(server.goals) == 1 and np.allclose(server.goals[0], maneuver.q, atol=1e-12)
    assert reached.shape == maneuver.q.shape and np.allclose(reached, maneuver.q, atol=1e-9)


def test_the_topic_mode_publishes_the_trajectory(eye5dof, maneuver):
    from rcmcal.ros.robot import DEFAULT_ACTION

    topic = DEFAULT_ACTION.replace("follow_joint_trajectory", "joint_trajectory")
    times = maneuver.times_s * 0.25  # faster (within the limits): the test waits for it
    with _server(eye5dof) as server:
        robot = _robot(eye5dof, server, topic=topic)
        try:
            reached = robot.execute(maneuver.joint_names, times, maneuver.q)
        finally:
            robot.close()
    assert len(server.goals) == 1 and np.allclose(reached, maneuver.q, atol=1e-9)


def test_the_camera_delivers_the_frames_sim_renders(eye5dof, maneuver):
    from rcmcal.ros.camera import RosCamera

    with _server(eye5dof) as server:
        robot = _robot(eye5dof, server)
        camera = RosCamera("xz", url=server.url, pixel_size_mm=PIXEL_SIZE_MM, timeout_s=3.0)
        model = camera.camera_model
        camera.open()
        try:
            camera.start()
            robot.execute(maneuver.joint_names, maneuver.times_s, maneuver.q)
            camera.stop()
            frames = list(camera.frames())
        finally:
            camera.close()
            robot.close()
    planes = {p.name: p for p in eye5dof.planes(eye5dof.controller())}
    scene = SimulatedCameras(eye5dof, SimulatedRobot(eye5dof.model), planes, SETTINGS)
    expected = list(scene.render("xz", maneuver.q))
    assert len(frames) == len(expected)
    assert all(np.array_equal(f.image, e) for f, e in zip(frames, expected))
    stamps = np.array([f.camera_time_s for f in frames])
    assert np.allclose(np.diff(stamps), np.diff(maneuver.times_s), atol=1e-6)
    assert model.pixel_size_mm == PIXEL_SIZE_MM and np.allclose(model.K, scene.camera("xz").K)
    assert camera.pixel_size_mm is None  # the CameraInfo model carries the scale


@pytest.mark.parametrize(
    "fault, kind, message",
    [
        (
            "reject",
            ManeuverError,
            "action /joint_trajectory_controller/follow_joint_trajectory rejected the goal",
        ),
        ("abort", ManeuverError, "goal aborted (PATH_TOLERANCE_VIOLATED, path tolerance violated)"),
        ("missing_joint", ManeuverError, "/joint_states lacks joint(s) theta4"),
        ("disconnect", RcmcalError, "lost the rosbridge connection to ws://127.0.0.1:"),
    ],
)
def test_robot_faults_are_one_line(eye5dof, maneuver, fault, kind, message):
    with _server(eye5dof, faults=[fault]) as server:
        robot = _robot(eye5dof, server)
        try:
            with pytest.raises(kind) as error:
                robot.execute(maneuver.joint_names, maneuver.times_s, maneuver.q)
            robot.stop()  # what the rig does after a failure: never raises
        finally:
            robot.close()
    assert message in str(error.value) and "\n" not in str(error.value)


def test_what_the_limits_refuse_is_never_sent(eye5dof, maneuver):
    with _server(eye5dof) as server:
        robot = _robot(eye5dof, server)
        with pytest.raises(ManeuverError):
            robot.execute(maneuver.joint_names, maneuver.times_s * 1e-3, maneuver.q)  # too fast
        robot.close()
    assert server.goals == []


def test_a_bridge_that_is_not_there_is_one_line(eye5dof, maneuver):
    from rcmcal.ros.robot import RosRobot

    with _server(eye5dof) as server:
        url = server.url
    robot = RosRobot(eye5dof, url=url, timeout_s=0.5)
    with pytest.raises(RcmcalError, match="no rosbridge answers at ws://127.0.0.1:.* within 0.5 s"):
        robot.execute(maneuver.joint_names, maneuver.times_s, maneuver.q)
    robot.close()


@pytest.mark.parametrize(
    "fault, message",
    [
        ("encoding", "image encoding 'yuv422' is not one rcmcal reads"),
        ("silent_camera", "no frame on /cam_xz/image_raw during the maneuver"),
    ],
)
def test_camera_faults_are_one_line(eye5dof, maneuver, fault, message):
    from rcmcal.ros.camera import RosCamera

    with _server(eye5dof, faults=[fault]) as server:
        robot = _robot(eye5dof, server)
        camera = RosCamera("xz", url=server.url, pixel_size_mm=0.1, camera_info_topic="")
        camera.open()
        try:
            camera.start()
            robot.execute(maneuver.joint_names, maneuver.times_s, maneuver.q)
            camera.stop()
            with pytest.raises(RcmcalError) as error:
                list(camera.frames())
        finally:
            camera.close()
            robot.close()
    assert message in str(error.value) and "\n" not in str(error.value)


def test_record_grabs_from_the_ros_camera(cli, tmp_path, eye5dof, maneuver):
    import threading
    import time

    from tests.ros.test_session_log import read_log

    out = tmp_path / "record.mcap"
    with _server(eye5dof) as server:
        robot = _robot(eye5dof, server)

        def move_once_watched() -> None:  # the controller renders only while a goal runs
            deadline = time.monotonic() + 30
            while not server._subs.get("/cam_xz/image_raw") and time.monotonic() < deadline:
                time.sleep(0.05)
            robot.execute(maneuver.joint_names, maneuver.times_s, maneuver.q)

        mover = threading.Thread(target=move_once_watched, daemon=True)
        mover.start()
        options = [f"url={server.url}", "topic=/cam_xz/image_raw", "camera_info_topic="]
        argv = [a for o in options for a in ("--camera-option", o)]
        result = cli(
            "record",
            "--camera-driver",
            "ros",
            *argv,
            "--frames",
            "20",
            "--format",
            "mcap",
            "-o",
            out,
        )
        mover.join(30)
        robot.close()
    assert result.code == 0, result.err
    assert len(read_log(out)["/rcmcal/image_raw"]) == 20


def test_record_needs_a_topic_without_a_plane(cli, tmp_path):
    result = cli("record", "--camera-driver", "ros", "--frames", "1", "-o", tmp_path / "x")
    assert result.code == 2 and "give topic=/NAME/image_raw" in result.err
