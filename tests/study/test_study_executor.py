"""The study executor streams: a bounded number of chunks in flight whatever the study's size,
every seed back once, and the warm-up run once on every worker."""

from __future__ import annotations

import pytest

pytest.importorskip("distributed")

from rcmcal.study.executor import IN_FLIGHT_PER_WORKER, Executor  # noqa: E402


def _rows(config: dict, seeds: list[int]) -> list[dict]:
    return [{"seed": s, "scale": config["scale"] * s} for s in seeds]


def _where(tag: str) -> str:
    import os

    return f"{tag}:{os.getpid()}"


def test_map_chunks_keeps_a_bounded_window_in_flight_and_returns_every_seed():
    seeds = list(range(400))
    with Executor(workers=1, processes=False) as executor:
        window = []
        got = []
        for rows in executor.map_chunks(_rows, {"scale": 2}, seeds, chunk=4):
            window.append(len(executor.client.futures))  # the scattered config and chunks
            got.extend(rows)
    assert sorted(r["seed"] for r in got) == seeds
    assert all(r["scale"] == 2 * r["seed"] for r in got)
    # the config, the chunks in flight and the one just released: never the 100 chunks
    assert max(window) <= 2 + IN_FLIGHT_PER_WORKER
    assert len(window) == 100


@pytest.mark.slow
def test_warm_up_runs_once_on_every_worker_process():
    with Executor(workers=2) as executor:
        found = executor.warm_up(_where, "warm")
        assert executor.startup_s > 0 and executor.warm_up_s > 0
    assert len(found) == 2 and len(set(found.values())) == 2  # two processes


def test_chunks_aim_at_a_task_time_and_shrink_towards_the_end():
    from rcmcal.study.executor import FIRST_CHUNK, GUIDE, MAX_CHUNK, TASK_S, ChunkSizer

    sizer = ChunkSizer(1000, workers=2)
    assert sizer.next_size() == FIRST_CHUNK  # nothing timed yet
    sizer.finished(FIRST_CHUNK, FIRST_CHUNK * 0.05)  # 50 ms a sample
    assert sizer.next_size() == int(TASK_S / 0.05)
    for _ in range(8):
        sizer.finished(10, 10 * 0.001)  # fast samples: the mean follows, the size is capped
    assert sizer.next_size() == MAX_CHUNK
    drawn = []  # (size, samples left before it)
    while sizer.left:
        left = sizer.left
        drawn.append((sizer.next_size(), left))
    assert sum(size for size, _ in drawn) == 1000 - FIRST_CHUNK - int(TASK_S / 0.05) - MAX_CHUNK
    sizes = [size for size, _ in drawn]
    assert sizes[-1] == 1 and sizes == sorted(sizes, reverse=True)  # a balanced tail
    assert all(size <= -(-left // (2 * GUIDE)) for size, left in drawn)


def test_slow_samples_go_one_per_chunk_and_a_fixed_size_stays():
    from rcmcal.study.executor import ChunkSizer

    slow = ChunkSizer(50, workers=4)
    slow.next_size()
    slow.finished(2, 7.0)  # rendered samples: seconds each
    assert slow.next_size() == 1
    fixed = ChunkSizer(10, workers=1, fixed=4)
    assert [fixed.next_size() for _ in range(3)] == [4, 4, 2]
