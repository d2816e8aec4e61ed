"""Where the work runs: a Dask ``LocalCluster`` on this machine, or an existing cluster.

The embedded default starts one single-threaded worker process per core (numba
inside each worker runs one thread: the parallelism is across chunks), on
loopback, without a dashboard.  ``scheduler="tcp://HOST:PORT"`` connects to a
running ``dask.distributed`` scheduler instead and sends it the same work.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from typing import Any

from flightlog.errors import FlightlogError

WORKER_ENV = {"NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


class BackendError(FlightlogError):
    """The Dask scheduler could not be reached or started."""

    def __init__(self, where: str, reason: str) -> None:
        super().__init__(f"scheduler {where}: {reason}")


@contextlib.contextmanager
def dask_client(scheduler: str | None = None, workers: int | None = None) -> Iterator[Any]:
    """A ``distributed.Client``: connected to ``scheduler``, or to a fresh local cluster."""
    from distributed import Client, LocalCluster

    if scheduler:
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError) as err:
            raise BackendError(scheduler, f"cannot connect ({err})") from err
        try:
            yield client
        finally:
            client.close()
        return
    n = workers or os.cpu_count() or 1
    cluster = _local_cluster(LocalCluster, n)
    client = Client(cluster)
    try:
        yield client
    finally:
        client.close()
        cluster.close()


def _local_cluster(local_cluster: Any, n: int) -> Any:
    """``n`` one-thread worker processes on loopback, their thread counts pinned to 1.

    :data:`WORKER_ENV` is set before each worker process is spawned
    (``distributed.nanny.pre-spawn-environ``): numba reads ``NUMBA_NUM_THREADS`` when
    it is imported, which a spawned worker does before a Nanny's ``env`` reaches it, and
    re-reads it at every compilation, where a value that changed after its threads were
    launched is an error ("Cannot set NUMBA_NUM_THREADS to a different value", seen when
    a cached kernel ran before another one compiled).  Distributed sets those variables
    in this process to spawn; they are put back afterwards, so this process's own numba
    keeps the count it started with.
    """
    import dask

    saved = {k: os.environ.get(k) for k in WORKER_ENV}
    try:
        with dask.config.set({"distributed.nanny.pre-spawn-environ": dict(WORKER_ENV)}):
            return local_cluster(
                n_workers=n,
                threads_per_worker=1,
                processes=True,
                host="127.0.0.1",
                # A free port on loopback: ``None`` means distributed's default 8787, which a
                # second sweep (or any other Dask user) on the machine already holds.
                dashboard_address="127.0.0.1:0",
                silence_logs=40,
                env=dict(WORKER_ENV),
            )
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
