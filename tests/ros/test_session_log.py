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


def file_order_times(path: Path) -> list[int]:
    """Every message's log time (ns) in the order the file holds them."""
    from mcap.reader import make_reader

    with path.open("rb") as stream:
        reader = make_reader(stream)
        return [m.log_time for _, _, m in reader.iter_messages(log_time_order=False)]


CALIBRATE = ["calibrate", "eye5dof", "--assembly-seed", "3", *map(str, SMALL)]


@pytest.fixture(scope="module")
def session(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, int, Path]:
    from rcmcal.cli.main import main

    folder = tmp_path_factory.mktemp("session")
    log, out = folder / "session.mcap", folder / "calibrated.urdf"
    argv = [*CALIBRATE, "--max-iterations", "1"]
    code = main([*argv, "--log", str(log), "-o", str(out), "--json"])
    return log, code, out


@pytest.fixture(scope="module")
def thinned(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The same calibration logged with ``--log-frames every:3``."""
    from rcmcal.cli.main import main

    log = tmp_path_factory.mktemp("thinned") / "every3.mcap"
    argv = [*CALIBRATE, "--max-iterations", "1", "--log", str(log), "--log-frames", "every:3"]
    assert main([*argv, "--json"]) in (0, 1, 3)
    return log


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
    times = file_order_times(log)  # written in log-time order, frames encoded in a pool or not
    assert times == sorted(times) and len(set(times)) == len(times)
    for plane in ("xz", "xy"):
        estimates = [json.loads(m.data) for _, m in topics[f"/rcmcal/{plane}/rcm_estimate"]]
        assert all(e["log_frames"] == "all" for e in estimates)
        assert all(e["frames_logged"] == e["frames_delivered"] > 0 for e in estimates)
        logged = sum(e["frames_logged"] for e in estimates)
        assert len(topics[f"/rcmcal/{plane}/image/compressed"]) >= logged  # + the side camera's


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
            assert one["frames_complete"] is True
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


def test_a_thinned_log_keeps_every_third_frame_and_evaluate_says_so(cli, thinned):
    """``every:3``: frames 0, 3, 6, ... of each maneuver; re-measured, each maneuver is an
    estimate from those frames, marked incomplete and warned, the loop's own beside it."""
    topics = read_log(thinned)
    estimates = [json.loads(m.data) for _, m in topics["/rcmcal/xz/rcm_estimate"]]
    for estimate in estimates:
        assert estimate["log_frames"] == "every:3"
        assert estimate["frames_logged"] == -(-estimate["frames_delivered"] // 3)  # ceil
    args = ["evaluate", thinned, "--image-topic", "/rcmcal/xz/image/compressed"]
    result = cli(*args, "--pixel-size-mm", PIXEL_SIZE_MM, "--needle-length-mm", "35", "--json")
    assert result.code == 0, result.err
    doc = json.loads(result.out)
    assert len(doc["maneuvers"]) == len(estimates) == 2
    for number, (one, estimate) in enumerate(zip(doc["maneuvers"], estimates), 1):
        assert one["frames_complete"] is False
        assert one["frames"] <= estimate["frames_logged"] < estimate["frames"]
        assert one["log_estimate"]["frames_logged"] == estimate["frames_logged"]
        warned = f"maneuver {number}: the log kept {estimate['frames_logged']} of"
        assert any(w.startswith(warned) for w in one["warnings"]), one["warnings"]
    assert any("--log-frames every:3" in w for w in doc["warnings"])
    text = cli(*args, "--pixel-size-mm", PIXEL_SIZE_MM, "--needle-length-mm", "35", "--maneuver", 1)
    assert text.code == 0 and "warning: maneuver 1: the log kept" in text.err, text.err


def test_an_interrupted_run_closes_its_log_with_the_frames_so_far(tmp_path, monkeypatch):
    """Ctrl-C in the second maneuver: the log holds the first one's frames, written in order,
    and the interrupt."""
    from rcmcal.cli.main import main
    from rcmcal.ros import session_log

    measure, calls = session_log.LoggedSource.measure, []

    def interrupted(self, plane, maneuver):  # noqa: ANN001, ANN202
        calls.append(plane)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return measure(self, plane, maneuver)

    monkeypatch.setattr(session_log.LoggedSource, "measure", interrupted)
    log = tmp_path / "interrupted.mcap"
    code = main([*CALIBRATE, "--log", str(log), "-o", str(tmp_path / "out.urdf")])
    assert code == 130 and not (tmp_path / "out.urdf").exists()
    topics = read_log(log)
    (estimate,) = [json.loads(m.data) for _, m in topics["/rcmcal/xz/rcm_estimate"]]
    assert len(topics["/rcmcal/xz/image/compressed"]) >= estimate["frames_logged"] > 0
    assert json.loads(topics["/rcmcal/error"][0][1].data)["type"] == "KeyboardInterrupt"
    times = file_order_times(log)
    assert times == sorted(times)
    assert not list(tmp_path.glob(".*.part"))  # the staging folder is gone
