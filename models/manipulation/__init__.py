"""The manipulation family: a three-fingered hand that twirls a cylinder or holds a pose.

The model (skills, sensor, demonstrations, the observer's goal scene) is :mod:`.model`; the hand, its task
class and the stacked plans are engine pieces (:mod:`ppl_ige.physics.hand`,
:mod:`ppl_ige.planning.tasks`, :mod:`ppl_ige.planning.plans`), re-exported here.
"""

from ppl_ige.models.common.lazy import lazy_exports

_MODEL = (
    "twirl_task", "hold_task", "twirl_candidates", "hold_candidates", "HOLD_POSES", "goal_tasks",
    "tracking_sensor", "DEFAULT_MOTION_NOISE", "demonstrate", "SkillGoals", "infer_goal",
)
_ENGINE = {
    "HandScene": "ppl_ige.physics.hand",
    "build_hand": "ppl_ige.physics.hand",
    "ManipulationBody": "ppl_ige.physics.hand",
    "QuadraticTask": "ppl_ige.planning.tasks",
    "StackedPlan": "ppl_ige.planning.plans",
    "stack_plans": "ppl_ige.planning.plans",
}

__all__ = [*_MODEL, *_ENGINE]

__getattr__, __dir__ = lazy_exports(__name__, {**{name: ".model" for name in _MODEL}, **_ENGINE})
