"""Map a model's work over items, in this process or on a Dask cluster, with the same results.

``map_items(work, items, keys=..., seed=..., client=...)`` calls
``work(*item, seed=item_seed(seed, key))`` for every item and returns the results in input
order. An item's arguments may be :class:`Shared` values: what every item of a scene needs
(its plans, policy tables) is computed once per run, as one task on the cluster whose
result Dask moves to the workers that need it (and recomputes from its description if the
worker holding it dies), never once per item. An exception in an item is that item's
result (:attr:`ItemResult.error`); the other items still run. A worker that dies has its
items rerun on another by the Dask scheduler (``distributed.scheduler.allowed-failures``
times), so the results are complete and equal the serial run's.
"""

from __future__ import annotations

import dataclasses
import functools
import uuid
from collections.abc import Callable, Sequence
from typing import Any

from tqdm.auto import tqdm

from ppl_ige.handlers.fingerprint import fingerprint

from .seeds import item_seed

__all__ = ["Shared", "ItemResult", "map_items"]


class Shared:
    """``fn(*args)``, computed once per run and passed to every item whose arguments name it.

    Two ``Shared`` of the same function on equal arguments are one value (their
    :attr:`token` is the fingerprint ``ige.handlers.cache`` keys by). ``fn`` must be a
    module-level function and ``args`` plain values (a scene's dict, a path), so a worker
    can compute it from its description.
    """

    def __init__(self, fn: Callable, *args):
        self.fn, self.args = fn, args
        self.token = fingerprint((fn, args))

    def compute(self):
        """``fn(*args)``, in this process."""
        return self.fn(*self.args)

    def __repr__(self) -> str:
        return f"Shared({getattr(self.fn, '__qualname__', self.fn)}, token={self.token[:12]})"


@dataclasses.dataclass(frozen=True)
class ItemResult:
    """One item's outcome: its ``key``, the ``seed`` it ran with, and ``value`` or ``error``
    (``"ExceptionType: message"``, None when it succeeded)."""

    key: str
    seed: int
    value: Any = None
    error: str | None = None

    @property
    def ok(self) -> bool:
        """Whether the item ran without an error."""
        return self.error is None


def _one_line(e: BaseException) -> str:
    text = str(e).strip().splitlines()
    return f"{type(e).__name__}: {text[0] if text else ''}".rstrip(": ")


def run_item(work: Callable, key: str, seed: int, args: Sequence, kwargs: dict) -> ItemResult:
    """``work(*args, seed=seed, **kwargs)`` as an :class:`ItemResult`, with one torch thread
    (a worker process per core fills the machine)."""
    from ppl_ige.threads import torch_threads

    try:
        with torch_threads(1):
            return ItemResult(key, seed, work(*args, seed=seed, **kwargs))
    except Exception as e:
        return ItemResult(key, seed, error=_one_line(e))


def _check(items, keys) -> tuple[list[tuple], list[str]]:
    items = [tuple(it) if isinstance(it, (tuple, list)) else (it,) for it in items]
    keys = list(keys)
    if len(keys) != len(items):
        raise ValueError(f"map_items: {len(items)} items but {len(keys)} keys")
    bad = [k for k in keys if not isinstance(k, str)]
    if bad:
        raise ValueError(f"map_items: keys must be strings, got {bad[0]!r}")
    seen = set()
    for k in keys:
        if k in seen:
            raise ValueError(f"map_items: the key {k!r} names two items (keys name items and seed them)")
        seen.add(k)
    return items, keys


def _shared_of(items) -> dict:
    return {a.token: a for it in items for a in it if isinstance(a, Shared)}


def map_items(work: Callable, items: Sequence, *, keys: Sequence[str], seed: int = 0, client=None,
              kwargs: dict | None = None, on_result: Callable[[ItemResult], None] | None = None,
              progress: bool | None = None, desc: str = "items", chunk: int = 1) -> list[ItemResult]:
    """Run ``work`` on every item; the results in input order.

    :param work: a module-level function ``work(*item, seed=..., **kwargs)``.
    :param items: each an argument tuple (or one argument); :class:`Shared` arguments are
        computed once per run and replaced by their value.
    :param keys: a unique string per item: it names the item's result and derives its seed,
        ``item_seed(seed, key)`` (never from the order of completion).
    :param seed: the run's seed.
    :param client: a ``dask.distributed.Client`` (:func:`~.cluster.connect`), or None to run
        in this process, in order.
    :param kwargs: keywords passed to every call.
    :param on_result: called with each :class:`ItemResult` as it arrives (in completion order),
        e.g. to write it out at once.
    :param progress: a progress bar (None: on a terminal only).
    :param chunk: items per Dask task (consecutive items; their results still arrive one by one
        when the task ends). Dask costs milliseconds a task (about 2.4 on a 2-core machine), so
        short items want chunks (benchmarks/RESULTS.md, "Beyond one machine").
    :returns: one :class:`ItemResult` per item, in the order of ``items``.
    :raises ValueError: keys not unique strings, or not one per item; ``chunk`` < 1.
    """
    items, keys = _check(items, keys)
    if isinstance(chunk, bool) or int(chunk) != chunk or chunk < 1:
        raise ValueError(f"map_items: chunk must be an integer >= 1, got {chunk!r}")
    kwargs = dict(kwargs or {})
    seeds = [item_seed(seed, k) for k in keys]
    results: list[ItemResult | None] = [None] * len(items)
    bar = tqdm(total=len(items), desc=desc, disable=(not progress) if progress is not None else None,
               leave=False)

    def arrived(i: int, r: ItemResult) -> None:
        results[i] = r
        if on_result is not None:
            on_result(r)
        bar.update()

    try:
        if client is None:
            _map_here(work, items, keys, seeds, kwargs, arrived)
        else:
            _map_on_cluster(client, work, items, keys, seeds, kwargs, arrived, int(chunk))
    finally:
        bar.close()
    return results


def _map_here(work, items, keys, seeds, kwargs, arrived) -> None:
    values, failures = {}, {}
    for i, (item, key, s) in enumerate(zip(items, keys, seeds)):
        args = []
        for a in item:
            if isinstance(a, Shared) and a.token not in values and a.token not in failures:
                try:
                    values[a.token] = a.compute()
                except Exception as e:
                    failures[a.token] = f"shared value {a!r} failed: {_one_line(e)}"
            args.append(values.get(a.token) if isinstance(a, Shared) else a)
        failed = [failures[a.token] for a in item if isinstance(a, Shared) and a.token in failures]
        arrived(i, ItemResult(key, s, error=failed[0]) if failed else run_item(work, key, s, args, kwargs))


def _map_on_cluster(client, work, items, keys, seeds, kwargs, arrived, chunk: int) -> None:
    from distributed import as_completed

    run = uuid.uuid4().hex[:16]          # this run's tasks: another run on the same scheduler has its own
    shared = {t: client.submit(_compute_shared, a.fn, a.args, key=f"ppl-ige-shared-{run}-{t}", pure=False)
              for t, a in _shared_of(items).items()}
    chunks = [range(start, min(start + chunk, len(items))) for start in range(0, len(items), chunk)]
    jobs = [[(keys[i], seeds[i], [shared[a.token] if isinstance(a, Shared) else a for a in items[i]])
             for i in at] for at in chunks]
    task = functools.partial(run_chunk, work, kwargs=kwargs)
    submitted = client.map(task, jobs, pure=False, key=[f"ppl-ige-items-{run}-{at[0]}" for at in chunks])
    futures = {f.key: (at, f) for at, f in zip(chunks, submitted)}
    for batch in as_completed(submitted).batches():          # not with_results: dask/distributed#7331 hangs
        finished = [f for f in batch if f.status == "finished"]
        values = dict(zip([f.key for f in finished], client.gather(finished))) if finished else {}
        for f in batch:
            at, _ = futures[f.key]
            if f.key in values:
                done = values[f.key]
            else:
                failure = _exception_of(f)
                done = [ItemResult(keys[i], seeds[i], error=_cluster_error(failure, items[i], shared))
                        for i in at]
            for i, r in zip(at, done):
                arrived(i, r)
            f.release()
    for f in shared.values():
        f.release()


def _exception_of(future) -> BaseException:
    """The exception a failed (or cancelled) future holds."""
    try:
        return future.exception()
    except (KeyboardInterrupt, SystemExit):
        raise
    except BaseException as e:                                # a cancelled future raises its reason
        return e


def _cluster_error(e: BaseException, item, shared: dict) -> str:
    """An item's error on the cluster: a failed :class:`Shared` argument's, worded as the serial
    run words it, else the task's (a worker that died too often, a cancelled task)."""
    for a in item:
        if isinstance(a, Shared) and shared[a.token].status == "error":
            return f"shared value {a!r} failed: {_one_line(shared[a.token].exception())}"
    return _one_line(e)


def run_chunk(work: Callable, jobs: Sequence, kwargs: dict | None = None) -> list[ItemResult]:
    """:func:`run_item` on each ``(key, seed, args)`` of a chunk, in order."""
    return [run_item(work, key, seed, args, kwargs or {}) for key, seed, args in jobs]


def _compute_shared(fn, args):
    from ppl_ige.threads import torch_threads

    with torch_threads(1):
        return fn(*args)
