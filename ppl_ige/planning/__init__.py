"""Planning: iLQG and learned local models for continuous bodies; value iteration, POMDP and
game planners for grids.

The names load on first use (:func:`ppl_ige.lazy.lazy_exports`): a reach imports iLQG without
the learned local models or the game planners.
"""

from ..lazy import lazy_exports

_WHERE = {
    "ILQG": ".ilqg", "Plan": ".ilqg", "backward_pass": ".ilqg", "ReachTask": ".tasks",
    "LearnedLocalModels": ".local_models", "LocalModelsPlan": ".local_models",
    "BeliefGrid": ".belief_grid", "GridPOMDP": ".pomdp", "DeterministicPOMDP": ".reachable_beliefs",
    "reachable_belief_planner": ".reachable_beliefs",
    "MarkovGame": ".markov_game", "JointPlanner": ".joint_planning", "LevelKPlanner": ".level_k",
    "planner_for": ".default",
}

__all__ = list(_WHERE)

__getattr__, __dir__ = lazy_exports(__name__, _WHERE)
