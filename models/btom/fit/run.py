"""``fit_food_trucks``: the BToM observer and its lesions fitted to people's ratings, with
held-out evaluation and a model comparison; what ``ppl-ige fit food-trucks`` runs.

Steps: read and check the ratings (:class:`.ratings.Ratings`); for each model compared, build
its exact predictor over the rated scenarios (:class:`.trucks_predictions.TruckPredictor`,
:class:`.carts_predictions.CartPredictor`, one plan per model) and tabulate it in log beta
(:class:`.table.BetaTable`); fit the hierarchical model (:mod:`.generative`) by SVI or NUTS
(:mod:`.inference_fits`) to each; compare them by PSIS-LOO (:func:`.evaluate.psis_loo`,
``arviz.compare``); and cross-validate the chosen model over subjects and over scenarios
(:func:`.evaluate.cross_validate`, by SVI whatever the main method, for time).
"""

from __future__ import annotations

import functools
import time
from dataclasses import dataclass, field

import numpy as np
import torch

from ..model_names import FIT_MODELS, MODELS, MOTION_HEURISTIC
from .evaluate import cross_validate, psis_loo
from .generative import CENTRED, MARGINAL, STANDARDIZE, derived
from .inference_fits import NUTS_CENTRED, NUTS_CHAINS, Fit, fit_nuts, fit_svi
from .ratings import Ratings
from .table import BETA_RANGE, NODES, BetaTable, FixedPredictions

__all__ = ["FIT_MODELS", "QUANTITIES", "FoodTruckFit", "fit_food_trucks", "build_tables", "INTERVAL"]

QUANTITIES = {1: ("desire", "belief"), 2: ("world",)}
INTERVAL = (0.025, 0.975)
"""The posterior interval reported: central 95%."""


@dataclass
class FoodTruckFit:
    """The outcome of :func:`fit_food_trucks` (``to_json`` is FIT.json)."""

    experiment: int
    model: str
    method: str
    ratings: Ratings
    tables: dict
    fits: dict
    loo: dict
    held_out: dict
    settings: dict
    timing_s: dict = field(default_factory=dict)

    @property
    def fit(self) -> Fit:
        """The chosen model's fit."""
        return self.fits[self.model]

    def subject_betas(self) -> dict:
        """label -> {"mean", "interval", "p_top", "p_bottom"} of each subject's beta (empty
        without beta).

        ``p_top``: the posterior probability that the beta is at least the table's last node
        (:attr:`.table.BetaTable.range`'s upper end, which takes the group normal's whole upper
        tail): where it is large the data only bound the beta from below (the predictions hardly
        change above), so the interval's upper end is the table's, not the data's. ``p_bottom``:
        the same at the first node (beta 0.001 and below, where the predictions' pattern is that
        of beta -> 0).
        """
        if not self.fit.uses_beta:
            return {}
        log_beta = derived(self.fit.flat())["log_beta"]
        x = self.tables[self.model].x
        bottom, top = float(x[0]), float(x[-1])
        out = {}
        for i, label in enumerate(self.ratings.subjects):
            out[label] = dict(_summary(log_beta[:, i].exp()),
                              p_top=float((log_beta[:, i] >= top - 1e-9).double().mean()),
                              p_bottom=float((log_beta[:, i] <= bottom + 1e-9).double().mean()))
        return out

    def to_json(self) -> dict:
        """FIT.json: ``{"experiment", "model", "method", "group", "subjects", "held_out",
        "comparison", ...}`` (docs: the contract)."""
        d = derived(self.fit.flat(), self.fit.uses_beta)
        group = {"beta": _summary(d["group_log_beta"].exp()) if self.fit.uses_beta else None,
                 "beta_sd_log": _summary(self.fit.flat()["beta_sd"]) if self.fit.uses_beta else None}
        subjects = {}
        betas = self.subject_betas()
        for i, label in enumerate(self.ratings.subjects):
            entry = {"beta": betas.get(label)}
            for qi, q in enumerate(self.ratings.quantities):
                entry[f"{q}_offset"] = _summary(d["offset"][:, i, qi])
                entry[f"{q}_scale"] = _summary(d["log_scale"][:, i, qi].exp())
            subjects[label] = entry
        comparison = {m: {k: v for k, v in loo.items() if k != "idata"} for m, loo in self.loo.items()}
        _add_differences(comparison, self.loo)
        return {"experiment": self.experiment, "model": self.model, "method": self.method,
                "group": group, "subjects": subjects, "held_out": self.held_out, "comparison": comparison,
                "comparison_method": "PSIS-LOO (arviz.loo) over (subject, scenario) units",
                "diagnostics": self.fit.diagnostics, "scenarios": list(self.ratings.scenarios),
                "n_ratings": self.ratings.n, "excluded": self.ratings.excluded,
                "beta_range": self.tables[self.model].range, "settings": self.settings,
                "timing_s": self.timing_s}


def _summary(draws: torch.Tensor) -> dict:
    lo, hi = torch.quantile(draws.double(), torch.tensor(INTERVAL, dtype=torch.float64))
    return {"mean": float(draws.mean()), "interval": [float(lo), float(hi)]}


def _add_differences(comparison: dict, loo: dict) -> None:
    """elpd_diff and its se (``arviz.compare``) against the best model, into ``comparison``."""
    import arviz as az

    if len(loo) < 2:
        return
    table = az.compare({m: v["idata"] for m, v in loo.items()}, ic="loo")
    for m in loo:
        comparison[m]["elpd_diff"] = float(table.loc[m, "elpd_diff"])
        comparison[m]["dse"] = float(table.loc[m, "dse"])
        comparison[m]["rank"] = int(table.loc[m, "rank"])


def _scenarios(experiment: int, data, numbers) -> list:
    """The model's scenario objects for people's scenario numbers."""
    if experiment == 1:
        from ..trucks.model import FoodTruckScene
        from ..trucks.world import stimulus_scenario

        scene = FoodTruckScene.from_data(data)
        return scene, [stimulus_scenario(scene.body, data.scenario(int(s))) for s in numbers]
    from ..carts.world import CartScene

    scene = CartScene.from_data(data)
    order = data.stimuli["presentation_order"]["model_scenario_of_csv_row"]
    return scene, [scene.scenario(int(order[int(s) - 1])) for s in numbers]


def known_scenarios(experiment: int, data) -> list[int]:
    """The scenario numbers people may have rated (Experiment 1: 1..78; 2: the release's 1..19)."""
    if experiment == 1:
        return [s["id"] for s in data.scenarios]
    return list(range(1, len(data.stimuli["scenarios"]) + 1))


def build_tables(experiment: int, data, ratings: Ratings, models, *, motion_heuristic=None,
                 store: dict | None = None, nodes: int = NODES, beta_range=BETA_RANGE) -> dict:
    """model -> :class:`.table.BetaTable` over the rated scenarios (or
    :class:`.table.FixedPredictions` for the motion heuristic, from ``motion_heuristic``:
    quantity -> (scenarios, options) in people's numbering)."""
    from .carts_predictions import CartPredictor
    from .trucks_predictions import TruckPredictor

    scene, scenarios = _scenarios(experiment, data, ratings.scenarios)
    store = {} if store is None else store
    out = {}
    for m in models:
        if m == MOTION_HEURISTIC:
            if motion_heuristic is None:
                raise ValueError("the motion heuristic's predictions are not in the data directory "
                                 "(run `ppl-ige data fetch` again)")
            rows = [int(s) - 1 for s in ratings.scenarios]
            out[m] = FixedPredictions({q: np.asarray(motion_heuristic[q])[rows] for q in ratings.quantities})
            continue
        make = TruckPredictor if experiment == 1 else CartPredictor
        out[m] = BetaTable(make(scene, scenarios, m, store=store), beta_range=beta_range, nodes=nodes)
    return out


def fit_food_trucks(experiment: int, people, data, *, model: str = "btom", method: str = "svi",
                    compare=None, motion_heuristic=None, folds: int = 4, seed: int = 0,
                    svi_steps: int = 1500, warmup: int = 300, samples: int = 500, chains: int = NUTS_CHAINS,
                    draws: int = 1000, nodes: int = NODES, progress: bool = False,
                    store: dict | None = None, processes: int | None = None) -> FoodTruckFit:
    """Fit people's ratings (module docstring).

    :param experiment: 1 or 2.
    :param people: :class:`~..data.judgments.People` of that experiment (the release's or a lab's).
    :param data: the experiment's data (:func:`~..data.load_exp1` / :func:`~..data.load_exp2`).
    :param model: the model whose parameters are reported, one of :data:`FIT_MODELS`.
    :param method: "svi" or "nuts" (the fits of every compared model).
    :param compare: the models compared (default: BToM, TrueBelief, NoCost, and the motion
        heuristic when its predictions are given); ``model`` is always among them.
    :param motion_heuristic: quantity -> predictions in people's scenario numbering, or None.
    :param folds: k of the cross-validations over subjects and over scenarios.
    :param svi_steps, warmup, samples, chains, draws: SVI steps and draws; NUTS warm-up,
        samples per chain and chains.
    :param processes: NUTS chains sampled at once (:func:`.inference_fits.fit_nuts`).
    :param nodes: nodes of each model's beta table.
    :raises ValueError: (one line) bad input: the ratings (:meth:`.ratings.Ratings.from_people`),
        an unknown model or method, too many folds.
    """
    if model not in FIT_MODELS:
        raise ValueError(f"unknown model {model!r}; expected one of {', '.join(FIT_MODELS)}")
    if method not in ("svi", "nuts"):
        raise ValueError(f"unknown method {method!r}; expected svi or nuts")
    if people.experiment != experiment:
        raise ValueError(f"the ratings are Experiment {people.experiment}'s, not Experiment {experiment}'s")
    ratings = Ratings.from_people(people, known_scenarios(experiment, data), QUANTITIES[experiment])
    for what, n in (("subjects", len(ratings.subjects)), ("scenarios", len(ratings.scenarios))):
        if not 2 <= folds <= n:
            raise ValueError(f"--folds {folds}: cross-validation over {n} {what} needs 2..{n} folds")
    if compare is None:
        compare = MODELS + ((MOTION_HEURISTIC,) if motion_heuristic is not None else ())
    compare = tuple(dict.fromkeys((model,) + tuple(compare)))
    t0 = time.perf_counter()
    tables = build_tables(experiment, data, ratings, compare, motion_heuristic=motion_heuristic,
                          store=store, nodes=nodes)
    t1 = time.perf_counter()
    svi = functools.partial(fit_svi, steps=svi_steps, draws=draws, progress=progress)
    fits, loo = {}, {}
    for m in compare:
        if method == "nuts":       # preconditioned by its own SVI fit, in NUTS's (centred) form
            fits[m] = fit_nuts(ratings, tables[m], warmup=warmup, samples=samples, chains=chains, seed=seed,
                               svi_steps=svi_steps, progress=progress, processes=processes)
        else:
            fits[m] = svi(ratings, tables[m], seed=seed)
        loo[m] = psis_loo(fits[m], ratings, tables[m])
    t2 = time.perf_counter()
    fitter = lambda r, table, s: svi(r, table, seed=s)
    by_subject = cross_validate(ratings, tables[model], fitter, over="subjects", folds=folds, seed=seed,
                                progress=progress)
    by_scenario = cross_validate(ratings, tables[model], fitter, over="scenarios", folds=folds, seed=seed,
                                 progress=progress)
    t3 = time.perf_counter()
    held_out = dict(by_subject["r"])
    held_out.update(over="subjects", folds=folds, method="svi",
                    scenarios={"folds": folds, "r": by_scenario["r"], "elpd": by_scenario["elpd"],
                               "se": by_scenario["se"], "n_units": by_scenario["n_units"]})
    settings = {"svi_steps": svi_steps, "draws": draws, "warmup": warmup, "samples": samples,
                "chains": chains,
                "nodes": nodes, "seed": seed, "folds": folds, "models": list(compare),
                "standardize": STANDARDIZE, "marginal": MARGINAL,
                "centred": NUTS_CENTRED if method == "nuts" else CENTRED, "processes": processes}
    return FoodTruckFit(experiment, model, method, ratings, tables, fits, loo, held_out, settings,
                        {"tables": t1 - t0, "fits": t2 - t1, "cross_validation": t3 - t2, "total": t3 - t0})
