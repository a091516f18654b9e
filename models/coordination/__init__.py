"""Coordinated reaching: two arms that must take different objects (report thrust 4, Fig. 8a).

:mod:`.scene` holds the two arms and the objects, :mod:`.model` the two arms' decision loop,
:mod:`.observer` what one arm infers of the other (its object and its state) from its hand; the
scene is below the other two (no circle).
"""

from ppl_ige.lazy import lazy_exports

_SCENE = ("CoordinationScene", "scene_from_dict")
_MODEL = ("CoordinationRun", "coordinate")
_OBSERVER = ("OtherArm", "infer_other", "plan_other", "estimate_other")

__all__ = [*_SCENE, *_MODEL, *_OBSERVER]

__getattr__, __dir__ = lazy_exports(__name__, {**dict.fromkeys(_SCENE, ".scene"),
                                               **dict.fromkeys(_MODEL, ".model"),
                                               **dict.fromkeys(_OBSERVER, ".observer")})
