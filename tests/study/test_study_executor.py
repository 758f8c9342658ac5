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
