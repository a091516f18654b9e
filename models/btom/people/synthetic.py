"""Synthetic people whose true correlation with a model is known: the coverage check of
:func:`.people.against.correlation_with_people`'s interval.

Ratings are made from a known model prediction ``m[s, k]`` (scenario s, option k) with the
random factors of the real design, a linear mixed model with crossed subjects and scenarios:

    Y[i, s, k] = c + (b + beta_i) m[s, k] + u_i + v[s, k] + e[i, s, k],
    beta_i ~ N(0, slope_sd^2), u_i ~ N(0, subject_sd^2), v ~ N(0, scenario_sd^2), e ~ N(0, noise_sd^2),

each scenario's predictions drawn uniformly from a pool (the real model's predictions). The
population's summary of a scenario is people's mean with infinitely many subjects,
``c + b m + v`` (summarized as the paper does: normalized per scenario for a distribution), so
the true r is the correlation of ``m`` with that over the population of scenarios. For a mean
(no normalization) it is ``b sd(m) / sqrt(b^2 var(m) + scenario_sd^2)`` with ``var(m)`` the
pool's variance over all its values (:func:`true_correlation` checks its Monte Carlo against it);
for a normalized quantity it is Monte Carlo over ``n_mc`` scenarios.

:func:`noise_levels` estimates the parameters from real ratings by moments (a realistic regime,
not a fit); :func:`coverage` draws data sets and counts how often each interval holds the truth.

The truth is the correlation with the population's summary, not with a finite sample of
subjects' summary: the observed r (the paper's quantity) estimates it attenuated by the subjects'
noise, the corrected r of :mod:`.people.attenuation` estimates it directly; both intervals of
:func:`.people.against.correlation_with_people` (``ci`` and ``ci_corrected``) are scored against it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..data.judgments import OPTION_NAMES, People
from .against import bootstrap_summaries, correlation_with_people
from .attenuation import bootstrap_reliability
from .resampling import SCALE_MIN, _summarize, weighted_pearson

__all__ = ["RatingModel", "noise_levels", "synthetic_people", "true_correlation", "coverage", "INTERVALS",
           "CORRECTED"]

INTERVALS = {"two-way basic": (("subjects", "scenarios"), "basic"),
             "two-way percentile": (("subjects", "scenarios"), "percentile"),
             "subjects basic": (("subjects",), "basic"),
             "subjects percentile": (("subjects",), "percentile"),
             "two-way corrected basic": (("subjects", "scenarios"), "basic"),
             "two-way basic-t": (("subjects", "scenarios"), "basic-t"),
             "two-way corrected basic-t": (("subjects", "scenarios"), "basic-t")}
"""The intervals compared: name -> (resampled factors, method). "two-way basic-t" is the default of
:func:`.people.against.correlation_with_people`'s ``ci`` ("two-way basic" the default before its
t tails); "subjects percentile" the method before
issue 27; the names in :data:`CORRECTED` read its ``ci_corrected`` instead (the interval of the
estimate corrected for the subjects' noise, :mod:`.people.attenuation`)."""
CORRECTED = frozenset({"two-way corrected basic", "two-way corrected basic-t"})


@dataclass(frozen=True)
class RatingModel:
    """The parameters of the module docstring's rating model (rating-scale units)."""

    intercept: float
    slope: float
    slope_sd: float
    subject_sd: float
    scenario_sd: float
    noise_sd: float


def _ols(x: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """Intercept and slope of the least-squares line of ``y`` on ``x`` (1-d, NaN dropped)."""
    ok = np.isfinite(x) & np.isfinite(y)
    slope, intercept = np.polyfit(x[ok], y[ok], 1)
    return float(intercept), float(slope)


def noise_levels(ratings: np.ndarray, predictions: np.ndarray) -> RatingModel:
    """Moment estimates of :class:`RatingModel` from real ratings.

    The line of people's mean on ``m`` gives ``c`` and ``b``; each subject's own line gives
    ``u_i`` and ``beta_i`` (their spreads less the lines' sampling variance); what is left of each
    rating after its subject's line and its cell's mean residual gives ``noise_sd``; the mean's
    residual variance less ``noise_sd^2 / n`` gives ``scenario_sd``.

    :param ratings: (subjects, S, K), NaN missing; ``predictions``: (S, K).
    """
    ratings, m = np.asarray(ratings, dtype=float), np.asarray(predictions, dtype=float)
    n = len(ratings)
    mean = np.nanmean(ratings, axis=0)
    c, b = _ols(m.ravel(), mean.ravel())
    cell = mean - c - b * m
    lines = np.array([_ols(m.ravel(), r.ravel()) for r in ratings])
    rest = ratings - lines[:, :1, None] - lines[:, 1:, None] * m - cell
    noise_var = float(np.nanvar(rest) * n / max(n - 2, 1))
    sxx = float(((m - m.mean()) ** 2).sum())
    slope_var = max(float(np.var(lines[:, 1], ddof=1)) - noise_var / sxx, 0.0)
    intercept_noise = noise_var * (1 / m.size + m.mean() ** 2 / sxx)
    subject_var = max(float(np.var(lines[:, 0], ddof=1)) - intercept_noise, 0.0)
    scenario_var = max(float(np.var(cell)) - noise_var / n, 0.0)
    return RatingModel(c, b, float(np.sqrt(slope_var)), float(np.sqrt(subject_var)),
                       float(np.sqrt(scenario_var)), float(np.sqrt(noise_var)))


def synthetic_people(predictions: np.ndarray, params: RatingModel, n_subjects: int, rng, *,
                     experiment: int = 1, quantity: str = "desire") -> People:
    """People rating scenarios whose model predictions are ``predictions`` (S, K), by the module
    docstring's model. :returns: :class:`.data.judgments.People` with ``quantity`` (n_subjects, S, K)."""
    m = np.asarray(predictions, dtype=float)
    shape = (n_subjects,) + m.shape
    beta = params.slope_sd * rng.standard_normal((n_subjects, 1, 1))
    u = params.subject_sd * rng.standard_normal((n_subjects, 1, 1))
    v = params.scenario_sd * rng.standard_normal(m.shape)
    y = params.intercept + (params.slope + beta) * m + u + v + params.noise_sd * rng.standard_normal(shape)
    y.setflags(write=False)
    return People(experiment=experiment, ratings={quantity: y}, scenarios=tuple(range(1, len(m) + 1)),
                  options={quantity: OPTION_NAMES[experiment][quantity]},
                  subjects=tuple(str(i + 1) for i in range(n_subjects)))


def true_correlation(pool: np.ndarray, params: RatingModel, *, experiment: int = 1, quantity: str = "desire",
                     n_mc: int = 200_000, seed: int = 0) -> float:
    """The population r of the model with people (module docstring): Monte Carlo over ``n_mc``
    scenarios drawn from ``pool`` (P, K), or the closed form for a quantity compared as a mean
    when ``n_mc`` is 0."""
    pool = np.asarray(pool, dtype=float)
    if n_mc == 0:
        if (experiment, quantity) in SCALE_MIN:
            raise ValueError(f"no closed form for the normalized {quantity!r}: use n_mc > 0")
        var_m = float(pool.var())
        return params.slope * np.sqrt(var_m) / np.sqrt(params.slope**2 * var_m + params.scenario_sd**2)
    rng = np.random.default_rng(seed)
    m = pool[rng.integers(0, len(pool), n_mc)]
    means = params.intercept + params.slope * m + params.scenario_sd * rng.standard_normal(m.shape)
    return float(weighted_pearson(_summarize(means, experiment, quantity).ravel(), m.ravel()))


def coverage(pool: np.ndarray, params: RatingModel, *, n_subjects: int, n_scenarios: int, n_datasets: int,
             n_boot: int, experiment: int = 1, quantity: str = "desire", intervals=tuple(INTERVALS),
             seed: int = 0, truth: float | None = None) -> dict:
    """How often each 95% interval holds the true r, over ``n_datasets`` synthetic data sets.

    Data set d draws ``n_scenarios`` rows of ``pool`` with replacement and ``n_subjects`` people
    (``numpy.random.default_rng([seed, d])``); every interval of ``intervals`` (names of
    :data:`INTERVALS`) uses the same ``n_boot`` resamples (seed d).

    :returns: ``{"truth", "mean_r", "mean_r_corrected", "n_datasets", "intervals": {name:
        {"coverage", "low", "high", "width"}}}``: the true r (:func:`true_correlation` unless
        given), the mean observed and corrected (:mod:`.people.attenuation`) estimates, and per interval
        the fraction covering, missing below (interval under the truth) and above, and the median
        width.
    """
    pool = np.asarray(pool, dtype=float)
    if truth is None:
        truth = true_correlation(pool, params, experiment=experiment, quantity=quantity, seed=seed + 1)
    hits = {name: [] for name in intervals}
    estimates, corrected = [], []
    for d in range(n_datasets):
        rng = np.random.default_rng([seed, d])
        m = pool[rng.integers(0, len(pool), n_scenarios)]
        people = synthetic_people(m, params, n_subjects, rng, experiment=experiment, quantity=quantity)
        summaries = bootstrap_summaries(people, quantity, people.scenarios, n_boot, d)
        reliabilities = {}
        for name in intervals:
            resample, method = INTERVALS[name]
            if resample not in reliabilities:
                reliabilities[resample] = bootstrap_reliability(people, quantity, people.scenarios, n_boot, d,
                                                                resample)
            out = correlation_with_people(m, people, quantity, people.scenarios, n_boot=n_boot, seed=d,
                                          summaries=summaries, resample=resample, method=method,
                                          reliability=reliabilities[resample])
            hits[name].append(out["ci_corrected" if name in CORRECTED else "ci"])
        estimates.append(out["r"])
        corrected.append(out["r_corrected"])
    result = {}
    for name, cis in hits.items():
        lo, hi = np.array([(np.nan, np.nan) if ci is None else ci for ci in cis]).T
        result[name] = {"coverage": float(np.mean((lo <= truth) & (truth <= hi))),
                        "low": float(np.mean(hi < truth)), "high": float(np.mean(lo > truth)),
                        "width": float(np.median(hi - lo))}
    return {"truth": float(truth), "mean_r": float(np.mean(estimates)),
            "mean_r_corrected": float(np.nanmean(corrected)), "n_datasets": n_datasets, "intervals": result}
