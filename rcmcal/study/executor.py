"""Runs study samples on Dask: an embedded ``LocalCluster`` or an existing scheduler.

Samples go out in small chunks (one task each); at most :data:`IN_FLIGHT_PER_WORKER` chunks
per worker are submitted at a time and each finished chunk's rows go to the caller at once, so
the client's memory stays flat however many samples the study has, and a killed study loses
only the chunks in flight. The only module of rcmcal that imports dask.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Iterable, Iterator, Sequence
from typing import Any

from rcmcal.errors import RcmcalError

#: Chunks submitted per worker before the first one returns.
IN_FLIGHT_PER_WORKER = 3
#: Most samples in one task.
MAX_CHUNK = 8
#: Seconds to wait for an external scheduler before giving up.
CONNECT_TIMEOUT_S = 5.0


def _import_distributed():  # noqa: ANN202
    try:
        import distributed
    except ImportError:
        raise RcmcalError(
            "rcmcal study needs dask.distributed: pip install 'rcmcal[study]'"
        ) from None
    for name in ("distributed", "tornado", "asyncio"):
        logging.getLogger(name).setLevel(logging.CRITICAL)
    return distributed


def _client_class(distributed):  # noqa: ANN001, ANN202
    class QuietClient(distributed.Client):
        """A Client whose failed start leaves nothing to close (no 10 s wait at exit)."""

        def __init__(self, *args, **kwargs):  # noqa: ANN002, ANN003
            try:
                super().__init__(*args, **kwargs)
            except BaseException:
                self.status = "closed"
                raise

    return QuietClient


def probe_scheduler(address: str, timeout_s: float = CONNECT_TIMEOUT_S) -> None:
    """Fail fast, naming ``address``, when no scheduler can listen there: a malformed address
    or a TCP port that refuses or does not answer within ``timeout_s`` (s). No dask import."""
    import socket

    scheme, _, rest = address.rpartition("://")
    if scheme in ("inproc", "ucx", "ws", "wss"):
        return  # other Dask transports: the client's own timeout applies
    host, _, port_text = rest.rpartition(":")
    if scheme not in ("", "tcp", "tls") or not host or not port_text.isdigit():
        raise RcmcalError(f"cannot reach the Dask scheduler at {address}: expected tcp://HOST:PORT")
    try:
        with socket.create_connection((host.strip("[]"), int(port_text)), timeout=timeout_s):
            pass
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        raise RcmcalError(
            f"cannot reach the Dask scheduler at {address} ({reason}); start it or check the "
            "address"
        ) from None


class Executor:
    """A Dask client on an embedded cluster (``workers`` processes, one thread each) or on
    the scheduler at ``address``. Use as a context manager."""

    def __init__(
        self,
        workers: int = 1,
        address: str | None = None,
        processes: bool | None = None,
        timeout_s: float = CONNECT_TIMEOUT_S,
    ) -> None:
        distributed = _import_distributed()
        self.address = address
        self.cluster = None
        if address:
            probe_scheduler(address, timeout_s)
            try:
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
            self.cluster = distributed.LocalCluster(
                n_workers=workers,
                threads_per_worker=1,
                processes=workers > 1 if processes is None else processes,
                dashboard_address=":0",
                silence_logs=logging.CRITICAL,
            )
            self.client = distributed.Client(self.cluster, set_as_default=False)

    def workers(self) -> int:
        return max(1, len(self.client.scheduler_info().get("workers", {})))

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
        """Yield ``function(config, chunk_of_seeds)`` results as they finish (any order)."""
        distributed = _import_distributed()
        workers = self.workers()
        size = chunk or max(1, min(MAX_CHUNK, math.ceil(len(seeds) / (workers * 4))))
        chunks: Iterable[list[int]] = (
            list(seeds[i : i + size]) for i in range(0, len(seeds), size)
        )
        chunks = iter(chunks)
        [shared] = self.client.scatter([config], broadcast=True, hash=False)
        queue = distributed.as_completed(loop=self.client.loop)
        for _ in range(workers * IN_FLIGHT_PER_WORKER):
            part = next(chunks, None)
            if part is None:
                break
            queue.add(self.client.submit(function, shared, part, pure=False))
        for future in queue:
            rows = future.result()
            future.release()
            part = next(chunks, None)
            if part is not None:
                queue.add(self.client.submit(function, shared, part, pure=False))
            yield rows
