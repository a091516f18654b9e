"""``record``: keep what the primitives of a run computed (plans, beliefs), for plots."""

from __future__ import annotations

from pyro.poutine.messenger import Messenger

from ..primitives import PRIMITIVE_TYPES


class RecordMessenger(Messenger):
    """Keep every message of the given types, in order, as ``(type, name, args, kwargs, value)``.

    ::

        with ige.handlers.record() as rec:
            enumerate(reaching, scene, frames)
        plans = rec.values("plan")

    :param types: message types to keep (default: all engine primitives).
    """

    def __init__(self, types=PRIMITIVE_TYPES):
        super().__init__()
        self.types = tuple(types)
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


def record(types=PRIMITIVE_TYPES, model=None):
    """Keep the results of primitive calls; see :class:`RecordMessenger`."""
    msngr = RecordMessenger(types=types)
    return msngr(model) if model is not None else msngr
