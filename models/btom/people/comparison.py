"""The models held against people, as Baker, Jara-Ettinger, Saxe & Tenenbaum (2017) held them:
BToM and its two lesions (TrueBelief, NoCost) run by this project, and the authors' motion
heuristic (from their release) as a reference row.

For each model and quantity (Experiment 1: desires and beliefs; Experiment 2: the six cart
arrangements, "world"): Pearson r with people's mean judgments over the analysed scenarios at
one beta (:func:`.people.against.correlation_with_people`), with a 95% basic-t interval from a
bootstrap over subjects and scenarios together, and the beta of a grid that maximizes r, with
its bootstrap interval (:func:`.people.against.best_beta`), both in-sample; and that best beta
out of sample (:func:`.people.cv.cross_validated_beta`): fitted on half the subjects and scored
on the other half, fitted on some scenarios and scored on the left-out ones (Experiment 1's seven
groups, Experiment 2's single scenarios), and both together, beside the reported beta's r on the
same evaluation data. The models run once per model at every beta of the grid (one plan, then
inference at each beta); the bootstrap and the cross-validation resample or split people's
ratings only, so they never rerun a model.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from ..data.files import exp2_in_release_order
from ..data.judgments import People
from .against import analysed_scenarios, best_beta, bootstrap_summaries, correlation_with_people
from .cv import cross_validated_beta

__all__ = ["MODELS", "REFERENCE_ROW", "QUANTITIES", "DEFAULT_BETA", "BETA_GRID", "EXP1_GROUPS",
           "PeopleComparison", "model_predictions", "compare_with_people"]

MODELS = ("btom", "true-belief", "no-cost")
"""The models this project runs: the full model and its two lesions."""
REFERENCE_ROW = "motion-heuristic"
"""The authors' motion-heuristic predictions (their release), compared as they are."""
QUANTITIES = {1: ("desire", "belief"), 2: ("world",)}
DEFAULT_BETA = {1: 2.5, 2: 1.5}
"""The authors' best fits to people (Baker et al. 2017)."""
BETA_GRID = {1: tuple(0.5 * k for k in range(1, 21)), 2: tuple(0.25 * k for k in range(1, 21))}
"""The authors' grids of beta: 0.5..10 (Experiment 1), 0.25..5 (Experiment 2)."""

EXP1_GROUPS = (
    (1, 3, 6, 8, 13, 25, 28, 31, 40, 43, 46),
    (2, 4, 7, 9, 14, 26, 29, 32, 41, 44, 47),
    (5, 10, 15, 27, 30, 33, 42, 45, 48),
    (16, 17, 19, 20, 23, 34, 36, 38, 49, 51, 53),
    (18, 21, 24, 35, 37, 39, 50, 52, 54),
    (55, 57, 59, 61, 63, 65, 67, 69, 73, 75, 77),
    (56, 58, 60, 62, 64, 66, 68, 70, 74, 76, 78),
)
"""Experiment 1's 73 analysed scenarios in the seven groups of the authors' bar charts: the
columns of ``des_inf_group_mean`` and ``bel_inf_group_mean`` in the release's
``BeliefDesireInference/data/human_data.mat`` (and of each model's ``*_model_group``) are the
means over these scenarios; tests hold them to the release's group means."""


@dataclass(frozen=True)
class PeopleComparison:
    """Models against people in one experiment.

    :param experiment: 1 or 2.
    :param people: the ratings compared.
    :param scenarios: the analysed scenario numbers (people's numbering), S of them.
    :param quantities: ``("desire", "belief")`` or ``("world",)``.
    :param predictions: model -> quantity -> (S, options) array, the model at ``betas[model]``.
    :param people_means: quantity -> (S, options), people's summary (the mean rating, or for a
        distribution the normalized mean: :func:`.people.against.people_summary`).
    :param people_boot: quantity -> (n_boot, S, options), the same summary in each bootstrap
        resample of the subjects (the spread of any aggregate of ``people_means``; empty for
        ``n_boot = 0``).
    :param stats: model -> quantity -> ``{"r", "ci", "boot_rank", "best_beta", "best_beta_ci",
        "r_by_beta", "cv"}``: r at ``betas[model]``, its interval (None for ``n_boot = 0``) and the
        fraction of resampled r below it (:func:`.people.against.correlation_with_people`), the in-sample
        best beta and its interval, r at every beta, and ``cv`` the out-of-sample figures of
        :func:`.people.cv.cross_validated_beta` with ``fixed`` the predictions at the reported
        beta (for the motion heuristic, which has no beta, the same evaluation data scored at
        its only predictions; best_beta, best_beta_ci and r_by_beta None).
    :param betas: model -> the beta of ``predictions`` and ``r`` (None for the motion heuristic).
    :param groups: Experiment 1: :data:`EXP1_GROUPS`; Experiment 2: None (each scenario alone).
    :param timing_s: ``{"models", "compare", "total"}`` wall seconds: running the models at every
        beta, the correlations and bootstraps, both.
    """

    experiment: int
    people: People
    scenarios: tuple
    quantities: tuple
    predictions: dict
    people_means: dict
    people_boot: dict = field(repr=False)
    stats: dict = field(default_factory=dict)
    betas: dict = field(default_factory=dict)
    groups: tuple | None = None
    timing_s: dict = field(default_factory=dict)

    @property
    def models(self) -> tuple:
        """The rows compared, in order."""
        return tuple(self.stats)

    def to_json(self) -> dict:
        """What ``ppl-ige food-trucks --compare-people --json`` prints."""
        models = {}
        for model, by_quantity in self.stats.items():
            models[model] = {q: {**{k: _plain(s[k]) for k in ("r", "ci", "best_beta", "best_beta_ci")},
                                 "held_out": _held_out_json(s["cv"])}
                             for q, s in by_quantity.items()}
            models[model]["beta"] = self.betas[model]
        return {"experiment": self.experiment, "n_scenarios": len(self.scenarios),
                "n_subjects": len(self.people.subjects), "models": models, "timing_s": dict(self.timing_s)}


def _held_out_json(cv: dict) -> dict:
    """The cross-validation's r (median and range over the evaluation halves) for the JSON."""
    return {k: {"r": cv[k]["r"], "range": _plain(cv[k]["range"]), "r_fixed": cv[k]["r_fixed"]}
            for k in ("subjects", "scenarios", "both")}


def _plain(value):
    if isinstance(value, tuple):
        return [float(v) for v in value]
    return None if value is None else float(value)


def model_predictions(experiment: int, model: str, betas: Sequence[float], data, *, store: dict | None = None,
                      progress: bool = False) -> dict:
    """One model's predictions at each beta, in people's scenario order (one plan, then inference
    at every beta).

    :param experiment: 1 or 2.
    :param model: one of :data:`MODELS`.
    :param data: :class:`.data.Exp1Data` or :class:`.data.Exp2Data`.
    :returns: beta -> quantity -> array: Experiment 1 ``desire`` and ``belief`` (78, 3), row
        j = scenario j+1; Experiment 2 ``world`` (19, 6), row r-1 = the release's scenario r.
    """
    betas = [float(b) for b in betas]
    if experiment == 1:
        from ..trucks.experiment import run_experiment1 as run
    else:
        from ..carts.experiment import run_experiment2 as run
    results = run(betas, model=model, data=data, store=store, progress=progress)
    return {b: predictions_in_people_order(experiment, r, data) for b, r in zip(betas, results)}


def predictions_in_people_order(experiment: int, result, data) -> dict:
    """One :class:`~.results.ExperimentResult`'s predictions as people's judgments are ordered:
    quantity -> array, Experiment 1 ``desire`` and ``belief`` (78, 3) by scenario id, Experiment 2
    ``world`` (19, 6) in the release's scenario order."""
    if experiment == 1:
        rows = sorted(result.scenarios, key=lambda s: s["id"])
        return {q: np.array([s[q] for s in rows]) for q in QUANTITIES[1]}
    return {"world": exp2_in_release_order([s["arrangements"] for s in result.scenarios], data.stimuli)}


def _check_options(people: People, experiment: int) -> None:
    if people.experiment != experiment:
        raise ValueError(f"these are people's judgments of Experiment {people.experiment}, "
                         f"not Experiment {experiment}")
    missing = [q for q in QUANTITIES[experiment] if q not in people.ratings]
    if missing:
        raise ValueError(f"people's judgments have no {missing[0]!r} ratings "
                         f"(Experiment {experiment} compares {', '.join(QUANTITIES[experiment])})")


def _model_stats(grid: Mapping | None, reported, people: People, quantity: str, scenarios, folds, *,
                 n_boot: int, seed: int, summaries) -> dict:
    """One row of :attr:`PeopleComparison.stats`: ``grid`` beta -> predictions (None for a model
    without beta), ``reported`` the predictions at the reported beta."""
    once = {"n_boot": n_boot, "seed": seed, "summaries": summaries}
    r = correlation_with_people(reported, people, quantity, scenarios, **once)
    cv = cross_validated_beta(grid or {0.0: reported}, people, quantity, scenarios, folds=folds,
                              fixed=reported)
    row = {"r": r["r"], "ci": r["ci"], "boot_rank": r["boot_rank"], "best_beta": None, "best_beta_ci": None,
           "r_by_beta": None, "cv": cv}
    if grid is not None:
        fit = best_beta(grid, people, quantity, scenarios, **once)
        row.update(best_beta=fit["beta"], best_beta_ci=fit["ci"], r_by_beta=fit["r_by_beta"])
    return row


def compare_with_people(experiment: int, people: People, data, *, beta: float | None = None,
                        betas: Sequence[float] | None = None, models: Sequence[str] = MODELS,
                        motion_heuristic: Mapping | None = None, n_boot: int = 1000, seed: int = 0,
                        store: dict | None = None, progress: bool = False) -> PeopleComparison:
    """Every model against people's judgments (module docstring).

    :param experiment: 1 or 2.
    :param people: people's ratings of that experiment (:mod:`.data.judgments`).
    :param data: that experiment's data (:func:`.data.files.load_exp1` / :func:`.data.files.load_exp2`).
    :param beta: the beta at which r is reported (default :data:`DEFAULT_BETA`); run besides
        the grid if it is not on it.
    :param betas: the grid searched for the best beta (default :data:`BETA_GRID`).
    :param models: which of :data:`MODELS` to run.
    :param motion_heuristic: quantity -> predictions in people's scenario order (the release's
        motion heuristic, :func:`.data.files.load_motion_heuristic`), or None to leave that row out.
    :param n_boot: bootstrap resamples (subjects and scenarios); 0: no intervals. ``seed``: their seed.
    :param store: a plan cache store shared across the models' runs.
    :param progress: progress bars for the model runs.
    :returns: a :class:`PeopleComparison`.
    :raises ValueError: people of another experiment or without the needed quantities, an
        unknown model, or a bad beta.
    """
    from ..lesions import check_model
    from ..results import check_betas

    _check_options(people, experiment)
    for model in models:
        check_model(model)
    grid, _ = check_betas(list(BETA_GRID[experiment] if betas is None else betas))
    (at,), _ = check_betas(DEFAULT_BETA[experiment] if beta is None else beta)
    if n_boot < 0:
        raise ValueError(f"n_boot must be >= 0, got {n_boot}")
    run_betas = grid + ([at] if all(abs(at - b) > 1e-12 for b in grid) else [])
    scenarios = analysed_scenarios(people)
    t0 = time.perf_counter()
    by_model = {m: model_predictions(experiment, m, run_betas, data, store=store, progress=progress)
                for m in models}
    t1 = time.perf_counter()
    quantities = QUANTITIES[experiment]
    means, boots = {}, {}
    for q in quantities:
        means[q], boots[q] = bootstrap_summaries(people, q, scenarios, n_boot, seed)
    index = {s: j for j, s in enumerate(people.scenarios)}
    rows = [index[s] for s in scenarios]
    folds = EXP1_GROUPS if experiment == 1 else None
    stats, predictions, chosen_betas = {}, {}, {}
    for model, by_beta in by_model.items():
        reported = next(b for b in by_beta if abs(b - at) <= 1e-12)
        stats[model], predictions[model], chosen_betas[model] = {}, {}, reported
        for q in quantities:
            grid_q = {b: by_beta[b][q] for b in grid}
            stats[model][q] = _model_stats(grid_q, by_beta[reported][q], people, q, scenarios, folds,
                                           n_boot=n_boot, seed=seed, summaries=(means[q], boots[q]))
            predictions[model][q] = by_beta[reported][q][rows]
    if motion_heuristic is not None:
        stats[REFERENCE_ROW], predictions[REFERENCE_ROW], chosen_betas[REFERENCE_ROW] = {}, {}, None
        for q in quantities:
            stats[REFERENCE_ROW][q] = _model_stats(None, motion_heuristic[q], people, q, scenarios, folds,
                                                   n_boot=n_boot, seed=seed, summaries=(means[q], boots[q]))
            predictions[REFERENCE_ROW][q] = np.asarray(motion_heuristic[q], dtype=float)[rows]
    t2 = time.perf_counter()
    return PeopleComparison(experiment=experiment, people=people, scenarios=tuple(scenarios),
                            quantities=quantities, predictions=predictions, people_means=means,
                            people_boot=boots, stats=stats, betas=chosen_betas,
                            groups=EXP1_GROUPS if experiment == 1 else None,
                            timing_s={"models": t1 - t0, "compare": t2 - t1, "total": t2 - t0})
