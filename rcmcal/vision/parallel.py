"""Frames measured on every core, with the result of one worker, in the same order.

Two shapes of work:

- **files** (:func:`observe_files`, ``rcmcal evaluate``): the folder is cut into contiguous
  runs of frames; each worker *process* decodes (only what the segmenter needs) and measures
  its runs, following the needle within a run (:class:`~rcmcal.vision.live.NeedleFollower`). The
  parent only collects the small observations, in file order. Processes, because the
  segmenter and the observation hold Python's GIL for much of a frame; from a fork server
  (started once per process, the measurement imported), not forked from the caller: a
  forked OpenCV thread pool deadlocks. One worker: everything in the calling thread, no
  handoff at all.
- **frames in memory** (:class:`FollowerLanes`, the calibration loop's cameras): frame ``i``
  goes to lane ``i mod N``, one thread and one follower per lane (a frame is not copied into
  another process).

The same result either way: a followed observation is the full-frame one to the last bit
(:mod:`rcmcal.vision.live`), so how the frames are shared out does not change it.
"""

from __future__ import annotations

import functools
import multiprocessing
import multiprocessing.context
import os
import pickle
from collections import deque
from collections.abc import Callable, Iterator
from concurrent.futures import Future, ProcessPoolExecutor, ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from rcmcal.contracts import complete
from rcmcal.vision.frames import image_need, read_frame
from rcmcal.vision.live import NeedleFollower, segment_and_observe
from rcmcal.vision.observation import FrameObservation
from rcmcal.vision.segment import Segmenter

#: Per file: the image's shape (None: unreadable) and its observation (None: not observed).
FileResult = tuple[tuple[int, ...] | None, FrameObservation | None]
#: Called once per frame, in frame order, with (frames done, frames in all).
FrameCallback = Callable[[int, int], None]
#: Most worker processes or threads.
MAX_WORKERS = 16


def available_cores() -> int:
    """The cores this process may run on (its CPU affinity: ``taskset`` counts)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def resolve_workers(workers: int | None, segmenter: Segmenter | None = None) -> int:
    """``workers`` (at least 1, at most :data:`MAX_WORKERS`), else one per available core,
    or 1 for a segmenter that is not ``thread_safe`` (threads would share it)."""
    if workers is not None:
        return max(1, min(int(workers), MAX_WORKERS))
    if segmenter is not None and not complete(segmenter, "segmenter").thread_safe:
        return 1
    return min(available_cores(), MAX_WORKERS)


# -- files, in worker processes ----------------------------------------------------------------

#: What a worker process measures with: its :class:`_Job` (set when the worker starts).
_WORKER_JOB: list[_Job] = []


@dataclass(frozen=True)
class _Job:
    """The settings every frame of a folder is measured with."""

    segmenter: Segmenter
    lens: Any
    size: tuple[int, int] | None
    follow: bool


def _followable(segmenter: Segmenter) -> bool:
    return callable(complete(segmenter, "segmenter").segment_window)


def _observe_each(job: _Job, paths: list[Path]) -> Iterator[FileResult]:
    """Decode and measure files in order, the needle followed through them all."""
    seg, lens, size, follow = job.segmenter, job.lens, job.size, job.follow
    need = image_need(seg)
    follower = NeedleFollower(seg, lens) if follow and _followable(seg) else None
    for path in paths:
        image = read_frame(path, need)
        if image is None:
            if follower is not None:
                follower.reset()
            yield None, None
        elif size is not None and size != image.shape[1::-1]:
            yield image.shape, None  # reported by the caller, in order
        elif follower is not None:
            yield image.shape, follower.observe(image)
        else:
            yield image.shape, segment_and_observe(image, seg, lens)


def _observe_list(job: _Job, paths: list[Path]) -> list[FileResult]:
    return list(_observe_each(job, paths))


def _observe_run(paths: list[Path]) -> list[FileResult]:
    """A worker process's task: one run of files, decoded and measured in order."""
    return _observe_list(_WORKER_JOB[0], paths)


def _runs(paths: list[Path], workers: int) -> list[list[Path]]:
    """Contiguous runs of frames, two per worker (a run's first frame is not followed)."""
    n_runs = min(len(paths), 2 * workers)
    bounds = np.linspace(0, len(paths), n_runs + 1).round().astype(int)
    return [paths[a:b] for a, b in zip(bounds[:-1], bounds[1:]) if b > a]


def _start_worker(job: _Job) -> None:
    """A worker process keeps its job; its OpenCV uses one thread (the processes share the
    cores out)."""
    import cv2

    cv2.setNumThreads(1)
    _WORKER_JOB[:] = [job]


def _process_context() -> multiprocessing.context.BaseContext | None:
    """Where worker processes come from: a fork server (a clean process that has imported
    the measurement, never run it: no OpenCV thread pool to inherit), else None."""
    if "forkserver" not in multiprocessing.get_all_start_methods():
        return None
    ctx = multiprocessing.get_context("forkserver")
    ctx.set_forkserver_preload(["numpy", "cv2", "rcmcal.vision.parallel"])
    return ctx


def _picklable(job: _Job) -> bool:
    try:
        pickle.dumps(job)
    except Exception:  # noqa: BLE001 - any object pickle refuses: measured in threads
        return False
    return True


def _map_runs(job: _Job, runs: list[list[Path]], workers: int) -> Iterator[list[FileResult]]:
    """Each run's results, in order: in worker processes (the job pickled once per worker),
    else (no fork server, or a segmenter that cannot be pickled) in threads."""
    ctx = _process_context()
    if ctx is not None and _picklable(job):
        with ProcessPoolExecutor(
            workers, mp_context=ctx, initializer=_start_worker, initargs=(job,)
        ) as pool:
            yield from pool.map(_observe_run, runs)
        return
    with ThreadPoolExecutor(workers) as threads:
        yield from threads.map(functools.partial(_observe_list, job), runs)


def observe_files(
    paths: list[Path],
    segmenter: Segmenter,
    lens: Any,
    size: tuple[int, int] | None,
    workers: int,
    follow: bool = True,
    on_frame: FrameCallback | None = None,
) -> list[FileResult]:
    """Every file decoded and measured, in file order, in ``workers`` processes.

    ``size``: (width, height) the frames must have (the camera file's; others are not
    observed); ``follow``: follow the needle within each run of frames; ``on_frame``: called
    per frame, in order, as the results come in.
    """
    job = _Job(segmenter, lens, size, follow)
    total = len(paths)
    results: list[FileResult] = []
    if workers <= 1 or total <= 1:  # one worker: no runs, no handoff, no thread
        runs: Iterator[list[FileResult]] = ([r] for r in _observe_each(job, paths))
    else:
        runs = _map_runs(job, _runs(paths, workers), workers)
    for run in runs:
        for item in run:
            results.append(item)
            if on_frame is not None:
                on_frame(len(results), total)
    return results


# -- frames in memory, in threads --------------------------------------------------------------


class FollowerLanes:
    """Observations of frames given one by one, in order, from ``workers`` lanes: frame ``i``
    is measured by lane ``i mod workers`` (one thread and, with ``follow``, one
    :class:`NeedleFollower` each), at most two frames per lane in flight."""

    def __init__(self, segmenter: Segmenter, lens: Any, follow: bool, workers: int) -> None:
        self.observations: list[FrameObservation] = []
        self._seg, self._lens = segmenter, lens
        follow = follow and _followable(segmenter)
        self._workers = max(1, workers)
        self._followers = [
            NeedleFollower(segmenter, lens) if follow else None for _ in range(self._workers)
        ]
        self._lanes: list[ThreadPoolExecutor] = []
        self._pending: deque[Future] = deque()
        self._count = 0

    def _observe(self, lane: int, image: np.ndarray) -> FrameObservation:
        follower = self._followers[lane]
        if follower is not None:
            return follower.observe(image)
        return segment_and_observe(image, self._seg, self._lens)

    def add(self, image: np.ndarray) -> None:
        """Observe one frame (in its lane's thread when there are several)."""
        lane = self._count % self._workers
        self._count += 1
        if self._workers == 1:
            self.observations.append(self._observe(0, image))
            return
        if not self._lanes:
            self._lanes = [ThreadPoolExecutor(1) for _ in range(self._workers)]
        self._pending.append(self._lanes[lane].submit(self._observe, lane, image))
        while len(self._pending) >= 2 * self._workers:
            self.observations.append(self._pending.popleft().result())

    def finish(self) -> list[FrameObservation]:
        """Every frame's observation, in order."""
        while self._pending:
            self.observations.append(self._pending.popleft().result())
        self.close()
        return self.observations

    def close(self) -> None:
        """Stop the lanes' threads (frames still waiting are dropped)."""
        lanes, self._lanes = self._lanes, []
        for pool in lanes:
            pool.shutdown(wait=True, cancel_futures=True)
