"""Goal inference: one generative program for any body heading for one of its goals.

The report's Eq. 1, ``P(goal | y_{0:t}) ∝ P(goal) p(y_{0:t} | plan(goal))``, written once
over a scene protocol (:class:`ppl_ige.protocols.GoalScene`: a goal prior, a body, a sensor,
the motion noise, the task for a goal). Reaching, parking, the door room, the other arm in
coordinated reaching and the manipulation observer are scenes of it; continuous targets and
the noise-scale model are small programs built from :func:`observe_trajectory`. See
docs/architecture.md, "Goal inference".
"""

from .data import check_observations, observe_rollouts, synthetic_observations
from .program import goal_model, observe_trajectory
from .readout import entropy, enumerated_posterior, online_posterior, plan_all_goals, settling_frame
from .scene import DiscreteGoals

__all__ = [
    "DiscreteGoals",
    "goal_model",
    "observe_trajectory",
    "plan_all_goals",
    "online_posterior",
    "enumerated_posterior",
    "settling_frame",
    "entropy",
    "synthetic_observations",
    "observe_rollouts",
    "check_observations",
]
