"""Models held against people's judgments, as in Baker, Jara-Ettinger, Saxe & Tenenbaum (2017),
"Rational quantitative attribution of beliefs, desires and percepts in human mentalizing",
Nature Human Behaviour 1:0064.

The paper's measure is Pearson's r between a model's predictions and people's mean ratings over
the analysed scenarios and every option, flattened. Its summary of people follows the authors'
release: desires are the mean rating; ratings of a distribution (Experiment 1's beliefs on the
1..7 scale, Experiment 2's arrangements on 0..10) are the mean rating less the scale's bottom,
normalized to sum 1 per scenario (``bel_inf_mean_norm`` in ``human_data.mat``). Intervals come
from a bootstrap over subjects: resample subjects with replacement, recompute the means and r
(no model rerun), 95% percentile interval. The resampling is one matrix of subject counts, so
the bootstrap is vectorized.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from .data import ANALYSED_EXCLUDED
from .people import People

__all__ = ["SCALE_MIN", "analysed_scenarios", "people_summary", "correlation_with_people", "best_beta",
           "exp2_in_release_order", "bootstrap_summaries"]

BETA_FREE_TOLERANCE = 1e-9
"""Predictions that differ by no more than this across betas do not depend on beta."""

SCALE_MIN = {(1, "belief"): 1.0, (2, "world"): 0.0}
"""The bottom of the rating scale of each quantity people rated as a distribution; these are
normalized per scenario. A quantity not here (Experiment 1's desires) is compared as the mean."""


def analysed_scenarios(people: People) -> list[int]:
    """The scenarios the paper analysed: Experiment 1 all but :data:`.data.ANALYSED_EXCLUDED`
    (11, 12, 22, 71, 72), Experiment 2 all."""
    if people.experiment == 1:
        return [s for s in people.scenarios if s not in ANALYSED_EXCLUDED]
    return list(people.scenarios)


def exp2_in_release_order(predictions, stimuli: dict) -> np.ndarray:
    """Experiment 2 predictions in the model's scenario order, rearranged into the release's
    (the order of :func:`.people.load_exp2_people`'s scenarios 1..19).

    :param predictions: (19, 6), row m-1 = model scenario m (``exp2_stimuli.json`` ``scenarios``).
    :param stimuli: the parsed ``exp2_stimuli.json`` (its ``presentation_order``).
    :returns: (19, 6), row r-1 = release scenario r.
    """
    predictions = np.asarray(predictions, dtype=float)
    rows = np.asarray(stimuli["presentation_order"]["csv_row_of_model_scenario"]) - 1
    out = np.empty_like(predictions)
    out[rows] = predictions
    return out


def _weighted_means(ratings: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """Means over subjects with subject weights, ignoring NaN (missing answers).

    :param ratings: (subjects, scenarios, options).
    :param weights: (replicates, subjects), e.g. bootstrap counts.
    :returns: (replicates, scenarios, options); NaN where no weighted subject answered.
    """
    answered = ~np.isnan(ratings)
    flat = np.where(answered, ratings, 0.0).reshape(len(ratings), -1)
    totals = weights @ flat
    counts = weights @ answered.reshape(len(ratings), -1).astype(float)
    with np.errstate(invalid="ignore", divide="ignore"):
        means = totals / counts
    return means.reshape((len(weights),) + ratings.shape[1:])


def _summarize(means: np.ndarray, experiment: int, quantity: str) -> np.ndarray:
    """Means (..., scenarios, options) as the paper compares them: normalized per scenario for
    a quantity in :data:`SCALE_MIN`, unchanged otherwise."""
    if (experiment, quantity) not in SCALE_MIN:
        return means
    shifted = means - SCALE_MIN[(experiment, quantity)]
    return shifted / shifted.sum(axis=-1, keepdims=True)


def people_summary(people: People, quantity: str, scenarios: Sequence[int] | None = None) -> np.ndarray:
    """People's mean ratings as the paper compares them with a model (module docstring).

    :param scenarios: scenario numbers (default :func:`analysed_scenarios`).
    :returns: (len(scenarios), options).
    """
    weights = np.ones((1, len(people.subjects)))
    ratings = _select(people, quantity, _scenarios(people, scenarios))
    return _summarize(_weighted_means(ratings, weights), people.experiment, quantity)[0]


def _scenarios(people: People, scenarios) -> list[int]:
    return analysed_scenarios(people) if scenarios is None else [int(s) for s in scenarios]


def _select(people: People, quantity: str, scenarios: list[int]) -> np.ndarray:
    """People's ratings of ``quantity`` in ``scenarios``, (subjects, len(scenarios), options)."""
    if quantity not in people.ratings:
        known = ", ".join(people.ratings)
        raise KeyError(f"no {quantity!r} ratings: Experiment {people.experiment} has {known}")
    index = {s: j for j, s in enumerate(people.scenarios)}
    unknown = [s for s in scenarios if s not in index]
    if unknown:
        raise KeyError(f"people rated no scenario {unknown[0]} (they rated {min(index)}..{max(index)})")
    return people.ratings[quantity][:, [index[s] for s in scenarios]]


def _model_rows(model, people: People, scenarios: list[int]) -> np.ndarray:
    """The model's predictions for ``scenarios``, (len(scenarios), options).

    :param model: (len(people.scenarios), options) in people's scenario order (row j =
        people.scenarios[j]), or a mapping scenario -> options.
    """
    if isinstance(model, Mapping):
        return np.array([model[s] for s in scenarios], dtype=float)
    model = np.asarray(model, dtype=float)
    if len(model) != len(people.scenarios):
        raise ValueError(f"model has {len(model)} scenario rows, people {len(people.scenarios)}")
    index = {s: j for j, s in enumerate(people.scenarios)}
    return model[[index[s] for s in scenarios]]


def _pearson_rows(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Pearson r of each row of ``x`` (..., n) with ``y`` (n,); NaN where a row has a NaN."""
    xc = x - x.mean(axis=-1, keepdims=True)
    yc = y - y.mean()
    with np.errstate(invalid="ignore", divide="ignore"):
        return (xc @ yc) / np.sqrt((xc * xc).sum(axis=-1) * (yc @ yc))


def _bootstrap_weights(n_subjects: int, n_boot: int, seed: int) -> np.ndarray:
    """(n_boot, n_subjects) counts of each subject in each resample with replacement."""
    rng = np.random.default_rng(seed)
    draws = rng.integers(0, n_subjects, size=(n_boot, n_subjects))
    weights = np.zeros((n_boot, n_subjects))
    np.add.at(weights, (np.arange(n_boot)[:, None], draws), 1.0)
    return weights


def _interval(values: np.ndarray) -> tuple[float, float]:
    lo, hi = np.nanpercentile(values, [2.5, 97.5])
    return float(lo), float(hi)


def bootstrap_summaries(people: People, quantity: str, scenarios: Sequence[int], n_boot: int, seed: int):
    """People's summary (:func:`people_summary`) and the same in each bootstrap resample of the
    subjects (with replacement; seeded numpy Generator).

    :returns: ``(point, boot)``: (len(scenarios), options) and (n_boot, len(scenarios), options).
    """
    scenarios = [int(s) for s in scenarios]
    ratings = _select(people, quantity, scenarios)
    point = _summarize(_weighted_means(ratings, np.ones((1, len(ratings)))), people.experiment, quantity)[0]
    weights = _bootstrap_weights(len(ratings), n_boot, seed)
    boot = _summarize(_weighted_means(ratings, weights), people.experiment, quantity)
    return point, boot


def correlation_with_people(model, people: People, quantity: str, scenarios: Sequence[int] | None = None, *,
                            n_boot: int = 1000, seed: int = 0, summaries=None) -> dict:
    """Pearson r between a model and people's mean ratings (Baker et al. 2017), with a bootstrap
    interval over subjects.

    :param model: the model's predictions, (len(people.scenarios), options) in people's scenario
        order, or a mapping scenario number -> (options,).
    :param people: :class:`.people.People`.
    :param quantity: "desire" or "belief" (Experiment 1), "world" (Experiment 2).
    :param scenarios: the scenario numbers compared (default :func:`analysed_scenarios`).
    :param n_boot: bootstrap resamples of the subjects.
    :param seed: seed of the numpy Generator.
    :param summaries: :func:`bootstrap_summaries` of these people, quantity, scenarios, n_boot and
        seed, computed once by a caller comparing several models (None: computed here).
    :returns: ``{"r", "ci": (lo, hi), "n"}``: r over the len(scenarios) x options values, the
        95% percentile interval of the resampled r, and the number of values compared.
    """
    chosen = _scenarios(people, scenarios)
    predicted = _model_rows(model, people, chosen).ravel()
    point, boot = summaries or bootstrap_summaries(people, quantity, chosen, n_boot, seed)
    r = float(_pearson_rows(point.ravel(), predicted))
    rs = _pearson_rows(boot.reshape(n_boot, -1), predicted)
    return {"r": r, "ci": _interval(rs), "n": int(predicted.size)}


def best_beta(predictions_by_beta: Mapping, people: People, quantity: str,
              scenarios: Sequence[int] | None = None, *, n_boot: int = 1000, seed: int = 0,
              summaries=None) -> dict:
    """The beta whose predictions correlate best with people (Baker et al. 2017 fitted beta so),
    with a bootstrap interval over subjects of that argmax.

    :param predictions_by_beta: beta -> the model's predictions at that beta, each as ``model``
        of :func:`correlation_with_people`.
    :param people, quantity, scenarios, n_boot, seed, summaries: as for :func:`correlation_with_people`.
    :returns: ``{"beta", "r", "ci": (lo, hi), "r_by_beta": {beta: r}}``: the best beta and its
        r, the 95% percentile interval of the best beta over the resamples (each resample
        recomputes every beta's r with the same subjects). Where the predictions do not depend
        on beta (within :data:`BETA_FREE_TOLERANCE`; TrueBelief's beliefs), no beta is best:
        ``beta`` and ``ci`` are None.
    """
    if not predictions_by_beta:
        raise ValueError("best_beta: no predictions")
    chosen = _scenarios(people, scenarios)
    betas = [float(b) for b in predictions_by_beta]
    predicted = np.stack([_model_rows(p, people, chosen).ravel() for p in predictions_by_beta.values()])
    point, boot = summaries or bootstrap_summaries(people, quantity, chosen, n_boot, seed)
    r = np.array([_pearson_rows(point.ravel(), p) for p in predicted])
    if np.ptp(predicted, axis=0).max() <= BETA_FREE_TOLERANCE:
        return {"beta": None, "r": float(r[0]), "ci": None, "r_by_beta": dict(zip(betas, r.tolist()))}
    rs = np.stack([_pearson_rows(boot.reshape(n_boot, -1), p) for p in predicted], axis=1)
    best = int(np.nanargmax(r))
    boot_best = np.asarray(betas)[np.nanargmax(np.where(np.isnan(rs), -np.inf, rs), axis=1)]
    return {"beta": betas[best], "r": float(r[best]), "ci": _interval(boot_best),
            "r_by_beta": dict(zip(betas, r.tolist()))}
