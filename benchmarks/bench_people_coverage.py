"""Coverage of bias-corrected intervals on the crossed subject x scenario bootstrap, where the true r
is known, with the Monte-Carlo standard error of each coverage.

    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_people_coverage.py [--datasets 1000] [--boot 1000]
        [--scenario-factor 1 ...] [--part coverage] [--part reliability] [--design "Exp. 1" ...]

``--part reliability`` prints the real summaries' reliability by the jackknife, by split halves
stepped up by Spearman-Brown and (desires) by a mixed model's variance components, with BToM's r
and its corrected estimate; ``--part coverage`` (the default) the coverage table.

The synthetic people and designs of ``bench_people.py --part coverage`` (the authors' BToM
predictions at their beta, noise levels estimated from the real ratings by moments; Experiment 1
desires and beliefs, 16 subjects x 73 scenarios; Experiment 2, 176 x 19), the same crossed
resamples (subjects' counts weight the means, scenarios' counts weight the correlation), and four
95% intervals from the same replicates, all on Fisher's z = atanh(r):

* **basic** (the library's default): ``[2 z - z*(0.975), 2 z - z*(0.025)]``;
* **BC**, bias-corrected percentile (Efron 1987, acceleration 0): percentiles
  ``Phi(2 z0 + z_alpha)``, ``z0 = Phi^-1(fraction of z* below z)``;
* **BCa** with a crossed jackknife acceleration: ``Phi(z0 + (z0 + z_a) / (1 - a (z0 + z_a)))``,
  ``a = sum U^3 / (6 (sum U^2)^(3/2))`` over the delete-one-subject and delete-one-scenario
  jackknife influence values together, ``U_j = ((n_f - 1) / n_f) (mean_f - z_(-j))`` for factor
  f of n_f levels. Pooling the two factors' influence values is the linear approximation of a
  statistic of two crossed random factors (its variance and third cumulant are sums over the
  factors, Owen 2007, Ann. Appl. Stat. 1:1108); there is no standard BCa for this design, so
  this is a construction, checked here by its coverage;
* **studentized-z**: the basic interval's centre with the bootstrap standard deviation of z*
  replaced by the crossed jackknife's, ``z -+ 1.96 sd_jack`` with ``sd_jack^2`` the sum over both
  factors of ``(n_f - 1) / n_f sum (z_(-j) - mean_f)^2`` (a normal-theory interval, no resampling).

Beside them, two intervals for the same true r from an estimate corrected for the subjects'
noise in people's summaries (Spearman's correction for attenuation,
``ppl_ige.models.btom.people.attenuation``: ``r_c = r / sqrt(rel)``, the reliability ``rel`` of
the summaries estimated from the subjects by the jackknife, recomputed in every replicate):

* **corrected basic** (``correlation_with_people``'s ``ci_corrected``): the replicates' errors
  about the bootstrap world's parameter, which is the observed r (the resampled subjects' population
  is the sample, whose summary is people's), ``[z_c - (z_c*(0.975) - z), z_c - (z_c*(0.025) - z)]``;
* **corrected BC**: percentiles ``Phi(2 z0 + z_alpha)`` of ``z_c*`` shifted by ``z_c - z``,
  ``z0 = Phi^-1(fraction of z_c* below z)``;
* **corrected basic-t** (``method="basic-t"``): the corrected basic interval from the replicates'
  percentiles at ``Phi(-+ t_nu(0.975))`` in place of 2.5 and 97.5 %, ``nu`` the Satterthwaite
  degrees of freedom of the two factors' jackknife variances
  (``ppl_ige.models.btom.people.resampling.satterthwaite_df``): a normal-quantile interval whose
  variance is estimated from 19 scenarios is short by the t distribution's tails, and this
  widens it by ``t_nu(0.975) / 1.96`` (Hesterberg 2015's expanded interval, with the crossed
  design's nu in place of n - 1). **basic-t** is the same on the uncorrected replicates.

How the corrected interval is centred was chosen on other seeds (data sets ``[99, d]``, 200 x 300,
``synthetic.coverage``), with seed 2027 its evaluation. basic-t (the library's default since) was
chosen on seed 2027 (every design) and 3031 (Experiment 2): seed 4057 is its evaluation set
(benchmarks/results_people_coverage.md).

``--scenario-factor k`` repeats the simulation with k times each experiment's scenarios (the
same subjects), to show whether the shortfall shrinks as the scenario factor grows. Coverage is
printed with its Monte-Carlo standard error ``sqrt(p (1 - p) / datasets)``.
"""

from __future__ import annotations

import argparse
import datetime
import os
import time

import numpy as np
from scipy.stats import norm

from ppl_ige.models.btom.people.against import _interval, bootstrap_summaries
from ppl_ige.models.btom.people.attenuation import bootstrap_reliability, corrected_r
from ppl_ige.models.btom.people.resampling import (
    crossed_jackknife_z,
    satterthwaite_df,
    scenario_weights,
    weighted_pearson,
)
from ppl_ige.models.btom.people.synthetic import noise_levels, synthetic_people, true_correlation

METHODS = ("basic", "BC", "BCa", "studentized-z", "basic-t", "corrected basic", "corrected BC",
           "corrected basic-t")
LEVEL = 0.95


def _z(r):
    return np.arctanh(np.clip(r, -1 + 1e-12, 1 - 1e-12))


def replicates(point, boot, predicted, seed: int) -> np.ndarray:
    """z of each crossed replicate: subjects' resampled summaries ``boot`` (B, S, K), scenario
    counts from :func:`scenario_weights` (B, S) weighting the correlation with ``predicted`` (S*K,)."""
    counts = scenario_weights(point.shape[0], len(boot), seed)
    weights = np.repeat(counts, point.shape[1], axis=1)
    return _z(weighted_pearson(boot.reshape(len(boot), -1), predicted, weights))


def intervals(z_hat: float, zs: np.ndarray, jack: list[np.ndarray], nu: float) -> dict:
    """The five uncorrected intervals of the module docstring, as r."""
    zs = zs[np.isfinite(zs)]
    alpha = (1 - LEVEL) / 2
    q = norm.ppf([alpha, 1 - alpha])
    out = {"basic": (2 * z_hat - np.percentile(zs, 100 * (1 - alpha)),
                     2 * z_hat - np.percentile(zs, 100 * alpha))}
    frac = np.clip(np.mean(zs < z_hat) + 0.5 * np.mean(zs == z_hat), 0.5 / len(zs), 1 - 0.5 / len(zs))
    z0 = norm.ppf(frac)
    out["BC"] = tuple(np.percentile(zs, 100 * norm.cdf(2 * z0 + q)))
    U = np.concatenate([(len(j) - 1) / len(j) * (j.mean() - j) for j in jack])
    a = (U**3).sum() / (6 * (U**2).sum() ** 1.5)
    out["BCa"] = tuple(np.percentile(zs, 100 * norm.cdf(z0 + (z0 + q) / (1 - a * (z0 + q)))))
    var = sum((len(j) - 1) / len(j) * ((j - j.mean()) ** 2).sum() for j in jack)
    out["studentized-z"] = (z_hat + q[0] * np.sqrt(var), z_hat + q[1] * np.sqrt(var))
    out = {k: (float(np.tanh(lo)), float(np.tanh(hi))) for k, (lo, hi) in out.items()}
    out["basic-t"] = _interval(float(np.tanh(z_hat)), np.tanh(zs), "basic-t", nu=nu)      # the library's
    return out


def corrected_intervals(z_hat: float, zc_hat: float, zcs: np.ndarray, nu: float) -> dict:
    """The corrected estimate's three intervals (module docstring), as r: ``z_hat`` the observed
    r's z (the bootstrap world's parameter), ``zc_hat`` the corrected estimate's, ``zcs`` its
    replicates', ``nu`` the jackknife's degrees of freedom (basic-t)."""
    zcs = zcs[np.isfinite(zcs)]
    alpha = (1 - LEVEL) / 2
    q = norm.ppf([alpha, 1 - alpha])
    shift = zc_hat - z_hat
    out = {"corrected basic": (zc_hat - (np.percentile(zcs, 100 * (1 - alpha)) - z_hat),
                               zc_hat - (np.percentile(zcs, 100 * alpha) - z_hat))}
    frac = np.clip(np.mean(zcs < z_hat) + 0.5 * np.mean(zcs == z_hat), 0.5 / len(zcs), 1 - 0.5 / len(zcs))
    out["corrected BC"] = tuple(np.percentile(zcs, 100 * norm.cdf(2 * norm.ppf(frac) + q)) + shift)
    out = {k: (float(np.tanh(lo)), float(np.tanh(hi))) for k, (lo, hi) in out.items()}
    out["corrected basic-t"] = _interval(float(np.tanh(zc_hat)), np.tanh(zcs), "basic-t",     # the library's
                                         centre=float(np.tanh(z_hat)), nu=nu)
    return out


def coverage(pool, params, n_subjects, n_scenarios, n_datasets, n_boot, experiment, quantity, seed=2027):
    """Per method the fraction of data sets whose interval holds the true r, misses below/above,
    median width; the truth and mean estimate (data set d as ``people_simulation.coverage``)."""
    truth = true_correlation(pool, params, experiment=experiment, quantity=quantity, seed=seed + 1)
    cis, est, est_c, nus = {k: [] for k in METHODS}, [], [], []
    for d in range(n_datasets):
        rng = np.random.default_rng([seed, d])
        m = pool[rng.integers(0, len(pool), n_scenarios)]
        people = synthetic_people(m, params, n_subjects, rng, experiment=experiment, quantity=quantity)
        point, boot = bootstrap_summaries(people, quantity, people.scenarios, n_boot, d)
        z_hat = float(_z(weighted_pearson(point.ravel(), m.ravel())))
        zs = replicates(point, boot, m.ravel(), d)
        jack = crossed_jackknife_z(people, quantity, people.scenarios, m.ravel())
        rel, rel_boot = bootstrap_reliability(people, quantity, people.scenarios, n_boot, d)
        zc_hat, zcs = _z(corrected_r(np.tanh(z_hat), rel)), _z(corrected_r(np.tanh(zs), rel_boot))
        nu = satterthwaite_df(jack)[0]
        nus.append(nu)
        both = {**intervals(z_hat, zs, jack, nu), **corrected_intervals(z_hat, zc_hat, zcs, nu)}
        for k, ci in both.items():
            cis[k].append(ci)
        est.append(np.tanh(z_hat))
        est_c.append(float(corrected_r(np.tanh(z_hat), rel)))
    rows = {}
    for k, v in cis.items():
        lo, hi = np.array(v).T
        p = float(np.mean((lo <= truth) & (truth <= hi)))
        rows[k] = {"coverage": p, "se": float(np.sqrt(p * (1 - p) / n_datasets)),
                   "below": float(np.mean(hi < truth)), "above": float(np.mean(lo > truth)),
                   "width": float(np.median(hi - lo))}
    rows["nu"] = np.percentile(nus, [5, 50, 95])
    return truth, float(np.mean(est)), float(np.nanmean(est_c)), rows


def mixed_model_reliability(ratings) -> float:
    """The reliability of the cells' mean ratings from a linear mixed model's variance components
    (statsmodels MixedLM, REML; random intercepts of subject and of cell, crossed, in one group):
    ``var_cell / (var_cell + var_residual / n)``, n the mean number of answers per cell.

    :param ratings: (n, S, K), NaN missing."""
    import pandas as pd
    import statsmodels.formula.api as smf

    n, cells = len(ratings), ratings[0].size
    flat = ratings.reshape(n, cells)
    subject, cell = np.nonzero(np.isfinite(flat))
    frame = pd.DataFrame({"y": flat[subject, cell], "subject": subject, "cell": cell, "one": 1})
    fit = smf.mixedlm("y ~ 1", frame, groups="one", re_formula="0",
                      vc_formula={"subject": "0 + C(subject)", "cell": "0 + C(cell)"}).fit(reml=True)
    var = dict(zip(fit.model.exog_vc.names, fit.vcomp))
    per_cell = len(frame) / cells
    return float(var["cell"] / (var["cell"] + fit.scale / per_cell))


def reliability_part(data_dir):
    """The reliability of people's summaries in the real data by three methods, and BToM's r at
    the authors' beta beside the corrected estimate (1000 crossed resamples, seed 0)."""
    from ppl_ige.models.btom.data import load_exp1, load_exp2, load_people
    from ppl_ige.models.btom.people.against import (
        analysed_scenarios,
        correlation_with_people,
        exp2_in_release_order,
    )
    from ppl_ige.models.btom.people.attenuation import split_half_reliability
    from ppl_ige.models.btom.people.comparison import DEFAULT_BETA

    print("\n| quantity | subjects x scenarios | reliability: jackknife | split-half, Spearman-Brown (mean, "
          "range over 1000 splits) | MixedLM variance components | BToM r [95% basic-t CI] | corrected r "
          "[95% corrected basic-t CI] |")
    print("|---|---|---|---|---|---|---|")
    for experiment, load in ((1, load_exp1), (2, load_exp2)):
        data, people = load(data_dir), load_people(experiment, data_dir)
        predictions = data.reference_predictions("btom", DEFAULT_BETA[experiment])
        scenarios = analysed_scenarios(people)
        for q in people.ratings:
            model = (exp2_in_release_order(predictions, data.stimuli) if experiment == 2
                     else np.asarray(predictions[q]))
            t0, c0 = time.perf_counter(), time.process_time()
            out = correlation_with_people(model, people, q, scenarios, n_boot=1000, seed=0)
            half = split_half_reliability(people, q, scenarios, splits=1000, seed=0)
            mixed = "-"
            if experiment == 1 and q == "desire":
                index = {s: j for j, s in enumerate(people.scenarios)}
                mixed = f"{mixed_model_reliability(people.ratings[q][:, [index[s] for s in scenarios]]):.3f}"
            lo, hi = out["ci"]
            clo, chi = out["ci_corrected"]
            print(f"| Exp. {experiment} {q} | {len(people.subjects)} x {len(scenarios)} "
                  f"| {out['reliability']:.3f} "
                  f"| {half['reliability']:.3f} ({half['range'][0]:.3f}-{half['range'][1]:.3f}) | {mixed} "
                  f"| {out['r']:.3f} [{lo:.3f}, {hi:.3f}] | {out['r_corrected']:.3f} [{clo:.3f}, {chi:.3f}] |"
                  f"  <!-- {time.perf_counter() - t0:.1f} s wall, {time.process_time() - c0:.1f} s CPU -->",
                  flush=True)


def main():
    from bench_people import _designs

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", help="BToM data directory (default: as ppl-ige finds it)")
    ap.add_argument("--part", choices=("coverage", "reliability"), action="append", default=None,
                    help="what to run (repeatable; default coverage)")
    ap.add_argument("--design", action="append", default=None,
                    help="only the designs whose label contains this (repeatable; e.g. 'Exp. 1')")
    ap.add_argument("--seed", type=int, default=2027,
                    help="the data sets' seed (2027, 3031: basic-t's tuning sets; 4057: its evaluation)")
    ap.add_argument("--datasets", type=int, default=1000)
    ap.add_argument("--boot", type=int, default=1000)
    ap.add_argument("--scenario-factor", type=int, action="append", default=None,
                    help="scenarios per data set as a multiple of the experiment's (repeatable; default 1)")
    args = ap.parse_args()
    factors = args.scenario_factor or [1]
    parts = args.part or ["coverage"]
    print(f"{datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M} UTC, load average "
          f"{' '.join(f'{x:.1f}' for x in os.getloadavg())}; {args.datasets} data sets, "
          f"{args.boot} resamples, seed {args.seed}\n")
    if "reliability" in parts:
        reliability_part(args.data)
    if "coverage" not in parts:
        return
    print("\n| design | subjects x scenarios | true r | mean r / corrected | interval | coverage +- MC se "
          "| misses below / above | median width |")
    print("|---|---|---|---|---|---|---|---|")
    nus = []
    for label, experiment, quantity, m, ratings in _designs(args.data):
        if args.design and not any(d in label for d in args.design):
            continue
        params = noise_levels(ratings, m)
        for f in factors:
            t0, c0 = time.perf_counter(), time.process_time()
            truth, mean_r, mean_c, rows = coverage(m, params, len(ratings), f * len(m), args.datasets,
                                                   args.boot, experiment, quantity, seed=args.seed)
            wall, cpu = time.perf_counter() - t0, time.process_time() - c0
            nus.append((f"{label}, {len(ratings)} x {f * len(m)}", rows.pop("nu")))
            for i, (k, row) in enumerate(rows.items()):
                head = (f"| {label} ({wall:.0f} s wall, {cpu:.0f} s CPU) | {len(ratings)} x {f * len(m)} "
                        f"| {truth:.3f} | {mean_r:.3f} / {mean_c:.3f}" if i == 0 else "| | | |")
                print(f"{head} | {k} | {row['coverage']:.3f} +- {row['se']:.3f} | {row['below']:.3f} / "
                      f"{row['above']:.3f} | {row['width']:.3f} |", flush=True)
    print("\nThe basic-t intervals' degrees of freedom (the crossed jackknife's Satterthwaite nu), "
          "median (5-95 %) over the data sets: "
          + "; ".join(f"{name} {v[1]:.1f} ({v[0]:.1f}-{v[2]:.1f})" for name, v in nus) + ".")


if __name__ == "__main__":
    main()
