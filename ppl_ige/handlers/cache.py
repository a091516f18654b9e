"""``cache``: memoize primitive calls (plans and the EKF's precomputations by default)."""

from __future__ import annotations

from pyro.poutine.messenger import Messenger

from ..primitive_table import check_types
from .factory import make_handler
from .fingerprint import fingerprint

DEFAULT_TYPES = ("plan", "ekf_precomputation")
"""What ``cache()`` memoizes unless told otherwise."""


class Memoized:
    """An implementation of a primitive, run through a cache store.

    The key is the fingerprint of (type, the implementation, args, kwargs), computed when it
    runs, so it always names the implementation that actually runs (the innermost one when
    caches nest). :meth:`rewrap` lets an outer ``replace`` swap the implementation while
    keeping the memoization.
    """

    def __init__(self, messenger: "CacheMessenger", type: str, fn):
        self.messenger, self.type, self.fn = messenger, type, fn

    @property
    def implementation(self):
        """The function that computes the value, under any nested caches."""
        return self.fn.implementation if isinstance(self.fn, Memoized) else self.fn

    def rewrap(self, fn) -> "Memoized":
        inner = self.fn.rewrap(fn) if isinstance(self.fn, Memoized) else fn
        return Memoized(self.messenger, self.type, inner)

    def __call__(self, *args, **kwargs):
        m = self.messenger
        key = fingerprint((self.type, self.implementation, args, kwargs))
        counts = m.counts[self.type]
        if key in m.store:
            counts["hits"] += 1
            return m.store[key]
        counts["misses"] += 1
        value = self.fn(*args, **kwargs)
        m.store[key] = value
        return value


class CacheMessenger(Messenger):
    """Memoize the messages of the given primitive types.

    A plan is computed once per (body, task, start, planner) and reused across frames,
    trials and inference runs; so is the trajectory likelihood's observation-independent
    precomputation (``"ekf_precomputation"``, keyed by the plan's arrays, the sensor, the
    noise and the frames: :mod:`ppl_ige.distributions.precompute`). The store is the
    caller's: nothing is kept once the handler and its store are gone. The key names the
    implementation that runs, so a lesioned
    model (``replace``) never reads the full model's entries, whichever of the two handlers
    is outside. The store is a plain dict (``.store``) that may be shared between handlers::

        with ige.handlers.cache() as c:
            posterior = enumerate_posterior(reaching, scene, frames)   # plans 16 targets
            posterior = enumerate_posterior(reaching, scene, frames)   # reuses them
        c.counts["plan"]                                     # -> {"hits": 1, "misses": 1}

    ``hits`` and ``misses`` count every memoized call; ``counts`` splits them by type.

    :param types: the message types to memoize.
    :param store: an existing dict to read and write (default: a new one).
    """

    def __init__(self, types=DEFAULT_TYPES, store: dict | None = None):
        super().__init__()
        self.types = check_types("cache", types)
        self.store = {} if store is None else store
        self.counts = {t: {"hits": 0, "misses": 0} for t in self.types}

    @property
    def hits(self) -> int:
        """Calls served from the store, all types."""
        return sum(c["hits"] for c in self.counts.values())

    @property
    def misses(self) -> int:
        """Calls computed and stored, all types."""
        return sum(c["misses"] for c in self.counts.values())

    def _process_message(self, msg):
        if msg["type"] in self.types and not msg["done"]:
            msg["fn"] = Memoized(self, msg["type"], msg["fn"])


@make_handler(CacheMessenger)
def cache(fn=None, types=DEFAULT_TYPES, store=None):
    """Memoize primitive calls (:class:`CacheMessenger`): ``cache(model, ...)`` or ``with cache(...):``.

    :param fn: the model, or None: the Messenger, a context manager.
    :param types: the primitive types to memoize (rows of :mod:`ppl_ige.primitive_table`).
    :param store: the dict to read and write (default: a new one).
    """
