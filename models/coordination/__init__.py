"""Coordinated reaching: two arms that must take different objects (report thrust 4, Fig. 8a)."""

from ppl_ige.models.common.lazy import lazy_exports

__all__ = [
    "CoordinationScene", "CoordinationRun", "other_reach_model", "infer_other", "coordinate",
]

__getattr__, __dir__ = lazy_exports(__name__, {
    "N_OBJECTS": ".model",
    "CoordinationScene": ".model",
    "other_reach_model": ".model",
    "infer_other": ".model",
    "CoordinationRun": ".model",
    "coordinate": ".model",
    "scene_from_dict": ".model",
})
