"""Experiment 1 of Baker, Jara-Ettinger, Saxe & Tenenbaum (2017) as a whole: every scenario's
posterior desire and initial belief, and their correlation with the authors' predictions.

The authors correlated their model's posterior means with people's ratings over the 73
analysed scenarios (3 desire and 3 belief values each); :func:`correlation_with_reference`
does the same against the authors' own model predictions (``exp1_reference_predictions.json``).
"""

from __future__ import annotations

import ppl_ige as ige

from ..data.files import Exp1Data, load_exp1
from ..lesions import check_model
from ..results import check_betas, pearson, run_scenarios
from .model import FoodTruckScene, forward_filter, plan_food_trucks
from .world import stimulus_scenario

__all__ = ["run_experiment1", "correlation_with_reference"]


def run_experiment1(beta=2.5, model: str = "btom", scenario_ids=None, *, scenarios=None, data_dir=None,
                    world: int | None = None, data: Exp1Data | None = None, store: dict | None = None,
                    progress: bool = False):
    """Experiment 1's posteriors for one beta or a list of betas (the plan computed once).

    Each scenario runs :func:`~.trucks.model.forward_filter` (the exact posterior of the
    observer program) under ``model``'s lesion.

    :param beta: a number, or a list of numbers (> 0); the authors' fit to people is 2.5.
    :param model: "btom", "true-belief" or "no-cost".
    :param scenario_ids: stimuli ids (default: all 78, in file order).
    :param scenarios: :class:`~.trucks.world.Scenario` objects to run instead (e.g. a path of
        one's own from :func:`~.trucks.world.scenario_from_path`).
    :param data_dir: where the data are (see :func:`.data.files.find_data_dir`), unless ``data``.
    :param world: what the hidden spot holds (0-based), overriding each stimulus' true world.
    :param data: Experiment 1's data, already loaded.
    :param store: a plan cache store (``ige.handlers.cache(store=...)``) to reuse across calls;
        None: plan afresh.
    :param progress: show a progress bar.
    :returns: an :class:`~.results.ExperimentResult` for a single beta, a list of them (one per
        beta, in order) for a list.
    :raises ValueError: a bad beta or model, or a move the model gives probability 0.
    :raises KeyError: an unknown scenario id.
    """
    betas, several = check_betas(beta)
    check_model(model)
    data = data if data is not None else load_exp1(data_dir)
    scene = FoodTruckScene.from_data(data)
    if scenarios is None:
        ids = [s["id"] for s in data.scenarios] if scenario_ids is None else list(scenario_ids)
        scenarios = [stimulus_scenario(scene.body, data.scenario(i), world) for i in ids]

    def infer(plan, b, s):
        r = forward_filter(scene, s, b, plan=plan)
        row = {"id": s.id, "desire": r.desire[-1].tolist(), "belief": r.belief[-1].tolist(),
               "online": {"desire": r.desire.tolist(), "belief": r.belief.tolist()}}
        return row, r

    out = run_scenarios(1, model, betas, scenarios,
                        lambda: ige.plan(scene.body, scene.task, planner=plan_food_trucks), infer,
                        lambda rows, b: correlation_with_reference(data, rows, model, b),
                        store=store, progress=progress)
    return out if several else out[0]


def correlation_with_reference(data: Exp1Data, results: list, model: str, beta: float) -> dict:
    """Pearson r of desires and beliefs with the authors' predictions over the analysed scenarios.

    :param results: per-scenario rows ``{"id", "desire", "belief", ...}``
        (:attr:`~.results.ExperimentResult.scenarios`).
    :param model: the model whose predictions to compare with ("btom", "true-belief", "no-cost").
    :param beta: one of the reference file's betas.
    :returns: ``{"desire", "desire_max_abs_diff", "belief", "belief_max_abs_diff", "n"}``: r over
        the n analysed scenarios among ``results`` x 3 values (nan where a side is constant).
    :raises KeyError: if the reference file has no predictions at ``beta``.
    """
    ref = data.reference_predictions(model, beta)
    by_id = {r["id"]: r for r in results}
    ids = [i for i in data.analysed_ids if i in by_id]
    out = {}
    for q in ("desire", "belief"):
        mine, theirs = [by_id[i][q] for i in ids], [ref[q][i - 1] for i in ids]
        out[q], out[q + "_max_abs_diff"] = pearson(mine, theirs) if ids else (float("nan"), float("nan"))
    out["n"] = len(ids)
    return out
