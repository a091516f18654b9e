"""The resampling pieces that people's correlations and their reliability share: subject and
scenario counts of the crossed bootstrap (Owen 2007), people's summaries from subject weights, and
the weighted Pearson r. A leaf below :mod:`.against` (the correlations) and :mod:`.attenuation`
(the correction for the subjects' noise), which both import it.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..data.judgments import People

__all__ = ["SCALE_MIN", "subject_summary", "weighted_pearson", "scenario_weights", "crossed_jackknife_z",
           "satterthwaite_df", "t_percentiles"]

SCALE_MIN = {(1, "belief"): 1.0, (2, "world"): 0.0}
"""The bottom of the rating scale of each quantity people rated as a distribution; these are
normalized per scenario. A quantity not here (Experiment 1's desires) is compared as the mean."""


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


def subject_summary(people: People, quantity: str, scenarios: Sequence[int], weights) -> np.ndarray:
    """People's summary (:func:`people_summary`) from subject weights.

    :param weights: (replicates, subjects), e.g. 0/1 for a subset of subjects.
    :returns: (replicates, len(scenarios), options).
    """
    ratings = _select(people, quantity, [int(s) for s in scenarios])
    return _summarize(_weighted_means(ratings, np.asarray(weights, dtype=float)), people.experiment, quantity)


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


def weighted_pearson(x: np.ndarray, y: np.ndarray, weights: np.ndarray | None = None) -> np.ndarray:
    """Pearson r of each row of ``x`` with ``y``, each value weighted.

    r = sum w (x - xbar)(y - ybar) / sqrt(sum w (x - xbar)^2 sum w (y - ybar)^2), bars weighted.

    :param x: (..., n); ``y`` and ``weights``: broadcastable with ``x``.
    :param weights: non-negative, or None (all 1: the plain Pearson r).
    :returns: (...,); NaN where a row has a NaN with positive weight or no spread.
    """
    w = 1.0 if weights is None else np.asarray(weights, dtype=float)
    x, y, w = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float), w)
    with np.errstate(invalid="ignore", divide="ignore"):
        total = w.sum(axis=-1, keepdims=True)
        xc = x - (w * x).sum(axis=-1, keepdims=True) / total
        yc = y - (w * y).sum(axis=-1, keepdims=True) / total
        return (w * xc * yc).sum(axis=-1) / np.sqrt((w * xc * xc).sum(axis=-1) * (w * yc * yc).sum(axis=-1))


def _bootstrap_weights(n_subjects: int, n_boot: int, seed) -> np.ndarray:
    """(n_boot, n_subjects) counts of each subject in each resample with replacement."""
    rng = np.random.default_rng(seed)
    draws = rng.integers(0, n_subjects, size=(n_boot, n_subjects))
    weights = np.zeros((n_boot, n_subjects))
    np.add.at(weights, (np.arange(n_boot)[:, None], draws), 1.0)
    return weights


def scenario_weights(n_scenarios: int, n_boot: int, seed: int) -> np.ndarray:
    """(n_boot, n_scenarios) counts of each scenario in each resample with replacement, drawn
    from ``numpy.random.default_rng([seed, 1])`` (independent of the subjects' draws, which use
    ``default_rng(seed)``)."""
    return _bootstrap_weights(n_scenarios, n_boot, [seed, 1])


def crossed_jackknife_z(people: People, quantity: str, scenarios: Sequence[int], predicted: np.ndarray):
    """Fisher's z = atanh(r) of people's summary with ``predicted`` (len(scenarios) * options,)
    with each subject left out and with each scenario left out: ``[(subjects,), (scenarios,)]``,
    the delete-one jackknife of each random factor of the crossed design."""
    scenarios = [int(s) for s in scenarios]
    n, S = len(people.subjects), len(scenarios)
    predicted = np.asarray(predicted, dtype=float).ravel()
    if n < 2 or S < 2:
        raise ValueError(f"the jackknife needs at least 2 subjects and 2 scenarios, got {n} and {S}")
    without_subject = subject_summary(people, quantity, scenarios, 1.0 - np.eye(n))        # (n, S, K)
    full = subject_summary(people, quantity, scenarios, np.ones((1, n)))[0]                 # (S, K)
    keep = np.repeat(1.0 - np.eye(S), full.shape[1], axis=1)                                 # (S, S*K)
    clip = lambda r: np.arctanh(np.clip(r, -1 + 1e-12, 1 - 1e-12))
    return [clip(weighted_pearson(without_subject.reshape(n, -1), predicted)),
            clip(weighted_pearson(full.ravel(), predicted, keep))]


def satterthwaite_df(jackknife: Sequence[np.ndarray]) -> tuple[float, float]:
    """The degrees of freedom and variance of a statistic of crossed random factors from each
    factor's delete-one jackknife (:func:`crossed_jackknife_z`).

    Each factor f of n_f levels contributes V_f = (n_f - 1) / n_f * sum_j (z_(-j) - mean)^2 to the
    variance (Efron & Stein 1981; the factors' contributions add, Owen 2007), estimated with
    n_f - 1 degrees of freedom; the sum's are Satterthwaite's (1946):

        nu = (sum_f V_f)^2 / sum_f (V_f^2 / (n_f - 1)).

    With one factor dominating, nu is that factor's n_f - 1 (Experiment 2's 19 scenarios: 18).
    :returns: ``(nu, sum_f V_f)``; nu is inf where the variance is 0, and NaN replicates
    (no spread left) are dropped.
    """
    parts = []
    for j in jackknife:
        j = np.asarray(j, dtype=float)
        j = j[np.isfinite(j)]
        if len(j) < 2:
            continue
        parts.append(((len(j) - 1) / len(j) * ((j - j.mean()) ** 2).sum(), len(j) - 1))
    variance = float(sum(v for v, _ in parts))
    denominator = sum(v * v / d for v, d in parts)
    return (float(variance**2 / denominator) if denominator > 0 else float("inf")), variance


def t_percentiles(nu: float, level: float = 0.95) -> np.ndarray:
    """The percentiles (in %) of the replicates that the basic-t interval takes in place of the
    normal ones: ``100 Phi(-+ t_nu((1 + level) / 2))``, the normal levels with the tails of
    Student's t on ``nu`` degrees of freedom (:func:`satterthwaite_df`; inf: the normal levels).
    At nu = 18 and level 0.95, 1.78 and 98.22 % (an interval 7 % wider than 2.5-97.5 % for normal
    replicates)."""
    from scipy.stats import norm, t

    if not nu > 0:
        raise ValueError(f"degrees of freedom must be positive, got {nu}")
    q = t.ppf((1 + level) / 2, nu) if np.isfinite(nu) else norm.ppf((1 + level) / 2)
    return 100 * norm.cdf([-q, q])
