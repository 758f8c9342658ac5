"""The session log's writer (:mod:`rcmcal.ros.frame_encoder`): log-time order across threads,
back-pressure, an encoder's error raised where it can be seen, and a close that writes what was
queued; the PNG it writes is lossless at the camera's sample depth."""

from __future__ import annotations

import random
import threading
import time

import numpy as np
import pytest

from rcmcal.ros.frame_encoder import LogWriteError, OrderedLog

cv2 = pytest.importorskip("cv2")


class Sink:
    """A writer that records ``(topic, message, time_ns)``, as BagWriter.write is called."""

    def __init__(self) -> None:
        self.rows: list[tuple[str, object, int]] = []

    def __call__(self, topic: str, msgtype: str, msg: object, time_ns: int) -> None:
        self.rows.append((topic, msg, time_ns))


def built(data: np.ndarray) -> tuple[str, object]:
    return "png", bytes(data)


def test_messages_and_frames_from_several_threads_are_written_in_log_time_order():
    sink = Sink()
    rng = random.Random(4)

    def slow_encode(image: np.ndarray) -> np.ndarray:
        time.sleep(rng.uniform(0, 0.004))  # frames finish out of order in the pool
        return np.frombuffer(image.tobytes(), np.uint8)

    log = OrderedLog(sink, workers=3, max_pending=4, encode=slow_encode)
    given: dict[int, tuple[str, object]] = {}

    def camera(name: str) -> None:
        for k in range(25):
            image = np.full((2, 3), k, np.uint8)
            given[log.frame(f"/{name}", image, built)] = (f"/{name}", bytes(image.tobytes()))

    def robot() -> None:
        for k in range(40):
            given[log.message("/joints", ("j", k))] = ("/joints", k)

    threads = [threading.Thread(target=camera, args=(n,)) for n in ("xz", "xy")]
    threads.append(threading.Thread(target=robot))
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    log.close()
    times = [row[2] for row in sink.rows]
    assert len(sink.rows) == 90 == len(given)
    assert times == sorted(times) and len(set(times)) == len(times)  # strictly increasing
    for topic, msg, stamp in sink.rows:  # each under the log time it was given
        assert given[stamp] == (topic, msg)
    assert log.frames_written == 50


def test_a_full_queue_holds_the_camera_back_and_never_more_frames_are_held():
    sink, gate = Sink(), threading.Event()
    held, most = [0], [0]
    lock = threading.Lock()

    def gated(image: np.ndarray) -> np.ndarray:
        with lock:
            held[0] += 1
            most[0] = max(most[0], held[0])
        gate.wait(5)
        with lock:
            held[0] -= 1
        return np.zeros(1, np.uint8)

    log = OrderedLog(sink, workers=2, max_pending=3, encode=gated)
    returned: list[int] = []

    def camera() -> None:
        for k in range(5):
            log.frame("/xz", np.zeros((2, 2), np.uint8), built)
            returned.append(k)

    thread = threading.Thread(target=camera)
    thread.start()
    time.sleep(0.3)
    assert returned == [0, 1, 2]  # the 4th frame waits for a place
    assert sink.rows == []
    gate.set()
    thread.join(5)
    log.close()
    assert returned == [0, 1, 2, 3, 4] and len(sink.rows) == 5
    assert most[0] <= 2  # two workers: two encodes at once, the third frame queued


def test_an_encoder_error_is_raised_to_the_camera_and_by_close_and_later_messages_still_go():
    sink = Sink()

    def fussy(image: np.ndarray) -> np.ndarray:
        if image[0, 0] == 1:
            raise LogWriteError("a frame of shape (2, 2) (uint8) does not encode as PNG")
        return np.zeros(1, np.uint8)

    log = OrderedLog(sink, workers=1, max_pending=2, encode=fussy)
    log.frame("/xz", np.zeros((2, 2), np.uint8), built)
    log.frame("/xz", np.ones((2, 2), np.uint8), built)
    with pytest.raises(LogWriteError, match="session log: a frame .* does not encode"):
        for _ in range(100):  # raised by a frame() after the failed one is done
            log.frame("/xz", np.zeros((2, 2), np.uint8), built)
            time.sleep(0.01)
    log.message("/rcmcal/error", ("text", "what ended the run"))
    log.close(raise_error=False)  # already raised: close is quiet
    assert sink.rows[-1][:2] == ("/rcmcal/error", "what ended the run")
    assert log.frames_written == len(sink.rows) - 1  # every row but the error; not the failed

    quiet = OrderedLog(Sink(), workers=1, max_pending=2, encode=fussy)
    quiet.frame("/xz", np.ones((2, 2), np.uint8), built)
    with pytest.raises(LogWriteError):  # not yet raised anywhere: close raises it
        quiet.close()


def test_flush_waits_for_every_frame_and_raises_a_late_error():
    sink = Sink()

    def late(image: np.ndarray) -> np.ndarray:
        time.sleep(0.05)
        raise LogWriteError("the disk is full")

    log = OrderedLog(sink, workers=1, max_pending=4, encode=late)
    log.frame("/xz", np.zeros((2, 2), np.uint8), built)
    log.message("/progress", ("text", "done"))
    with pytest.raises(LogWriteError, match="the disk is full"):
        log.flush()
    assert [r[:2] for r in sink.rows] == [("/progress", "done")]
    log.close()  # raised once only


def test_close_while_the_camera_still_delivers_writes_what_was_queued_and_drops_the_rest():
    sink = Sink()
    stop = threading.Event()

    def slow(image: np.ndarray) -> np.ndarray:
        time.sleep(0.01)
        return np.zeros(1, np.uint8)

    log = OrderedLog(sink, workers=1, max_pending=4, encode=slow)
    stamps: list[int] = []

    def camera() -> None:  # a daemon measuring thread after Ctrl-C
        while not stop.is_set():
            stamps.append(log.frame("/xz", np.zeros((2, 2), np.uint8), built))

    thread = threading.Thread(target=camera, daemon=True)
    thread.start()
    time.sleep(0.1)
    log.message("/rcmcal/error", ("text", "KeyboardInterrupt"))
    log.close(raise_error=False)
    written = len(sink.rows)
    time.sleep(0.05)
    stop.set()
    thread.join(5)
    assert not thread.is_alive()
    assert len(sink.rows) == written  # nothing after close
    assert ("/rcmcal/error", "KeyboardInterrupt") in [r[:2] for r in sink.rows]
    times = [r[2] for r in sink.rows]
    assert times == sorted(times)
    assert {r[2] for r in sink.rows if r[0] == "/xz"} <= set(stamps)


@pytest.mark.parametrize(
    "image",
    [
        np.random.default_rng(0).integers(0, 65536, (30, 40), dtype=np.uint16),
        np.random.default_rng(1).integers(0, 256, (30, 40, 3), dtype=np.uint8),
        np.random.default_rng(2).integers(0, 256, (30, 40), dtype=np.uint8),
    ],
    ids=["mono16", "bgr8", "mono8"],
)
def test_the_logged_png_is_the_frame_exactly_at_its_sample_depth(image):
    from rcmcal.ros.images import png_bytes

    decoded = cv2.imdecode(png_bytes(image), cv2.IMREAD_UNCHANGED)
    assert decoded.dtype == image.dtype and np.array_equal(decoded, image)


def test_a_frame_png_would_round_is_refused_in_one_line():
    from rcmcal.ros.images import RosMessageError, png_bytes

    with pytest.raises(RosMessageError, match=r"^a frame of shape \(3, 4\) \(float64\) does not"):
        png_bytes(np.zeros((3, 4)))
