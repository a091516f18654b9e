"""Where a run's items go when the user names no place: this process, or an embedded cluster.

With none of ``--workers``, ``--scheduler`` and ``$DASK_SCHEDULER_ADDRESS``, ``batch`` and
``sweep`` start in this process and measure themselves: the shared values (a scene's plans),
the first item, the second. An embedded cluster of ``W`` workers (one per core) would then
finish the ``R`` items left sooner only when

    S + P + F + R t / W  <  R t,

with S its start (:data:`WORKER_START_S`: spawning the workers, which import torch, Pyro and
MuJoCo), P the shared values' time and F the first item's (a worker computes the shared values
again, and pays the first-call costs the first item paid here), and t the second item's time.
When it would, the rest goes to the cluster; otherwise it runs here too, and one line says so
(an :class:`InProcess` warning, which the command prints as ``warning: ...`` once the run is
done). A machine with one core (W = 1) always runs here. On the 2-core development machine the
timed reach has P about 2.5-4 s and t about 0.15-0.2 s, so a cluster pays off from about 80-100
recordings; a batch of a few tens runs in this process (benchmarks/RESULTS.md, "batch on about
24 recordings"). ``--workers N`` (N >= 1) always uses the cluster, ``--workers 0`` never.

W counts only the cores other processes leave idle (:func:`idle_workers`: the cores less the
one-minute load average beyond this process's own one). The rule assumes a worker gets a core
to itself; on a machine that other jobs keep busy it does not, and a cluster there ran 1.8x
slower than this process on 24 timed reaches (benchmarks/RESULTS.md, same section).
"""

from __future__ import annotations

import os
import time
import warnings
from collections.abc import Callable, Sequence

__all__ = ["WORKER_START_S", "InProcess", "decides_itself", "cluster_pays_off", "idle_workers", "map_placed"]


class InProcess(UserWarning):
    """The note that a run chose this process: a warning, so that the ``ppl-ige`` command holds it
    and prints it as one ``warning:`` line once the run has succeeded (a refused input still
    answers with one ``error:`` line only)."""

WORKER_START_S = 2.5
"""Seconds an embedded cluster takes to start: 1.96-2.47 s for 1 and 2 workers on the quiet 2-core
development machine (benchmarks/RESULTS.md, "Beyond one machine"); more on a loaded one, where the
rule then leans toward this process, which is the side to err on."""


def decides_itself(args) -> bool:
    """Whether a run places its items itself: no ``--workers``, ``--scheduler`` or scheduler in the
    environment (:data:`ppl_ige.parallel.SCHEDULER_ENV`)."""
    from ppl_ige.parallel import SCHEDULER_ENV

    return args.workers is None and not args.scheduler and not os.environ.get(SCHEDULER_ENV)


def cluster_pays_off(rest: int, item_s: float, overhead_s: float, workers: int,
                     start_s: float = WORKER_START_S) -> bool:
    """Whether ``workers`` workers finish ``rest`` items of ``item_s`` seconds sooner than this
    process, when the cluster first pays ``start_s`` plus ``overhead_s`` (the shared values and the
    first item's first-call costs, again on a worker): ``start_s + overhead_s + rest * item_s /
    workers < rest * item_s`` (module docstring)."""
    if workers < 2 or rest <= 0:
        return False
    return start_s + overhead_s + rest * item_s / workers < rest * item_s


def idle_workers(cores: int, load: float | None) -> int:
    """The workers that would each get a core: ``cores`` less the other processes' share of the
    one-minute load average (``load - 1``, this process being the one), rounded down, and not
    above ``cores``; ``cores`` itself where the load is unknown (``None``: no load average on this
    system).

    :raises ValueError: ``cores < 1`` or a negative or non-finite load.
    """
    if cores < 1:
        raise ValueError(f"idle_workers: needs at least one core, got {cores}")
    if load is None:
        return cores
    if not (load >= 0 and load != float("inf")):
        raise ValueError(f"idle_workers: the load average must be a finite number >= 0, got {load}")
    return max(0, min(cores, int(cores - max(0.0, load - 1.0))))


def _load() -> float | None:
    """The one-minute load average, or None where the system has none (Windows)."""
    try:
        return os.getloadavg()[0]
    except (AttributeError, OSError):
        return None


def _cores() -> int:
    """The workers an embedded cluster would start: one per core this process may use."""
    from ppl_ige.parallel import available_cores

    return available_cores()


def _resolved(items: Sequence[tuple]) -> tuple[list[tuple], float]:
    """``items`` with each :class:`~ppl_ige.parallel.Shared` argument replaced by its value, computed
    once here, and the seconds that took. A shared value that fails stays a ``Shared``, so that
    :func:`~ppl_ige.parallel.map_items` gives each of its items the error, worded as always."""
    from ppl_ige.parallel import Shared
    from ppl_ige.threads import torch_threads

    values = {}
    t0 = time.perf_counter()
    for it in items:
        for a in it:
            if isinstance(a, Shared) and a.token not in values:
                try:
                    with torch_threads(1):
                        values[a.token] = a.compute()
                except Exception:
                    values[a.token] = a
    seconds = time.perf_counter() - t0
    return [tuple(values[a.token] if isinstance(a, Shared) else a for a in it) for it in items], seconds


def map_placed(work: Callable, items: Sequence[tuple], keys: Sequence[str], *, stack, seed: int, kwargs: dict,
               on_result: Callable, desc: str, chunk: int, command: str):
    """Run ``items`` (each an argument tuple) here or on an embedded cluster (module docstring);
    the client of the cluster chosen (entered on ``stack``), or None for this process.

    :param stack: the run's ``ExitStack``: a cluster started here closes with it.
    :param command: the command's name, for the line on stderr.
    """
    from ppl_ige.parallel import connect, map_items

    here, shared_s = _resolved(items)
    times = []
    for i in range(min(2, len(items))):
        t0 = time.perf_counter()
        map_items(work, [here[i]], keys=[keys[i]], seed=seed, kwargs=kwargs, on_result=on_result,
                  progress=False, desc=desc)
        times.append(time.perf_counter() - t0)
    rest, cores, load = len(items) - len(times), _cores(), _load()
    workers = idle_workers(cores, load)
    if cluster_pays_off(rest, times[-1] if times else 0.0, shared_s + (times[0] if times else 0.0), workers):
        client = stack.enter_context(connect(None, workers))
        map_items(work, items[2:], keys=keys[2:], seed=seed, client=client, kwargs=kwargs,
                  on_result=on_result, progress=None, desc=desc, chunk=chunk)
        return client
    busy = f"other processes keep its cores busy (load average {load:.1f} on {cores} cores)"
    why = ("this machine has one core" if cores < 2 else busy if workers < 2 else
           f"too little work for {workers} workers to pay off their start")
    item = f" and an item {times[-1]:.2f} s" if times else ""
    warnings.warn(f"{command}: {len(items)} {desc} run in this process (the shared values took "
                  f"{shared_s:.1f} s{item}: {why}; --workers N to use them)", InProcess, stacklevel=2)
    if rest:
        map_items(work, here[2:], keys=keys[2:], seed=seed, kwargs=kwargs, on_result=on_result,
                  progress=None, desc=desc)
    return None
