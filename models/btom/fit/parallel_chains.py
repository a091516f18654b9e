"""MCMC chains at once, one forked worker process each (what :func:`.inference_fits.fit_nuts`
runs its chains on).

Chain c is a function of its seed alone (``seed + 1000 c``), so the chains give the same draws
whether they run one after another in this process or at once in workers: each worker is a
``fork`` of this process (the ratings, the table and the SVI guide are inherited, nothing is
pickled on the way in), runs with one torch thread (so k workers use k cores, not k times the
threads), and sends back its draws as NumPy arrays. (Pyro's ``MCMC(num_chains=k)`` also runs
chains in processes, but from one kernel and one reparameterization; here every chain is the
very function a sequential run calls, so the two runs' draws are equal, which the tests check.)
Where ``fork`` is not a start method (Windows), or one process is asked for, the chains run
here in turn.
"""

from __future__ import annotations

import multiprocessing
from dataclasses import dataclass
from typing import Callable

import numpy as np
import torch

from ppl_ige.parallel.cluster import available_cores

__all__ = ["ChainJob", "run_chains", "default_processes", "CHAIN_SEED_STRIDE"]

CHAIN_SEED_STRIDE = 1000
"""Chain c's seed is ``seed + CHAIN_SEED_STRIDE * c``."""

_JOB: "ChainJob | None" = None
"""The job a forked worker runs (set in the parent just before the fork)."""


@dataclass
class ChainJob:
    """``sample(chain_seed, progress=...) -> (draws: site -> (samples, ...) tensor, (samples,) bool
    divergent)``, and the seed chain 0 starts from."""

    sample: Callable
    seed: int

    def chain_seed(self, c: int) -> int:
        return self.seed + CHAIN_SEED_STRIDE * c


def default_processes(chains: int) -> int:
    """One process per chain, at most the CPUs this process may run on."""
    return max(1, min(chains, available_cores()))


def run_chains(job: ChainJob, chains: int, processes: int | None = None,
               progress: bool = False) -> tuple[list[dict], list[torch.Tensor], int]:
    """Run ``chains`` chains of ``job``.

    :param processes: workers at once (None: :func:`default_processes`; 1: here, in turn).
    :returns: (each chain's draws, each chain's divergence flags, the processes used), the chains
        in order.
    :raises ValueError: fewer than 1 chain or process.
    """
    global _JOB
    if chains < 1:
        raise ValueError(f"chains must be at least 1, got {chains}")
    processes = default_processes(chains) if processes is None else int(processes)
    if processes < 1:
        raise ValueError(f"processes must be at least 1, got {processes}")
    processes = min(processes, chains)
    if processes == 1 or "fork" not in multiprocessing.get_all_start_methods():
        results = [job.sample(job.chain_seed(c), progress=progress) for c in range(chains)]
        return [r[0] for r in results], [r[1] for r in results], 1
    from tqdm import tqdm

    _JOB = job
    try:
        with multiprocessing.get_context("fork").Pool(processes) as pool:
            pending = pool.imap(_chain_in_worker, range(chains))
            results = list(tqdm(pending, total=chains, desc=f"NUTS chains ({processes} processes)",
                                disable=not progress, leave=False))
    finally:
        _JOB = None
    return ([{k: torch.from_numpy(v) for k, v in draws.items()} for draws, _ in results],
            [torch.from_numpy(flags) for _, flags in results], processes)


def _chain_in_worker(c: int) -> tuple[dict, np.ndarray]:
    """Chain ``c`` of the inherited job, in a worker (one torch thread), as NumPy arrays."""
    torch.set_num_threads(1)
    draws, flags = _JOB.sample(_JOB.chain_seed(c), progress=False)
    return {k: v.detach().numpy() for k, v in draws.items()}, flags.numpy()
