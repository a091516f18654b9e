"""A dexterous-manipulation scene: a three-fingered hand that twirls a cylinder."""

from ppl_ige.models.common.lazy import lazy_exports

__all__ = [
    "HandScene", "build_hand", "ManipulationBody", "QuadraticTask", "twirl_task", "hold_task",
    "twirl_candidates", "hold_candidates", "HOLD_POSES", "goal_tasks", "StackedPlan", "stack_plans",
    "tracking_sensor", "DEFAULT_MOTION_NOISE", "demonstrate", "manipulation_observer", "infer_goal",
]

__getattr__, __dir__ = lazy_exports(__name__, {
    "twirl_task": ".model",
    "HOLD_POSES": ".model",
    "hold_task": ".model",
    "twirl_candidates": ".model",
    "hold_candidates": ".model",
    "goal_tasks": ".model",
    "tracking_sensor": ".model",
    "DEFAULT_MOTION_NOISE": ".model",
    "demonstrate": ".model",
    "manipulation_observer": ".model",
    "infer_goal": ".model",
    "HandScene": ".model",
    "ManipulationBody": ".model",
    "build_hand": ".model",
    "StackedPlan": ".model",
    "stack_plans": ".model",
    "QuadraticTask": ".model",
})
