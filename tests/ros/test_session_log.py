"""``rcmcal calibrate --log session.mcap``: an MCAP that the ``mcap`` reader lists with every
topic, whose frames evaluate to the logged estimates, and that is written when the run fails."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

pytest.importorskip("rosbags")
pytest.importorskip("mcap_ros2")

pytestmark = pytest.mark.slow  # a calibration (sim, then the loopback) per module

#: Smaller still than the other ROS tests: a whole calibration renders here.
PIXEL_SIZE_MM = 0.2
SMALL = ["--width", 320, "--height", 240, "--pixel-size-mm", PIXEL_SIZE_MM]


def read_log(path: Path) -> dict[str, list]:
    """``{topic: [(schema name, decoded message), ...]}`` through the mcap reader."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    topics: dict[str, list] = {}
    with path.open("rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for schema, channel, _message, decoded in reader.iter_decoded_messages():
            topics.setdefault(channel.topic, []).append((schema.name, decoded))
    return topics


@pytest.fixture(scope="module")
def session(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, int, Path]:
    from rcmcal.cli.main import main

    folder = tmp_path_factory.mktemp("session")
    log, out = folder / "session.mcap", folder / "calibrated.urdf"
    argv = [
        "calibrate",
        "eye5dof",
        "--assembly-seed",
        "3",
        *map(str, SMALL),
        "--max-iterations",
        "1",
    ]
    code = main([*argv, "--log", str(log), "-o", str(out), "--json"])
    return log, code, out


def test_the_log_lists_every_topic(session):
    log, code, _ = session
    assert code in (0, 1, 3)  # one iteration: within, not converged, or undecided (issue 32)
    topics = read_log(log)
    kinds = {topic: entries[0][0] for topic, entries in topics.items()}
    for plane in ("xz", "xy"):
        assert kinds[f"/rcmcal/{plane}/image/compressed"] == "sensor_msgs/msg/CompressedImage"
        assert kinds[f"/rcmcal/{plane}/shoulder"] == "geometry_msgs/msg/PointStamped"
        assert kinds[f"/rcmcal/{plane}/needle_direction"] == "geometry_msgs/msg/Vector3Stamped"
        assert kinds[f"/rcmcal/{plane}/rcm_estimate"] == "std_msgs/msg/String"
    assert (
        kinds["/joint_states"]
        == kinds["/rcmcal/joint_states/commanded"]
        == "sensor_msgs/msg/JointState"
    )
    assert kinds["/rcmcal/trajectory"] == "trajectory_msgs/msg/JointTrajectory"
    for topic in ("/rcmcal/progress", "/rcmcal/updates", "/rcmcal/parameters"):
        assert kinds[topic] == "std_msgs/msg/String"
    first = topics["/rcmcal/xz/image/compressed"][0][1]
    assert first.format == "png"
    parameters = json.loads(topics["/rcmcal/parameters"][-1][1].data)
    assert set(parameters["parameters"]) == {"d5", "o2", "l2"}


def test_the_logged_frames_evaluate_to_the_logged_estimate(cli, session):
    log, _, _ = session
    estimates = [json.loads(m.data) for _, m in read_log(log)["/rcmcal/xz/rcm_estimate"]]
    for estimate in estimates[:2]:
        result = cli(
            "evaluate",
            log,
            "--image-topic",
            estimate["image_topic"],
            "--start-s",
            repr(estimate["start_s"]),
            "--end-s",
            repr(estimate["end_s"]),
            "--pixel-size-mm",
            PIXEL_SIZE_MM,
            "--needle-length-mm",
            "35",
            "--json",
        )
        assert result.code == 0, result.err
        doc = json.loads(result.out)
        assert doc["frames"] == estimate["frames"]
        assert abs(doc["rcm_to_tip_mm"] - estimate["rcm_to_tip_mm"]) < 1e-6
        assert abs(doc["deviation_deg"] - estimate["deviation_deg"]) < 1e-6


def test_evaluate_finds_each_logged_maneuver(cli, session):
    """2 planes x 2 maneuvers: each plane's topic gives its 2 maneuvers, each equal to the log's
    own estimate, each window holding its joint states; no one fit spans two."""
    log, _, _ = session
    topics = read_log(log)
    for plane in ("xz", "xy"):
        estimates = [json.loads(m.data) for _, m in topics[f"/rcmcal/{plane}/rcm_estimate"]]
        assert len(estimates) == 2
        args = ["evaluate", log, "--image-topic", f"/rcmcal/{plane}/image/compressed"]
        args += ["--pixel-size-mm", PIXEL_SIZE_MM, "--needle-length-mm", "35", "--json"]
        result = cli(*args)
        assert result.code == 0, result.err
        doc = json.loads(result.out)
        assert len(doc["maneuvers"]) == 2
        for one, estimate in zip(doc["maneuvers"], estimates):
            assert one["found_by"] == "the log's rcm_estimate"
            assert one["frames"] == estimate["frames"]
            assert abs(one["rcm_to_tip_mm"] - estimate["rcm_to_tip_mm"]) < 1e-6
            assert abs(one["deviation_deg"] - estimate["deviation_deg"]) < 1e-6
            states = one["joint_states"]
            assert states["/joint_states"]["messages"] > 0
            assert states["/rcmcal/joint_states/commanded"]["messages"] > 0
        spanning = cli(*args[:-1], "--start-s", "0", "--end-s", "1000")
        assert spanning.code == 2 and len(spanning.err_lines) == 1, spanning.err
        assert "spans 2 maneuvers" in spanning.err


def test_the_log_is_written_when_the_run_fails(cli, tmp_path, eye5dof):
    pytest.importorskip("roslibpy")
    from tests.ros.test_calibrate import _ros_args, _server

    log, out = tmp_path / "failed.mcap", tmp_path / "calibrated.urdf"
    with _server(eye5dof, faults=["abort"]) as server:  # the controller aborts mid-maneuver
        result = cli("calibrate", "eye5dof", *_ros_args(server.url), "--log", log, "-o", out)
    assert result.code == 2 and not out.exists(), result.err
    topics = read_log(log)
    assert len(topics["/rcmcal/joint_states/commanded"]) > 0
    assert len(topics["/rcmcal/xz/image/compressed"]) > 0  # the frames before the abort
    error = json.loads(topics["/rcmcal/error"][0][1].data)
    assert "goal aborted" in error["message"]
