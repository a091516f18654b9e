"""Planning: iLQG and learned local models for continuous bodies; value iteration, POMDP and
game planners for grids."""

from .belief_grid import BeliefGrid
from .default import planner_for
from .ilqg import ILQG, Plan, backward_pass
from .joint_planning import JointPlanner
from .level_k import LevelKPlanner
from .local_models import LearnedLocalModels, LocalModelsPlan
from .markov_game import MarkovGame
from .pomdp import GridPOMDP
from .reachable_beliefs import DeterministicPOMDP, reachable_belief_planner
from .tasks import ReachTask

__all__ = [
    "ILQG", "Plan", "backward_pass", "ReachTask",
    "LearnedLocalModels", "LocalModelsPlan",
    "BeliefGrid", "GridPOMDP", "DeterministicPOMDP", "reachable_belief_planner",
    "MarkovGame", "JointPlanner", "LevelKPlanner", "planner_for",
]
