"""Where the work runs: a Dask ``LocalCluster`` on this machine, or an existing cluster.

The embedded default starts one single-threaded worker process per core (numba
inside each worker runs one thread: the parallelism is across chunks), on
loopback, without a dashboard.  ``scheduler="tcp://HOST:PORT"`` connects to a
running ``dask.distributed`` scheduler instead and sends it the same work.

A worker's thread counts (:data:`WORKER_ENV`) are set in the worker only.  A spawned
worker runs the main script again before the Nanny's environment reaches it, so the
flightlog command's numba is imported there with the machine's thread count;
:func:`_numba_env_plugin` makes it re-read its configuration before any task runs (numba
re-reads ``NUMBA_*`` at every compilation, and a count that changed after its threads
were launched is an error).  Distributed also sets ``OMP_NUM_THREADS`` and others in
this process to spawn the workers (``distributed.nanny.pre-spawn-environ``); they are
put back once the workers have started and when the cluster closes.
"""

from __future__ import annotations

import contextlib
import os
import sys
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
    parent_env = dict(os.environ)
    try:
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
    finally:
        spawn_env = _restore_environ(parent_env)
    try:
        client = Client(cluster)
        try:
            client.register_plugin(_numba_env_plugin(), name="flightlog-numba-env")
            yield client
        finally:
            client.close()
    finally:
        cluster.close()
        _restore_environ(parent_env, spawn_env)  # a restarted worker sets them again


def _numba_env_plugin() -> Any:
    """A worker plugin: numba re-reads ``NUMBA_*`` once the worker's environment is set.

    It runs on every worker (a restarted one too) before its first task, when numba, if
    the main script imported it, has not launched its threads yet.  (The class is made
    here: distributed is imported only when a cluster is used.)
    """
    from distributed import WorkerPlugin

    class NumbaEnv(WorkerPlugin):  # type: ignore[misc]
        def setup(self, worker: Any) -> None:
            config = sys.modules.get("numba.core.config")
            if config is not None:
                config.reload_config()

    return NumbaEnv()


def _restore_environ(saved: dict[str, str], keys: set[str] | None = None) -> set[str]:
    """Put ``keys`` (default: those that differ) of this process's environment back to
    ``saved``, their values before distributed set them to spawn; returns the keys."""
    if keys is None:
        keys = {k for k in set(saved) | set(os.environ) if saved.get(k) != os.environ.get(k)}
    for key in keys:
        if key in saved:
            os.environ[key] = saved[key]
        else:
            os.environ.pop(key, None)
    return keys
