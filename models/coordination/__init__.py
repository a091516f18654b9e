"""Coordinated reaching: two arms that must take different objects (report thrust 4, Fig. 8a)."""

from ppl_ige.models.common.lazy import lazy_exports

__all__ = ["CoordinationScene", "CoordinationRun", "OtherArm", "infer_other", "coordinate", "scene_from_dict"]

__getattr__, __dir__ = lazy_exports(__name__, dict.fromkeys(__all__, ".model"))
