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
    cluster = LocalCluster(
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
    client = Client(cluster)
    try:
        yield client
    finally:
        client.close()
        cluster.close()
