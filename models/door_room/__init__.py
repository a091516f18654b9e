"""A point mass in a room with two doors, heading for one of them: a new model in a few lines."""

from ppl_ige.lazy import lazy_exports

__all__ = ["DOORS", "DoorRoom", "door_task", "build_room", "room_body"]  # room_body: deprecated alias

__getattr__, __dir__ = lazy_exports(__name__, dict.fromkeys(__all__, ".model"))
