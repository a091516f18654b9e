"""Seeds of the items of a run: derived from the run's seed and each item's key.

An item's seed must not depend on where or when it runs (which worker, in what order the
results come back, whether the run was resumed), so a distributed run gives the serial run's
results. :func:`item_seed` mixes the run's seed with a 128-bit hash of the key through
numpy's ``SeedSequence`` (the entropy pool of O'Neill's PCG paper), whose outputs for
different entropy are independent streams.
"""

from __future__ import annotations

import numpy as np
import xxhash

__all__ = ["item_seed"]


def item_seed(run_seed: int, key: str) -> int:
    """The seed of the item named ``key`` in a run seeded ``run_seed``: an integer in [0, 2**31).

    :param run_seed: the run's seed, an integer >= 0.
    :param key: the item's key, a string that names it in the run (a file name, "btom@2.5").
    :raises ValueError: a negative or non-integer seed, or a key that is not a string.
    """
    if isinstance(run_seed, bool) or not isinstance(run_seed, (int, np.integer)) or run_seed < 0:
        raise ValueError(f"item_seed: the run's seed must be an integer >= 0, got {run_seed!r}")
    if not isinstance(key, str):
        raise ValueError(f"item_seed: an item's key must be a string, got {type(key).__name__}")
    digest = xxhash.xxh3_128_intdigest(key.encode("utf-8"))
    words = [(digest >> (32 * i)) & 0xFFFFFFFF for i in range(4)]
    state = np.random.SeedSequence([int(run_seed), *words]).generate_state(1, np.uint32)
    return int(state[0] >> 1)
