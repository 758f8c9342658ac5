"""The camera contract's parts: the frame queue, the background grabber, the rig's spool."""

from __future__ import annotations

import os
import tempfile
import threading
import time

import numpy as np
import pytest

from rcmcal.drivers.frames import (
    READ_AHEAD_FRAMES,
    BackgroundCapture,
    CameraDeviceError,
    Frame,
    FrameQueue,
    now_s,
)
from rcmcal.drivers.spool import FrameSpool


def _frame(value: int = 0) -> Frame:
    return Frame(np.full((4, 6), value, np.uint8), 99, now_s(), None)


def test_a_queue_delivers_in_order_reindexed_then_the_error():
    q = FrameQueue()
    for value in range(3):
        q.put(_frame(value))
    q.end(CameraDeviceError("the cable came loose"))
    frames = q.frames()
    assert [(f.index, int(f.image[0, 0])) for f in (next(frames) for _ in range(3))] == [
        (0, 0),
        (1, 1),
        (2, 2),
    ]
    with pytest.raises(CameraDeviceError, match="cable"):
        next(frames)


def test_a_frame_is_delivered_as_soon_as_it_arrives():
    q = FrameQueue()
    got = []

    def consume():
        for frame in q.frames():
            got.append((frame.index, now_s()))

    consumer = threading.Thread(target=consume)
    consumer.start()
    q.put(_frame())
    time.sleep(0.2)
    assert [index for index, _ in got] == [0]  # before the capture ended
    q.end()
    consumer.join(5)
    assert not consumer.is_alive()


def test_a_recording_reads_only_a_few_frames_ahead():
    stopping = threading.Event()
    q = FrameQueue(live=False, stopping=stopping)
    put = []

    def produce():
        for value in range(READ_AHEAD_FRAMES + 5):
            q.put(_frame(value))
            put.append(value)

    producer = threading.Thread(target=produce)
    producer.start()
    time.sleep(0.3)
    assert len(put) == READ_AHEAD_FRAMES  # waits for its consumer
    frames = q.frames()
    next(frames)
    time.sleep(0.3)
    assert len(put) == READ_AHEAD_FRAMES + 1
    stopping.set()  # stop: the waiting frames are dropped, the producer returns
    producer.join(5)
    assert not producer.is_alive()


class _Blank(BackgroundCapture):
    """Grabs blank frames; ``hang`` after three (a trigger that stopped firing)."""

    def __init__(self, hang: bool = False) -> None:
        self.hang, self.grabbed = hang, 0

    def grab(self, count, timeout_s=None):  # noqa: ANN001, ANN201
        if self.hang and self.grabbed >= 3:
            time.sleep(30)  # a grab that does not return within ABORT_WAIT_S
        self.grabbed += 1
        time.sleep(0.01)
        return [_frame()]


def test_abort_ends_the_frames_at_once_with_those_grabbed():
    camera = _Blank(hang=True)
    camera.start()
    while camera.grabbed < 3:
        time.sleep(0.01)
    time.sleep(0.1)  # the fourth grab hangs
    start = time.monotonic()
    camera.abort()
    frames = list(camera.frames())
    assert time.monotonic() - start < 5 and [f.index for f in frames] == [0, 1, 2]


def test_stop_ends_the_frames_after_the_grab_under_way():
    camera = _Blank()
    camera.start()
    time.sleep(0.1)
    camera.stop()
    frames = list(camera.frames())
    assert len(frames) == camera.grabbed and [f.index for f in frames] == list(range(len(frames)))


def test_the_spool_gives_the_frames_back_and_removes_them(tmp_path):
    spool = FrameSpool(tmp_path)
    for value in range(5):
        spool.add(Frame(np.full((3, 3), value, np.uint16), value, 1.0 + value, 2.0 * value))
    frames = spool.frames()
    assert (
        len(frames) == 5 and frames[4].camera_time_s == 8.0 and frames[4].image.dtype == np.uint16
    )
    assert [int(f.image[0, 0]) for f in frames] == list(range(5))
    spool.close()  # the frames handed over stay
    assert len(list(tmp_path.iterdir())) == 1
    del frames
    import gc

    gc.collect()
    assert list(tmp_path.iterdir()) == []
    measured = FrameSpool(tmp_path)
    measured.add(_frame())
    measured.close()
    assert list(tmp_path.iterdir()) == []


def test_a_spool_that_cannot_be_written_is_one_error(tmp_path):
    spool = FrameSpool(tmp_path / "absent")
    with pytest.raises(Exception, match="cannot spool frames to"):
        spool.add(_frame())
    assert len(spool.frames()) == 0


def _camera(count: int, error: Exception | None = None):
    """A camera's frames, delivered at once (a camera far faster than its consumer)."""
    for value in range(count):
        yield Frame(np.full((30, 40), value, np.uint8), value, 10.0 + value, 0.5 * value)
    if error is not None:
        raise error


def test_the_backlog_waits_on_disk_and_is_replayed_in_order(tmp_path):
    spool = FrameSpool(tmp_path)
    spool.take(_camera(20))
    replay = spool.replay()
    first = next(replay)
    deadline = time.monotonic() + 10
    while len(spool) < 20 and time.monotonic() < deadline:
        time.sleep(0.01)
    assert len(spool) == 20  # taken from the camera while the consumer holds one frame
    frames = [first, *replay]
    assert [int(f.image[0, 0]) for f in frames] == list(range(20))
    assert [(f.index, f.host_time_s, f.camera_time_s) for f in frames][5] == (5, 15.0, 2.5)
    spool.close()
    assert list(tmp_path.iterdir()) == []


def test_a_camera_error_ends_the_replay_after_the_frames_before_it(tmp_path):
    spool = FrameSpool(tmp_path)
    spool.take(_camera(3, RuntimeError("camera unplugged")))
    seen = []
    with pytest.raises(RuntimeError, match="unplugged"):
        list(spool.replay(on_frame=seen.append))
    assert seen == [1, 2, 3] and len(spool.frames()) == 3


def test_a_spool_that_cannot_be_written_ends_the_replay_with_one_error(tmp_path):
    spool = FrameSpool(tmp_path / "absent")
    spool.take(_camera(4))
    with pytest.raises(Exception, match="cannot spool frames to"):
        list(spool.replay())
    spool.close()


def test_the_spool_avoids_a_tmpfs(monkeypatch):
    from rcmcal.drivers import spool as spool_module

    monkeypatch.setattr(spool_module, "_filesystem", lambda folder: "tmpfs")
    expected = spool_module.DISK_TEMP if os.access(spool_module.DISK_TEMP, os.W_OK) else None
    assert spool_module.spool_parent() == (expected or tempfile.gettempdir())
    monkeypatch.setattr(spool_module, "_filesystem", lambda folder: "ext4")
    assert spool_module.spool_parent() == tempfile.gettempdir()
