"""Effect handlers over the engine's primitives, made the way ``pyro.poutine`` makes its own.

Each handler is a Messenger (``CacheMessenger``, ``ReplaceMessenger``, ``RecordMessenger``)
with a lowercase function form from one factory (:func:`.factory.make_handler`), which takes
the model first as Pyro's handlers do:

* ``handler(model, **options)`` returns the model run under a new Messenger;
* ``handler(**options)`` returns the Messenger, a context manager.

``cache(fn=None, types=..., store=None)`` memoizes primitive calls, ``replace(fn=None, type=...,
implementation=...)`` swaps one primitive's implementation (a lesion), ``record(fn=None,
types=...)`` keeps what a run computed. The primitive types they take are the rows of
:mod:`ppl_ige.primitive_table`, the one table of the engine's effectful primitives.
"""

from .cache import CacheMessenger, Memoized, cache
from .fingerprint import fingerprint
from .record import RecordMessenger, record
from .replace import ReplaceMessenger, replace

__all__ = [
    "cache", "CacheMessenger", "Memoized", "replace", "ReplaceMessenger",
    "record", "RecordMessenger", "fingerprint",
]
