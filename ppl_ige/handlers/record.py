"""``record``: keep what the primitives of a run computed (plans, beliefs), for plots."""

from __future__ import annotations

from pyro.poutine.messenger import Messenger

from ..deprecation import warn
from ..primitive_table import PRIMITIVE_TYPES, check_types
from .factory import make_handler


class RecordMessenger(Messenger):
    """Keep every message of the given types, in order, as ``(type, name, args, kwargs, value)``.

    ::

        with ige.handlers.record() as rec:
            enumerate_posterior(reaching, scene, frames)
        plans = rec.values("plan")

    :param types: message types to keep (default: every row of :mod:`ppl_ige.primitive_table`).
    """

    def __init__(self, types=PRIMITIVE_TYPES):
        super().__init__()
        self.types = check_types("record", types)
        self.entries: list[dict] = []

    def _postprocess_message(self, msg):
        if msg["type"] in self.types:
            self.entries.append(
                dict(type=msg["type"], name=msg["name"], args=msg["args"], kwargs=msg["kwargs"],
                     value=msg["value"])
            )

    def values(self, type: str | None = None) -> list:
        """The values returned by the recorded calls (of one type, if given)."""
        return [e["value"] for e in self.entries if type is None or e["type"] == type]


def _old_order(fn, args, kwargs):
    """``record(types, model=None)`` (before 0.2): ``(model, options)`` with a warning, else None."""
    if fn is not None and not callable(fn):
        types, model = fn, (args[0] if args else kwargs.pop("model", None))
    elif "model" in kwargs:
        types, model = kwargs.pop("types", PRIMITIVE_TYPES), kwargs.pop("model")
    else:
        return None
    # stacklevel 3: this function, the handler, the user's line
    warn("record(types, model)", "record(model, types=...)", stacklevel=3,
         why="the model first, as Pyro's handlers take it; without a model: record(types=...)")
    return model, dict(types=types, **kwargs)


@make_handler(RecordMessenger, legacy=_old_order)
def record(fn=None, types=PRIMITIVE_TYPES):
    """Keep the results of primitive calls (:class:`RecordMessenger`): ``record(model, types=...)``
    or ``with record(types=...):``.

    The old order ``record(types, model=None)`` works for one release and warns.

    :param fn: the model, or None: the Messenger, a context manager.
    :param types: the primitive types to keep (default: all).
    """
