"""``calibrate --log-frames all|every:N|none``: the setting's parsing, which frames the log keeps
(index within the maneuver), and ``evaluate`` refusing a maneuver whose frames were not kept."""

from __future__ import annotations

import json

import numpy as np
import pytest

from rcmcal.ros.log_frames import LogFrames, parse_log_frames, thinned_warning


@pytest.mark.parametrize(
    ("text", "every", "shown"),
    [("all", 1, "all"), ("every:1", 1, "all"), ("every:4", 4, "every:4"), ("NONE", None, "none")],
)
def test_the_setting_parses(text, every, shown):
    setting = parse_log_frames(text)
    assert setting.every == every and str(setting) == shown


def test_every_n_keeps_the_frames_0_n_2n_of_each_maneuver():
    assert [k for k in range(11) if LogFrames(4).keeps(k)] == [0, 4, 8]
    assert not any(LogFrames(None).keeps(k) for k in range(5))
    assert all(LogFrames(1).keeps(k) for k in range(5))


@pytest.mark.parametrize("text", ["every:0", "every:-2", "every:", "every:x", "some", "every4", ""])
def test_a_bad_setting_is_one_line(text):
    with pytest.raises(ValueError, match=r"is not all, every:N \(N from 1 to \d+\) or none$"):
        parse_log_frames(text)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--log-frames", "every:0", "--log", "LOG"], "argument --log-frames: 'every:0' is not"),
        (["--log-frames", "every:4"], "--log-frames needs --log SESSION.mcap"),
    ],
)
def test_calibrate_refuses_a_bad_log_frames_in_one_line_and_writes_nothing(
    cli, tmp_path, args, message
):
    log = tmp_path / "session.mcap"
    argv = [str(log) if a == "LOG" else a for a in args]
    result = cli("calibrate", "eye5dof", *argv, "-o", tmp_path / "out.urdf")
    assert result.code == 2 and len(result.err_lines) == 1, result.err
    assert message in result.err
    assert list(tmp_path.iterdir()) == []


def test_the_warning_names_what_the_log_kept():
    thinned = {"log_frames": "every:4", "frames_delivered": 121, "frames_logged": 31}
    text = thinned_warning(2, thinned)
    assert text is not None and "maneuver 2: the log kept 31 of 121 frames" in text
    assert "--log-frames every:4" in text and "not the loop's own reading" in text
    complete = {"log_frames": "all", "frames_delivered": 121, "frames_logged": 121}
    assert thinned_warning(1, complete) is None
    assert thinned_warning(1, {"rcm_to_tip_mm": 0.1}) is None  # an older log: says nothing


class FakeCamera:
    """A camera delivering ``count`` frames per maneuver (their index in the pixels)."""

    def __init__(self, count: int) -> None:
        self.count = count

    def start(self) -> None:
        pass

    def frames(self):
        from rcmcal.drivers.frames import Frame

        for k in range(self.count):
            yield Frame(np.full((6, 8), k, np.uint8), k, float(k))


def test_the_log_keeps_each_maneuvers_frames_by_their_index_and_none_lists_the_topic(tmp_path):
    pytest.importorskip("rosbags")
    from rcmcal.ros.bag_evaluate import bag_frames
    from rcmcal.ros.bags import Bag
    from rcmcal.ros.session_log import LoggedCamera, SessionLog, image_topic

    path = tmp_path / "every3.mcap"
    log = SessionLog(path, LogFrames(3))
    camera = LoggedCamera(FakeCamera(10), log, "xz")  # type: ignore[arg-type]
    for _ in range(2):  # two maneuvers: the index starts again at 0
        camera.start()
        assert [int(f.image[0, 0]) for f in camera.frames()] == list(range(10))  # all measured
        assert camera.delivered == 10 and len(camera.window_ns) == 4
    log.close()
    with Bag(path) as bag:
        kept = [int(image[0, 0]) for _, image in bag_frames(bag, image_topic("xz"))]
    assert kept == [0, 3, 6, 9, 0, 3, 6, 9]

    empty = tmp_path / "none.mcap"
    log = SessionLog(empty, LogFrames(None))
    camera = LoggedCamera(FakeCamera(10), log, "xz")  # type: ignore[arg-type]
    camera.start()
    assert len(list(camera.frames())) == 10 and camera.window_ns == []
    log.close()
    with Bag(empty) as bag:
        assert bag.topics[image_topic("xz")] == "sensor_msgs/msg/CompressedImage"
        assert list(bag_frames(bag, image_topic("xz"))) == []


def test_evaluate_refuses_a_maneuver_whose_frames_were_not_logged(cli, tmp_path):
    pytest.importorskip("rosbags")
    from rcmcal.ros.session_log import LoggedCamera, SessionLog, image_topic

    path = tmp_path / "none.mcap"
    log = SessionLog(path, LogFrames(None))
    camera = LoggedCamera(FakeCamera(12), log, "xz")  # type: ignore[arg-type]
    camera.start()
    first = log.write("/rcmcal/progress", ("std_msgs/msg/String", _string(log, "start")))
    list(camera.frames())
    estimate = {
        "plane": "xz",
        "maneuver": 1,
        "image_topic": image_topic("xz"),
        "rcm_to_tip_mm": 0.25,
        "deviation_deg": 1.5,
        "log_frames": "none",
        "frames_delivered": camera.delivered,
        "frames_logged": len(camera.window_ns),
        "start_s": 0.0,
        "end_s": log.since_start_s(first) + 1.0,
    }
    log.text("/rcmcal/xz/rcm_estimate", estimate)
    log.close()
    args = ["evaluate", path, "--image-topic", image_topic("xz"), "--pixel-size-mm", "0.1"]
    for extra in ([], ["--maneuver", "1"], ["--start-s", "0", "--end-s", "0.5"]):
        result = cli(*args, "--needle-length-mm", "35", *extra)
        assert result.code == 2 and len(result.err_lines) == 1, result.err
        assert "maneuver 1 on /rcmcal/xz/image/compressed: the log kept none of its 12 frames" in (
            result.err
        )
        assert "(--log-frames none)" in result.err and "0.2500 mm, 1.5000 deg" in result.err


def _string(log, text: str):  # noqa: ANN001, ANN202
    return log.store.types["std_msgs/msg/String"](data=json.dumps({"text": text}))
