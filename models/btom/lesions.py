"""The lesioned models of Baker, Jara-Ettinger, Saxe & Tenenbaum (2017): handlers over the same
observer program, for both experiments.

* **TrueBelief**: the agent knows the world. ``ige.handlers.replace("update_belief", ...)``:
  Experiment 1's agent is certain of the true world
  (:func:`.trucks.model.true_belief_update`); Experiment 2's starts from the true
  arrangement's prior (:func:`.carts.model.true_belief_transition`).
* **NoCost**: actions are free. ``ige.handlers.replace("plan", ...)``: Experiment 1 also
  drops the discount (:func:`.trucks.model.no_cost_planner`), Experiment 2 keeps it, as
  the authors did (:func:`.carts.model.no_cost_planner`).

A plan cache may sit outside or inside the lesion: it keys on the implementation that runs,
so a lesioned plan never mixes with the full model's.
"""

from __future__ import annotations

from contextlib import AbstractContextManager, nullcontext

import ppl_ige as ige

from .carts import model as carts_model
from .model_names import EXPERIMENTS, MODELS
from .trucks import model as trucks_model

__all__ = ["MODELS", "EXPERIMENTS", "lesion", "check_model"]


def check_model(model: str) -> str:
    """``model`` if it is one of :data:`MODELS`.

    :raises ValueError: (one line) otherwise.
    """
    if model not in MODELS:
        raise ValueError(f"unknown model {model!r}; expected one of {', '.join(MODELS)}")
    return model


_REPLACEMENTS = {
    (1, "true-belief"): ("update_belief", trucks_model.true_belief_update),
    (1, "no-cost"): ("plan", trucks_model.no_cost_planner),
    (2, "true-belief"): ("update_belief", carts_model.true_belief_transition),
    (2, "no-cost"): ("plan", carts_model.no_cost_planner),
}
"""(experiment, model) -> (the primitive type the lesion replaces, its replacement)."""


def lesion(model: str, experiment: int) -> AbstractContextManager:
    """The handler that turns the BToM observer of ``experiment`` into ``model``.

    :param model: one of :data:`MODELS` ("btom" gives a context manager that does nothing).
    :param experiment: 1 (food trucks) or 2 (food carts).
    :returns: a context manager: ``with lesion("true-belief", 1): enumerate(observer, ...)``.
    :raises ValueError: for an unknown model or experiment.
    """
    check_model(model)
    if experiment not in EXPERIMENTS:
        raise ValueError(f"unknown experiment {experiment!r}; expected 1 or 2")
    if model == "btom":
        return nullcontext()
    primitive, implementation = _REPLACEMENTS[experiment, model]
    return ige.handlers.replace(type=primitive, implementation=implementation)
