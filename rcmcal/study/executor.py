"""Runs study samples on Dask: an embedded ``LocalCluster`` or an existing scheduler.

Samples go out in chunks (one task each) sized to last about :data:`TASK_S` on a worker,
from the time the chunks before took there, and never more than a share of what is left
(guided scheduling: the last chunks are small, so the workers finish together). At most
:data:`IN_FLIGHT_PER_WORKER` chunks per worker are submitted at a time and each finished
chunk's rows go to the caller at once, so the client's memory stays flat however many samples
the study has, and a killed study loses only the chunks in flight (a few seconds of work per
worker). Dask costs about 10 ms of the client's CPU (scheduler and client, which share the
cores with the workers) and 3-5 ms of a worker's per task whatever its size, so chunks of a
fixed handful of fast samples spent 1-2 ms of every ~55 ms sample on Dask. The only module of
rcmcal that imports dask.

The embedded cluster is ``workers`` single-threaded worker *processes* (one GIL each; Dask's
nanny starts them with ``OMP_NUM_THREADS``, ``MKL_NUM_THREADS`` and ``OPENBLAS_NUM_THREADS``
at 1, so K workers use K cores), with Dask's own sampling off (:data:`QUIET`): the worker's
statistical profiler samples every thread's stack every 10 ms, which a CPU-bound study pays
for on the same cores.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable, Iterator, Sequence
from types import ModuleType
from typing import TYPE_CHECKING, Any

from rcmcal.errors import RcmcalError

if TYPE_CHECKING:
    from distributed import Client

#: Chunks submitted per worker before the first one returns: one running, one waiting.
IN_FLIGHT_PER_WORKER = 2
#: Most samples in one task (bounds the rows a chunk holds, and what a kill loses).
MAX_CHUNK = 64
#: Samples in each worker's first chunks, before any has been timed.
FIRST_CHUNK = 2
#: CPU seconds of a worker a chunk aims at (Dask's per-task cost: about 1.5 % of it).
TASK_S = 1.0
#: A chunk holds at most the samples left over this many per worker (the tail's balance).
GUIDE = 3
#: Seconds to wait for an external scheduler before giving up.
CONNECT_TIMEOUT_S = 5.0
#: Dask settings of the client: its message streams keep the last 1,000 messages sent (about
#: 4 KB a task), 2,000 chunks' worth of memory for debugging; 20 here.
CLIENT = {"distributed.admin.low-level-log-length": 20}
#: ... and of the embedded cluster: no per-thread profiler, GIL monitor or 20 ms event-loop
#: tick; resource monitors at 1-5 s instead of 0.1-0.5 s.
QUIET = {
    **CLIENT,
    "distributed.worker.profile.enabled": False,
    "distributed.admin.system-monitor.gil.enabled": False,
    "distributed.admin.system-monitor.interval": "5s",
    "distributed.admin.tick.interval": "1s",
    "distributed.worker.memory.monitor-interval": "1s",
}


def _import_distributed() -> ModuleType:
    try:
        import distributed
    except ImportError:
        raise RcmcalError(
            "rcmcal study needs dask.distributed: pip install 'rcmcal[study]'"
        ) from None
    for name in ("distributed", "tornado", "asyncio"):
        logging.getLogger(name).setLevel(logging.CRITICAL)
    _quiet_cluster_exit()
    return distributed


def _quiet_cluster_exit() -> None:
    """distributed closes its clusters at exit; one interrupted while it started (Ctrl-C in
    its first seconds) fails that close with a traceback after ``rcmcal: interrupted``. The
    close is run as before, its failure kept off stderr (the workers are daemonic processes:
    they end with this one)."""
    import atexit

    from distributed.deploy import spec

    close = getattr(spec, "close_clusters", None)
    if close is None or getattr(close, "_rcmcal_quiet", False):
        return

    def quiet() -> None:
        try:
            close()
        except BaseException:  # noqa: BLE001, S110 - at exit, after the run's own line
            pass

    quiet._rcmcal_quiet = True  # type: ignore[attr-defined]
    atexit.unregister(close)
    atexit.register(quiet)
    spec.close_clusters = quiet


def _client_class(distributed: ModuleType) -> type[Client]:
    class QuietClient(distributed.Client):
        """A Client whose failed start leaves nothing to close (no 10 s wait at exit)."""

        def __init__(self, *args: Any, **kwargs: Any) -> None:
            try:
                super().__init__(*args, **kwargs)
            except BaseException:
                self.status = "closed"
                raise

    return QuietClient


#: Most bytes of a Dask scheduler's greeting (its handshake is under 100 bytes).
MAX_GREETING = 65536


def probe_scheduler(address: str, timeout_s: float = CONNECT_TIMEOUT_S) -> None:
    """Fail fast, naming ``address``, when no Dask scheduler listens there: a malformed
    address, a TCP port that refuses or does not answer within ``timeout_s`` (s), or one that
    answers but not with Dask's handshake (an HTTP server, say: the client would wait for over
    a minute). No dask import.

    A Dask scheduler greets each new ``tcp://`` connection first: 8 bytes (little-endian) of
    frame length, then a msgpack frame naming ``compression``, ``python`` and
    ``pickle-protocol``. Over ``tls://`` only the TCP connection is checked.
    """
    import socket

    scheme, _, rest = address.rpartition("://")
    if scheme in ("inproc", "ucx", "ws", "wss"):
        return  # other Dask transports: the client's own timeout applies
    host, _, port_text = rest.rpartition(":")
    if scheme not in ("", "tcp", "tls") or not host or not port_text.isdigit():
        raise RcmcalError(f"cannot reach the Dask scheduler at {address}: expected tcp://HOST:PORT")
    try:
        with socket.create_connection((host.strip("[]"), int(port_text)), timeout=timeout_s) as s:
            greeting = b"" if scheme == "tls" else _greeting(s, time.monotonic() + timeout_s)
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        raise RcmcalError(
            f"cannot reach the Dask scheduler at {address} ({reason}); start it or check the "
            "address"
        ) from None
    if scheme != "tls" and b"pickle-protocol" not in greeting:
        raise RcmcalError(
            f"{address} answers, but not as a Dask scheduler (no Dask handshake within "
            f"{timeout_s:g} s); is it the scheduler's address (tcp://HOST:8786), not its "
            "dashboard's?"
        )


def _greeting(sock: Any, deadline: float) -> bytes:
    """The first message a Dask server sends on ``sock`` (b"" when it sends none, or not in
    Dask's framing, before ``deadline``, a :func:`time.monotonic` time in s)."""
    header = _receive(sock, 8, deadline)
    if len(header) < 8:
        return b""
    length = int.from_bytes(header, "little")
    if not 0 < length <= MAX_GREETING:
        return b""
    return _receive(sock, length, deadline)


def _receive(sock: Any, size: int, deadline: float) -> bytes:
    """Up to ``size`` bytes from ``sock``, fewer when it closes or ``deadline`` passes."""

    data = b""
    while len(data) < size:
        left = deadline - time.monotonic()
        if left <= 0:
            break
        sock.settimeout(left)
        try:
            chunk = sock.recv(size - len(data))
        except TimeoutError:
            break
        if not chunk:
            break
        data += chunk
    return data


class Executor:
    """A Dask client on an embedded cluster (``workers`` processes, one thread each; threads
    of this process with ``processes=False``) or on the scheduler at ``address``. Use as a
    context manager. ``startup_s``: seconds the cluster and client took to start."""

    def __init__(
        self,
        workers: int = 1,
        address: str | None = None,
        processes: bool = True,
        timeout_s: float = CONNECT_TIMEOUT_S,
    ) -> None:
        distributed = _import_distributed()
        import dask

        started = time.perf_counter()
        self.address = address
        self.cluster = None
        if address:
            probe_scheduler(address, timeout_s)
            try:
                with dask.config.set(CLIENT):
                    self.client = _client_class(distributed)(
                        address, timeout=f"{timeout_s}s", set_as_default=False
                    )
            except Exception as exc:  # noqa: BLE001 - whatever answers there is no scheduler
                reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
                raise RcmcalError(
                    f"cannot reach the Dask scheduler at {address} ({reason[:120]}); "
                    "is a Dask scheduler listening there?"
                ) from None
        else:
            with dask.config.set(QUIET):  # the nanny hands it on to its worker process
                self.cluster = distributed.LocalCluster(
                    n_workers=workers,
                    threads_per_worker=1,
                    processes=processes,
                    dashboard_address=":0",
                    silence_logs=logging.CRITICAL,
                )
                self.client = distributed.Client(self.cluster, set_as_default=False)
        self.startup_s = time.perf_counter() - started
        self.warm_up_s = 0.0

    def workers(self) -> int:
        return max(1, len(self.client.scheduler_info().get("workers", {})))

    def warm_up(self, function: Callable[..., Any], *args: Any) -> dict[str, Any]:
        """Run ``function(*args)`` once on every worker, all at once (the per-process fixed
        costs: imports, the study's context, its first maneuvers); {worker: result}. Its wall
        time goes to ``warm_up_s`` (s). A worker that joins later warms on its first chunk."""
        started = time.perf_counter()
        try:
            return self.client.run(function, *args)
        finally:
            self.warm_up_s += time.perf_counter() - started

    def __enter__(self) -> Executor:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def close(self) -> None:
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()

    def map_chunks(
        self,
        function: Callable[[Any, list[int]], list[dict]],
        config: Any,
        seeds: Sequence[int],
        chunk: int | None = None,
    ) -> Iterator[list[dict]]:
        """Yield ``function(config, chunk_of_seeds)`` results as they finish (any order);
        ``chunk``: a fixed size, else :class:`ChunkSizer`'s."""
        distributed = _import_distributed()
        workers = self.workers()
        sizer = ChunkSizer(len(seeds), workers, fixed=chunk)
        [shared] = self.client.scatter([config], broadcast=True, hash=False)
        queue = distributed.as_completed(loop=self.client.loop)
        position = 0

        def submit() -> None:
            nonlocal position
            size = sizer.next_size()
            part = list(seeds[position : position + size])
            position += len(part)
            queue.add(self.client.submit(timed_call, function, shared, part, pure=False))

        for _ in range(workers * IN_FLIGHT_PER_WORKER):
            if position >= len(seeds):
                break
            submit()
        for future in queue:
            rows, seconds = future.result()
            future.release()
            sizer.finished(len(rows), seconds)
            if position < len(seeds):
                submit()
            yield rows


def timed_call(
    function: Callable[[Any, list[int]], list[dict]], config: Any, part: list[int]
) -> tuple[list[dict], float]:
    """``function(config, part)`` and the CPU seconds it took on the worker's thread (not the
    wall: the chunk's size should not shrink when other programs load the machine)."""
    started = time.thread_time()
    rows = function(config, part)
    return rows, time.thread_time() - started


class ChunkSizer:
    """Chunk sizes of ``total`` samples on ``workers`` workers: :data:`FIRST_CHUNK` until a
    chunk has been timed, then the samples one worker runs in :data:`TASK_S` (seconds per
    sample: a running mean, each chunk weighing half, so a slow first chunk, a worker's
    imports say, is soon forgotten), at most the samples left over :data:`GUIDE` per worker
    and :data:`MAX_CHUNK`, at least 1. ``fixed``: always that size."""

    def __init__(self, total: int, workers: int, fixed: int | None = None) -> None:
        self.left = total
        self.workers = max(1, workers)
        self.fixed = fixed
        self.per_sample_s: float | None = None

    def finished(self, samples: int, seconds: float) -> None:
        """A chunk of ``samples`` took ``seconds`` (CPU s) on its worker."""
        if samples <= 0:
            return
        latest = max(0.0, seconds) / samples
        old = self.per_sample_s
        self.per_sample_s = latest if old is None else 0.5 * (old + latest)

    def next_size(self) -> int:
        """The size of the next chunk (counted as submitted)."""
        if self.fixed:
            size = self.fixed
        else:
            size = FIRST_CHUNK
            if self.per_sample_s is not None:
                size = int(TASK_S / max(self.per_sample_s, 1e-9))
            share = math.ceil(self.left / (self.workers * GUIDE))
            size = max(1, min(size, share, MAX_CHUNK))
        size = max(1, min(size, self.left)) if self.left else 0
        self.left -= size
        return size
