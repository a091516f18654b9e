"""Experiment 1 (food trucks) of Baker, Jara-Ettinger, Saxe & Tenenbaum (2017) in one namespace::

    from ppl_ige.models.btom import food_trucks as ft
    result = ft.run_experiment1(2.5, model="true-belief")

The names live in :mod:`.trucks.world` (grid, moves, visibility, paths), :mod:`.trucks.model`
(task, planner, observer program, forward filter), :mod:`.trucks.experiment` (the runner and
the correlation with the authors' predictions) and :mod:`.lesions`.
"""

from .lesions import MODELS, lesion
from .trucks.experiment import correlation_with_reference, run_experiment1
from .trucks.model import (
    FilterResult,
    FoodTruckScene,
    TruckTask,
    forward_filter,
    no_cost_planner,
    observer,
    plan_food_trucks,
    truck_rewards,
    true_belief_update,
)
from .trucks.world import (
    ACTIONS,
    EAT,
    MOVES,
    PERCEPTS,
    TRUCKS,
    WORLDS,
    Scenario,
    TruckWorlds,
    parse_path,
    scenario_from_path,
    stimulus_scenario,
)

__all__ = [
    "ACTIONS", "MOVES", "EAT", "WORLDS", "TRUCKS", "PERCEPTS", "MODELS", "TruckWorlds", "TruckTask",
    "FoodTruckScene", "Scenario", "truck_rewards", "plan_food_trucks", "no_cost_planner",
    "true_belief_update",
    "observer", "forward_filter", "FilterResult", "run_experiment1", "correlation_with_reference", "lesion",
    "scenario_from_path", "parse_path", "stimulus_scenario",
]
