"""What a body's computations scribble on: MjData workspaces and the thread pools.

A :class:`~ppl_ige.physics.world.Body` is constant; each body owns one :class:`Workspace`
(one ``MjData`` per thread, a few ``mujoco.batch.Batch`` sizes, the ``MjData`` of its
rollout threads), so one body can be shared across threads and plans (MuJoCo's
MjModel/MjData split; docs/architecture.md, State). The thread pools are a process-wide
resource, one per thread count, shared by every body.
"""

from __future__ import annotations

import threading
from concurrent.futures import ThreadPoolExecutor

import mujoco
import mujoco.batch
import mujoco.rollout

__all__ = ["Workspace", "finite_difference_pool", "rollout_pool"]

_POOLS: dict[int, ThreadPoolExecutor] = {}
_ROLLOUT_POOLS: dict[int, tuple] = {}
_POOLS_LOCK = threading.Lock()


def finite_difference_pool(threads: int) -> ThreadPoolExecutor:
    """:returns: the shared executor of ``threads`` threads for finite differences."""
    with _POOLS_LOCK:
        if threads not in _POOLS:
            _POOLS[threads] = ThreadPoolExecutor(max_workers=threads, thread_name_prefix="ppl_ige_fd")
        return _POOLS[threads]


def rollout_pool(threads: int):
    """:returns: a shared ``mujoco.rollout.Rollout`` thread pool of ``threads`` threads and its lock."""
    with _POOLS_LOCK:
        if threads not in _ROLLOUT_POOLS:
            _ROLLOUT_POOLS[threads] = (
                mujoco.rollout.Rollout(nthread=threads if threads > 1 else 0),
                threading.Lock(),
            )
        return _ROLLOUT_POOLS[threads]


class Workspace:
    """Mutable scratch space of one body: per-thread MjData, a Batch, a Rollout pool's MjData.

    :param model: the body's compiled model.
    """

    def __init__(self, model: mujoco.MjModel):
        self.model = model
        self.local = threading.local()
        self.lock = threading.Lock()
        self.batches: dict[tuple, mujoco.batch.Batch] = {}
        self.rollouts: dict[int, list] = {}

    def data(self) -> mujoco.MjData:
        """:returns: this thread's ``MjData``."""
        d = getattr(self.local, "data", None)
        if d is None:
            d = self.local.data = mujoco.MjData(self.model)
        return d

    def get_batch(self, nsim: int, nthread: int):
        """:returns: a ``mujoco.batch.Batch`` of exactly ``nsim`` simulations (a few sizes are kept)."""
        key = (nsim, nthread)
        b = self.batches.pop(key, None)
        if b is None:
            b = mujoco.batch.Batch(self.model, nsim, nthread)
        self.batches[key] = b  # most recently used last
        while len(self.batches) > 8:
            self.batches.pop(next(iter(self.batches)))
        return b

    def rollout_datas(self, nthread: int) -> list:
        """:returns: one MjData per rollout thread (``mujoco.rollout`` wants one per thread)."""
        if nthread not in self.rollouts:
            self.rollouts[nthread] = [mujoco.MjData(self.model) for _ in range(max(nthread, 1))]
        return self.rollouts[nthread]
