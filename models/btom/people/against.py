"""Models held against people's judgments, as in Baker, Jara-Ettinger, Saxe & Tenenbaum (2017),
"Rational quantitative attribution of beliefs, desires and percepts in human mentalizing",
Nature Human Behaviour 1:0064.

The paper's measure is Pearson's r between a model's predictions and people's mean ratings over
the analysed scenarios and every option, flattened. Its summary of people follows the authors'
release: desires are the mean rating; ratings of a distribution (Experiment 1's beliefs on the
1..7 scale, Experiment 2's arrangements on 0..10) are the mean rating less the scale's bottom,
normalized to sum 1 per scenario (``bel_inf_mean_norm`` in ``human_data.mat``).

Intervals come from a bootstrap that resamples both random factors of the design together, the
subjects and the scenarios (the crossed, "pigeonhole" bootstrap of Owen 2007, Ann. Appl. Stat.
1:1108): each replicate draws subjects with replacement (counts ``w``, (n_boot, subjects)) and,
independently, scenarios with replacement (counts ``c``, (n_boot, S)); people's summary is
recomputed from the ``w``-weighted means and r is the Pearson correlation weighted by ``c`` (a
scenario drawn twice counts twice; no model rerun). The interval is the **basic** (reverse
percentile) interval on Fisher's z = atanh(r) (Davison & Hinkley 1997, eq. 5.6):

    [tanh(2 z_hat - z*_(0.975)),  tanh(2 z_hat - z*_(0.025))],

by default (``method="basic-t"``, issue 27) from the percentiles ``Phi(-+ t_nu(0.975))`` in place
of 2.5 and 97.5 %: ``nu`` is the Satterthwaite degrees of freedom of the two factors' delete-one
jackknife variances (:func:`.resampling.satterthwaite_df`; Experiment 2's 19 scenarios give about
21), and the t tails widen the interval for a variance estimated from few levels (Hesterberg
2015's expanded interval, with the crossed design's nu). Chosen by its coverage in the three
designs on simulation seeds 2027 and 3031 and checked on seed 4057
(benchmarks/results_people_coverage.md); ``method="basic"`` is the interval before.

Basic rather than percentile because a resample's means carry the subjects' noise a second time,
so the resampled r sit below the estimate as the estimate sits below the population's r (the
issue that brought this in found Experiment 1's r at the 74th-80th percentile of its bootstrap):
the basic interval reflects that shift back, the percentile interval keeps it. Basic rather than
BCa because BCa's acceleration needs a jackknife, which has no standard form for a crossed
two-factor design; on z because r is bounded and skewed. :mod:`.people.synthetic` checks the
coverage where the true r is known (benchmarks/bench_people.py, RESULTS.md).

The r above is the correlation with the summary of the subjects who took part; with 16 subjects
that summary carries their noise and r sits below the correlation with the population's summary
(infinitely many subjects), for which the basic interval is meant (it reflects the shift back).
:func:`correlation_with_people` reports beside r an estimate of the population's r corrected for
that noise (Spearman's correction for attenuation, :mod:`.people.attenuation`), with the same
crossed bootstrap's interval of the corrected statistic (benchmarks/bench_people_coverage.py
checks both intervals' coverage of the population's r).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from ..data.files import (
    ANALYSED_EXCLUDED,
    exp2_in_release_order,  # noqa: F401 - its old place (ppl_ige.models.btom.against_people)
)
from ..data.judgments import People
from .resampling import (
    SCALE_MIN,
    _bootstrap_weights,
    crossed_jackknife_z,
    satterthwaite_df,
    scenario_weights,
    subject_summary,
    t_percentiles,
    weighted_pearson,
)

__all__ = ["SCALE_MIN", "RESAMPLED", "CI_METHODS", "analysed_scenarios", "people_summary",
           "correlation_with_people", "best_beta", "bootstrap_summaries",
           "scenario_weights", "weighted_pearson"]

BETA_FREE_TOLERANCE = 1e-9
"""Predictions that differ by no more than this across betas do not depend on beta."""


RESAMPLED = ("subjects", "scenarios")
"""The random factors the bootstrap resamples by default: both."""
CI_METHODS = ("basic", "basic-t", "percentile")
"""``basic``: the reverse-percentile interval on Fisher's z (module docstring);
``basic-t`` (the default): the same from the replicates' percentiles at ``Phi(-+ t_nu(0.975))``
in place of 2.5 and 97.5 %, nu the Satterthwaite degrees of freedom of the resampled factors' delete-one
jackknife variances (:func:`.resampling.satterthwaite_df`), for a design with few levels of a
factor (Experiment 2's 19 scenarios); ``percentile``: the plain 2.5-97.5% percentiles of the
resampled r (the method before issue 27, kept for the coverage comparison)."""
LEVEL = 0.95


def analysed_scenarios(people: People) -> list[int]:
    """The scenarios the paper analysed: Experiment 1 all but :data:`.data.ANALYSED_EXCLUDED`
    (11, 12, 22, 71, 72), Experiment 2 all."""
    if people.experiment == 1:
        return [s for s in people.scenarios if s not in ANALYSED_EXCLUDED]
    return list(people.scenarios)


def people_summary(people: People, quantity: str, scenarios: Sequence[int] | None = None) -> np.ndarray:
    """People's mean ratings as the paper compares them with a model (module docstring).

    :param scenarios: scenario numbers (default :func:`analysed_scenarios`).
    :returns: (len(scenarios), options).
    """
    everyone = np.ones((1, len(people.subjects)))
    return subject_summary(people, quantity, _scenarios(people, scenarios), everyone)[0]


def _scenarios(people: People, scenarios) -> list[int]:
    return analysed_scenarios(people) if scenarios is None else [int(s) for s in scenarios]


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


def bootstrap_summaries(people: People, quantity: str, scenarios: Sequence[int], n_boot: int, seed: int):
    """People's summary (:func:`people_summary`) and the same in each bootstrap resample of the
    subjects (with replacement; ``numpy.random.default_rng(seed)``). The scenarios' draws of the
    same replicates are :func:`scenario_weights` (same ``n_boot`` and ``seed``).

    :returns: ``(point, boot)``: (len(scenarios), options) and (n_boot, len(scenarios), options);
        ``n_boot = 0`` gives an empty ``boot``.
    """
    if n_boot < 0:
        raise ValueError(f"n_boot must be >= 0, got {n_boot}")
    scenarios = [int(s) for s in scenarios]
    point = subject_summary(people, quantity, scenarios, np.ones((1, len(people.subjects))))[0]
    weights = _bootstrap_weights(len(people.subjects), n_boot, seed)
    boot = subject_summary(people, quantity, scenarios, weights)
    return point, boot


def _check_options(resample, method) -> tuple:
    resample = tuple(resample)
    if not resample or set(resample) - set(RESAMPLED):
        raise ValueError(f"resample must be a non-empty subset of {RESAMPLED}, got {resample}")
    if method not in CI_METHODS:
        raise ValueError(f"method must be one of {CI_METHODS}, got {method!r}")
    return resample


CHUNK = 4096
"""Replicates correlated at once (bounds the temporaries: 4096 x values x 8 bytes per array)."""


def _resampled_r(point, boot, n_boot: int, seed: int, resample, predicted: np.ndarray) -> np.ndarray:
    """r of each replicate with each prediction: (n_boot, len(predicted)).

    :param point: (S, K) people's summary; ``boot``: (n_boot, S, K) its subject resamples.
    :param predicted: (n_pred, S * K).
    """
    if len(boot) != n_boot:
        raise ValueError(f"summaries hold {len(boot)} resamples, n_boot is {n_boot}")
    counts = scenario_weights(point.shape[0], n_boot, seed) if "scenarios" in resample else None
    out = np.empty((n_boot, len(predicted)))
    for start in range(0, n_boot, CHUNK):
        block = slice(start, min(start + CHUNK, n_boot))
        values = (boot[block] if "subjects" in resample else np.broadcast_to(point, boot[block].shape))
        values = values.reshape(len(values), -1)
        weights = None if counts is None else np.repeat(counts[block], point.shape[1], axis=1)
        for j, p in enumerate(predicted):
            out[block, j] = weighted_pearson(values, p, weights)
    return out


def _interval(estimate: float, values: np.ndarray, method: str, centre: float | None = None,
              nu: float = float("inf")):
    """The 95% interval from resampled values (NaN replicates dropped): :data:`CI_METHODS`.

    ``centre`` is the parameter of the bootstrap's world, the value the resamples estimate (None:
    ``estimate``, a plug-in statistic's). The resamples' errors ``values - centre`` stand for the
    estimate's: basic ``[z_hat - (z*_(0.975) - z_c), z_hat - (z*_(0.025) - z_c)]`` on Fisher's z
    (``2 z_hat - z*`` when ``centre`` is the estimate), percentile ``estimate + (q* - centre)``;
    basic-t takes the percentiles :func:`.resampling.t_percentiles` of ``nu`` in place of 2.5 and
    97.5 % (``nu`` inf: the basic interval).
    :returns: (lo, hi), or None where no replicate is finite.
    """
    values = values[np.isfinite(values)]
    if len(values) == 0:
        return None
    centre = estimate if centre is None else centre
    alpha = (1 - LEVEL) / 2
    if method == "percentile":
        lo, hi = np.percentile(values, [100 * alpha, 100 * (1 - alpha)]) + (estimate - centre)
        return float(lo), float(hi)
    levels = t_percentiles(nu, LEVEL) if method == "basic-t" else [100 * alpha, 100 * (1 - alpha)]
    z_hat, z_c = np.arctanh(np.clip([estimate, centre], -1 + 1e-12, 1 - 1e-12))
    z_lo, z_hi = np.percentile(np.arctanh(np.clip(values, -1 + 1e-12, 1 - 1e-12)), levels)
    return float(np.tanh(z_hat - (z_hi - z_c))), float(np.tanh(z_hat - (z_lo - z_c)))


def correlation_with_people(model, people: People, quantity: str, scenarios: Sequence[int] | None = None, *,
                            n_boot: int = 1000, seed: int = 0, summaries=None, resample=RESAMPLED,
                            method: str = "basic-t", reliability=None) -> dict:
    """Pearson r between a model and people's mean ratings (Baker et al. 2017), with a bootstrap
    interval over subjects and scenarios (module docstring); beside it, the correlation with the
    population's summary corrected for the subjects' noise in people's summaries (Spearman's
    correction, :mod:`.people.attenuation`) with its interval from the same replicates.

    What each number is for: ``r`` is the paper's statistic, the correlation with *these*
    subjects' summary, an estimate of the correlation with the population's summary (infinitely
    many subjects, the true r of :mod:`.people.synthetic`) attenuated by the subjects' noise.
    ``ci`` is a 95% interval for that population's r: the basic interval reflects the resamples'
    second dose of subject noise back past ``r``, so it is not centred on ``r`` (its coverage of
    the population's r: benchmarks/results_people_coverage.md). ``r_corrected`` estimates the
    population's r itself, and ``ci_corrected`` is a 95% interval for it from the corrected
    statistic: the same ``method`` on the replicates of ``r / sqrt(reliability)``, each with its
    own reliability. In
    the bootstrap's world the population of subjects is the sample, whose summary with infinitely
    many draws is people's summary itself: the corrected replicates estimate ``r``, not
    ``r_corrected``, so their errors are taken about ``r`` (``centre`` of :func:`_interval`).

    :param model: the model's predictions, (len(people.scenarios), options) in people's scenario
        order, or a mapping scenario number -> (options,).
    :param people: :class:`.data.judgments.People`.
    :param quantity: "desire" or "belief" (Experiment 1), "world" (Experiment 2).
    :param scenarios: the scenario numbers compared (default :func:`analysed_scenarios`).
    :param n_boot: bootstrap resamples; 0: no interval (``ci`` None).
    :param seed: the seed of the resamples (:func:`bootstrap_summaries`, :func:`scenario_weights`).
    :param summaries: :func:`bootstrap_summaries` of these people, quantity, scenarios, n_boot and
        seed, computed once by a caller comparing several models (None: computed here).
    :param resample: the factors resampled, a subset of :data:`RESAMPLED` (default both).
    :param method: the interval, one of :data:`CI_METHODS` (default ``basic-t``).
    :param reliability: :func:`.people.attenuation.bootstrap_reliability` of these people,
        quantity, scenarios, n_boot, seed and resample, computed once by a caller comparing
        several models (None: computed here).
    :returns: ``{"r", "ci": (lo, hi) or None, "n", "boot_rank", "reliability", "r_corrected",
        "ci_corrected": (lo, hi) or None}``: r over the len(scenarios) x options values, its 95%
        interval, the number of values compared, the fraction of resampled r below r (None without
        resamples), the reliability of people's summary, r corrected by it (NaN where the
        reliability is not positive; it may exceed 1) and that estimate's 95% interval; with
        ``method="basic-t"`` also ``"nu"``, the intervals' degrees of freedom.
    """
    from .attenuation import bootstrap_reliability, corrected_r

    resample = _check_options(resample, method)
    chosen = _scenarios(people, scenarios)
    predicted = _model_rows(model, people, chosen).ravel()
    point, boot = summaries or bootstrap_summaries(people, quantity, chosen, n_boot, seed)
    r = float(weighted_pearson(point.ravel(), predicted))
    rel, rel_boot = reliability or bootstrap_reliability(people, quantity, chosen, n_boot, seed, resample)
    r_c = float(corrected_r(r, rel))
    out = {"r": r, "ci": None, "n": int(predicted.size), "boot_rank": None, "reliability": rel,
           "r_corrected": r_c, "ci_corrected": None}
    if n_boot == 0:
        return out
    rs = _resampled_r(point, boot, n_boot, seed, resample, predicted[None])[:, 0]
    nu = float("inf")
    if method == "basic-t":
        jackknife = crossed_jackknife_z(people, quantity, chosen, predicted)
        nu = satterthwaite_df([j for j, f in zip(jackknife, RESAMPLED) if f in resample])[0]
        out["nu"] = nu
    out["ci"] = _interval(r, rs, method, nu=nu)
    if np.isfinite(r_c):
        # the bootstrap's world: its subjects' summary is people's summary, so its r is r itself
        out["ci_corrected"] = _interval(r_c, corrected_r(rs, rel_boot), method, centre=r, nu=nu)
    finite = rs[np.isfinite(rs)]
    out["boot_rank"] = float(np.mean(finite < r)) if len(finite) else None
    return out


def best_beta(predictions_by_beta: Mapping, people: People, quantity: str,
              scenarios: Sequence[int] | None = None, *, n_boot: int = 1000, seed: int = 0,
              summaries=None, resample=RESAMPLED) -> dict:
    """The beta whose predictions correlate best with people (Baker et al. 2017 fitted beta so),
    with a bootstrap interval of that argmax over subjects and scenarios.

    The interval is the basic interval on log beta, ``exp(2 log b_hat - q)`` for the 97.5% and
    2.5% quantiles ``q`` of the resamples' log argmax (each resample recomputes every beta's r
    with the same subjects and scenarios), clipped to the grid's range. In-sample: the people
    the beta is fitted to are the people it is scored on; :func:`.people.cv.cross_validated_beta`
    scores it on others.

    :param predictions_by_beta: beta -> the model's predictions at that beta, each as ``model``
        of :func:`correlation_with_people`.
    :param people, quantity, scenarios, n_boot, seed, summaries, resample: as for
        :func:`correlation_with_people`.
    :returns: ``{"beta", "r", "ci": (lo, hi) or None, "r_by_beta": {beta: r}}``. Where the
        predictions do not depend on beta (within :data:`BETA_FREE_TOLERANCE`; TrueBelief's
        beliefs), no beta is best: ``beta`` and ``ci`` are None.
    """
    if not predictions_by_beta:
        raise ValueError("best_beta: no predictions")
    resample = _check_options(resample, "basic")
    chosen = _scenarios(people, scenarios)
    betas = np.array([float(b) for b in predictions_by_beta])
    predicted = np.stack([_model_rows(p, people, chosen).ravel() for p in predictions_by_beta.values()])
    point, boot = summaries or bootstrap_summaries(people, quantity, chosen, n_boot, seed)
    r = weighted_pearson(point.ravel()[None], predicted)
    r_by_beta = dict(zip(betas.tolist(), r.tolist()))
    if np.ptp(predicted, axis=0).max() <= BETA_FREE_TOLERANCE:
        return {"beta": None, "r": float(r[0]), "ci": None, "r_by_beta": r_by_beta}
    best = int(np.nanargmax(r))
    out = {"beta": float(betas[best]), "r": float(r[best]), "ci": None, "r_by_beta": r_by_beta}
    if n_boot == 0:
        return out
    rs = _resampled_r(point, boot, n_boot, seed, resample, predicted)
    log_best = np.log(betas[np.nanargmax(np.where(np.isnan(rs), -np.inf, rs), axis=1)])
    q_lo, q_hi = np.percentile(log_best, [2.5, 97.5])
    lo, hi = np.exp(2 * np.log(betas[best]) - q_hi), np.exp(2 * np.log(betas[best]) - q_lo)
    out["ci"] = (float(np.clip(lo, betas.min(), betas.max())), float(np.clip(hi, betas.min(), betas.max())))
    return out
