"""Which Dask cluster a run uses: an existing scheduler, or an embedded ``LocalCluster``.

``connect(scheduler=ADDRESS)`` (or the environment variable ``DASK_SCHEDULER_ADDRESS``)
joins a cluster someone started: ``dask scheduler`` and ``dask worker`` by hand, or
dask-jobqueue's ``SLURMCluster`` on a batch system (README, "Beyond one machine"). With
neither, ``connect()`` starts a ``LocalCluster`` on the loopback interface: worker
processes (one per core the process may use, or ``workers``), one thread each, no
dashboard, every socket on 127.0.0.1, torn down when the block ends.
"""

from __future__ import annotations

import logging
import os
from contextlib import contextmanager

__all__ = ["connect", "SCHEDULER_ENV", "available_cores", "describe"]

SCHEDULER_ENV = "DASK_SCHEDULER_ADDRESS"
"""The environment variable naming a scheduler to join when no address is given."""

CONNECT_TIMEOUT_S = 20.0
"""How long :func:`connect` waits for a named scheduler to answer."""

CLUSTER_CONFIG = {"distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None,
                  "distributed.worker.profile.enabled": False}
"""Dask settings of the embedded cluster (its nannies pass them to the workers).

Dask's nannies start workers with ``MALLOC_TRIM_THRESHOLD_=65536``, which also turns off
glibc's adaptive mmap threshold: every temporary array over 128 kB is then mapped and
unmapped afresh, and the BToM observer's filter ran at half speed (1.8 s of system time an
item against 0.1 s; benchmarks/RESULTS.md), so the variable is left unset. The statistical
profiler samples every thread's stack each 10 ms for the dashboard, which this cluster
does not serve."""

PRELOAD = "ppl_ige.parallel.worker_setup"
"""The module an embedded cluster's workers import as they start (torch, Pyro, MuJoCo)."""

WORKER_ENV = {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
"""Set in an embedded cluster's worker processes: one process per core already fills the
machine, so each keeps to one BLAS/OpenMP thread (torch reads OMP_NUM_THREADS at import)."""


def available_cores() -> int:
    """The cores this process may run on (its CPU affinity where the OS tells it)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


@contextmanager
def connect(scheduler: str | None = None, workers: int | None = None, timeout: float | None = None):
    """A ``dask.distributed.Client`` for the block.

    :param scheduler: a scheduler's address (``tcp://host:8786``); None: the environment's
        :data:`SCHEDULER_ENV`, else an embedded ``LocalCluster``.
    :param workers: worker processes of the embedded cluster (default :func:`available_cores`);
        not allowed with a scheduler (its workers are the cluster's).
    :param timeout: seconds to wait for a scheduler to answer (default :data:`CONNECT_TIMEOUT_S`).
    :raises ValueError: ``workers`` < 1, or given with a scheduler.
    :raises ConnectionError: the scheduler cannot be reached (one line, with its address).

    The embedded cluster starts its workers with ``spawn``, which imports the script that
    runs it again in each worker: a script must call this under ``if __name__ == "__main__":``
    (a notebook, and the ``ppl-ige`` command, need nothing).
    """
    import dask
    from distributed import Client, LocalCluster

    address = scheduler or os.environ.get(SCHEDULER_ENV) or None
    if workers is not None and (isinstance(workers, bool) or int(workers) != workers or workers < 1):
        raise ValueError(f"workers must be an integer >= 1, got {workers!r}")
    if address is not None:
        if workers is not None:
            where = "--scheduler" if scheduler else f"${SCHEDULER_ENV}"
            raise ValueError(f"workers applies to the embedded cluster; the scheduler named by {where} "
                             f"({address}) has its own workers")
        try:
            client = Client(address, timeout=CONNECT_TIMEOUT_S if timeout is None else timeout)
        except (OSError, TimeoutError) as e:
            raise ConnectionError(f"cannot reach the Dask scheduler at {address}: {e}") from None
        try:
            yield client
        finally:
            client.close()
        return
    n = available_cores() if workers is None else int(workers)
    loopback_http = {"dashboard": False, "dashboard_address": "127.0.0.1:0"}     # not 0.0.0.0:8787
    with dask.config.set(CLUSTER_CONFIG):
        with LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                          dashboard_address=None, scheduler_kwargs=loopback_http, silence_logs=logging.ERROR,
                          env=dict(WORKER_ENV), preload=[PRELOAD]) as cluster, Client(cluster) as client:
            yield client


def describe(client) -> dict:
    """``{"scheduler": address, "workers": n, "threads": total}`` of a client's cluster."""
    if client is None:
        return {"scheduler": None, "workers": 0, "threads": 1}
    info = client.scheduler_info(n_workers=-1)
    workers = info.get("workers", {})
    return {"scheduler": client.scheduler.address, "workers": len(workers),
            "threads": int(sum(w.get("nthreads", 1) for w in workers.values()))}
