"""Experiment 2 (food carts, "what is where") of Baker, Jara-Ettinger, Saxe & Tenenbaum (2017) in
one namespace::

    from ppl_ige.models.btom import food_carts as fc
    result = fc.run_experiment2(1.5, model="no-cost")

The names live in :mod:`.carts.world` (states, moves, percepts, priors, paths),
:mod:`.carts.model` (agent, observer program, the lesions' replacements),
:mod:`.carts.experiment` (the runner and the correlation with the authors' predictions)
and :mod:`.lesions`.
"""

from .carts.experiment import correlation_with_reference, run_experiment2
from .carts.model import CartAgent, arrangement_probs, no_cost_planner, observer, true_belief_transition
from .carts.world import (
    ACTION_LABELS,
    CARTS,
    CASH_ID,
    EAT,
    ENTER,
    FINISHED_ID,
    LIMBO_ID,
    PERCEPT_LABELS,
    CartScenario,
    CartScene,
    CartTask,
    CartWorld,
    make_scenario,
)
from .lesions import MODELS, lesion

__all__ = [
    "CARTS", "PERCEPT_LABELS", "ACTION_LABELS", "LIMBO_ID", "CASH_ID", "FINISHED_ID", "EAT", "ENTER",
    "MODELS",
    "CartWorld", "CartTask", "CartScenario", "CartScene", "CartAgent", "make_scenario", "observer",
    "arrangement_probs", "true_belief_transition", "no_cost_planner", "run_experiment2",
    "correlation_with_reference", "lesion",
]
