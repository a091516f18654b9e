"""The manipulation family: a three-fingered hand that twirls a cylinder or holds a pose, and the
ADROIT hand that reorients a pen or twirls it about its own axis.

The toy hand's model (skills, sensor, demonstrations, the observer's goal scene) is :mod:`.model`;
the pen's skills are :mod:`.adroit_pen`; reading a skill's goal from demonstrations by iLQG on the
true model is :mod:`.goal_reading`. The hands, the task class and the stacked plans are engine
pieces (:mod:`ppl_ige.physics.hand`, :mod:`ppl_ige.physics.adroit`, :mod:`ppl_ige.planning.tasks`,
:mod:`ppl_ige.planning.plans`), re-exported here.
"""

from ppl_ige.lazy import lazy_exports

_MODEL = (
    "twirl_task", "hold_task", "twirl_candidates", "hold_candidates", "HOLD_POSES", "goal_tasks",
    "tracking_sensor", "DEFAULT_MOTION_NOISE", "demonstrate", "SkillGoals", "infer_goal",
)
_ADROIT = (
    "PEN_TURNS", "PEN_TWIRLS", "ADROIT_SKILLS", "LEARNER_OPTIONS", "pen_task", "pen_twirl_task",
    "pen_candidates", "adroit_goal_tasks",
)
_READING = ("SkillDemonstration", "ilqg_demonstrations", "GoalReading", "goal_reading")
_ENGINE = {
    "AdroitBody": "ppl_ige.physics.adroit",
    "build_adroit": "ppl_ige.physics.adroit",
    "HandDescription": "ppl_ige.physics.hand",
    "build_hand": "ppl_ige.physics.hand",
    "hand_model": "ppl_ige.physics.hand",
    "ManipulationBody": "ppl_ige.physics.hand",
    "QuadraticTask": "ppl_ige.planning.tasks",
    "StackedPlan": "ppl_ige.planning.plans",
    "stack_plans": "ppl_ige.planning.plans",
}

__all__ = [*_MODEL, *_ADROIT, *_READING, *_ENGINE]

__getattr__, __dir__ = lazy_exports(
    __name__,
    {
        **{name: ".model" for name in _MODEL},
        **{name: ".adroit_pen" for name in _ADROIT},
        **{name: ".goal_reading" for name in _READING},
        **_ENGINE,
    },
    renamed={"HandScene": "HandDescription", "Demonstration": "SkillDemonstration"},   # for one release
)
