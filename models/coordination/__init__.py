"""Coordinated reaching: two arms that must take different objects (report thrust 4, Fig. 8a).

:mod:`.model` holds the scene and the two arms' decision loop; :mod:`.observer` what one arm
infers of the other (its object and its state) from its hand.
"""

from ppl_ige.lazy import lazy_exports

_MODEL = ("CoordinationScene", "CoordinationRun", "coordinate", "scene_from_dict")
_OBSERVER = ("OtherArm", "infer_other", "plan_other", "estimate_other")

__all__ = [*_MODEL, *_OBSERVER]

__getattr__, __dir__ = lazy_exports(__name__, {**dict.fromkeys(_MODEL, ".model"),
                                               **dict.fromkeys(_OBSERVER, ".observer")})
