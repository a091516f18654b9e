"""A point mass in a room with two doors, heading for one of them: a new model from the primitives."""

from ppl_ige.models.common.lazy import lazy_exports

__all__ = [
    "DOORS", "room_body", "door_task", "door_model", "walk_to",
]

__getattr__, __dir__ = lazy_exports(__name__, {
    "DOORS": ".model",
    "door_task": ".model",
    "door_model": ".model",
    "walk_to": ".model",
    "room_body": ".model",
})
