"""Torch's intra-op thread count, set by the caller for a block of work.

The engine's tensors are small (16 goals, 343 desires, a 14-dimensional state): torch's
intra-op threads cost more than they give there, and on a busy machine they can make small
tensor code many times slower. The library never changes the thread count itself; a caller
that wants one thread says so around its work::

    with ppl_ige.threads.torch_threads(1):
        posterior = enumerate_posterior(model, scene, observed)
"""

from __future__ import annotations

from contextlib import contextmanager

__all__ = ["torch_threads"]


@contextmanager
def torch_threads(n: int):
    """Run the block with ``n`` torch intra-op threads, then restore the previous count.

    :param n: threads, an integer >= 1.
    """
    import torch

    if isinstance(n, bool) or int(n) != n or n < 1:
        raise ValueError(f"torch_threads: n must be an integer >= 1, got {n!r}")
    before = torch.get_num_threads()
    torch.set_num_threads(int(n))
    try:
        yield
    finally:
        torch.set_num_threads(before)
