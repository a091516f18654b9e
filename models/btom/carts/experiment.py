"""Experiment 2 of Baker, Jara-Ettinger, Saxe & Tenenbaum (2017) as a whole: every path's
posterior over the 6 rated cart arrangements, and its correlation with the authors'
predictions (``exp2_reference_predictions.json``, 19 scenarios x 6 arrangements).
"""

from __future__ import annotations

import ppl_ige as ige

from ..data.files import Exp2Data, load_exp2
from ..lesions import check_model
from ..results import check_betas, pearson, run_scenarios
from .model import arrangement_probs, observer
from .world import CartScene

__all__ = ["run_experiment2", "correlation_with_reference"]


def run_experiment2(beta=1.5, model: str = "btom", scenario_ids=None, *, scenarios=None, data_dir=None,
                    data: Exp2Data | None = None, store: dict | None = None, online: bool = False,
                    progress: bool = False):
    """Experiment 2's posteriors over the arrangements for one beta or a list of betas (the plan
    computed once), by :func:`ppl_ige.inference.enumerate` of :func:`~.carts.model.observer`
    under ``model``'s lesion.

    The arguments are those of :func:`~.trucks.experiment.run_experiment1` (the same runner,
    :func:`~.results.run_scenarios`), for Experiment 2: the authors' fit to people is beta
    1.5, ``scenario_ids`` default to all 19, ``scenarios`` are
    :class:`~.carts.world.CartScenario` objects (e.g. from :func:`~.carts.world.make_scenario`)
    and ``data`` is :class:`~.data.Exp2Data`. ``store`` None plans afresh.

    :param online: also give the posterior after every action (each scenario's ``"online":
        {"arrangements": (T, 6), "actions": T labels}``).
    :returns: an :class:`~.results.ExperimentResult` for a single beta, a list of them (one per
        beta, in order) for a list.
    :raises ValueError: a bad beta, model or scenario id.
    """
    from ppl_ige.inference import enumerate_posterior

    betas, several = check_betas(beta)
    check_model(model)
    data = data if data is not None else load_exp2(data_dir)
    scene = CartScene.from_data(data)
    scenarios = scene.select(scenario_ids) if scenarios is None else list(scenarios)

    def infer(plan, b, sc):
        post = enumerate_posterior(observer, scene, sc, b, steps=online)
        row = {"id": sc.id, "arrangements": arrangement_probs(scene, post.probs("world")).tolist()}
        if online:
            row["online"] = {"arrangements": arrangement_probs(scene, post.step_probs("world")).tolist(),
                             "actions": list(sc.action_labels)}
        return row, post

    out = run_scenarios(2, model, betas, scenarios, lambda: ige.plan(scene.world, scene.task), infer,
                        lambda rows, b: correlation_with_reference(data, rows, model, b),
                        store=store, progress=progress)
    return out if several else out[0]


def correlation_with_reference(data: Exp2Data, results: list, model: str, beta: float) -> dict:
    """Pearson r of the arrangement posteriors with the authors' predictions.

    :param results: per-scenario rows ``{"id", "arrangements"}``
        (:attr:`~.results.ExperimentResult.scenarios`); stimuli ids 1..19 are compared, other
        ids (paths of one's own) skipped.
    :param model: the model whose predictions to compare with ("btom", "true-belief", "no-cost").
    :param beta: one of the reference file's betas.
    :returns: ``{"arrangements", "arrangements_max_abs_diff", "n"}``: r over the n scenarios
        x 6 arrangements (nan where n is 0 or a side is constant).
    :raises KeyError: if the reference file has no predictions at ``beta``.
    """
    ref = data.reference_predictions(model, beta)
    rows = [r for r in results if 1 <= r["id"] <= len(ref)]
    if not rows:
        return {"arrangements": float("nan"), "arrangements_max_abs_diff": float("nan"), "n": 0}
    r, diff = pearson([row["arrangements"] for row in rows], [ref[row["id"] - 1] for row in rows])
    return {"arrangements": r, "arrangements_max_abs_diff": diff, "n": len(rows)}
