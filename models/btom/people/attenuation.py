"""The correlation with the population's summary of people, corrected for the noise that a finite
number of subjects leaves in people's per-scenario summaries (issue 27).

People's summary of a scenario (:func:`.people.against.people_summary`: a mean rating, or mean
ratings normalized per scenario) is the population's summary plus the sampling noise of its
``n`` subjects. That noise is independent of the model's predictions, so it attenuates the
observed r (Spearman 1904, "The proof and measurement of association between two things",
Am. J. Psychol. 15:72): over the cells (scenario, option) compared,

    r_obs ~ r_true sqrt(rel),    rel = var(population's summary) / var(people's summary),

the model's predictions being known without error. The corrected estimate of the correlation with
the population's summary (infinitely many subjects) is ``r_c = r_obs / sqrt(rel_hat)``, with

    rel_hat = 1 - mean_cells(v) / var_cells(summary)

(weighted over cells by the scenarios' bootstrap counts, the cells' variance with divisor
``cells - 1``) and ``v`` the sampling variance of each cell's summary across subjects, estimated
from the subjects themselves by the delete-one-subject jackknife (Efron & Tibshirani 1993,
ch. 11):

* a **mean** (Experiment 1's desires): each subject's ratings less that subject's own mean over
  the cells first (a subject's offset moves every cell alike and leaves r unchanged, so it is no
  error), then the jackknife of the cell's mean, ``s_c^2 / n_c`` in closed form, times
  ``cells / (cells - 1)`` for the degree of freedom the centring takes. Without missing answers
  and resamples, ``rel_hat`` is then exactly the two-way ANOVA's ICC(C, k) (McGraw & Wong 1996,
  Psychol. Methods 1:30; Cronbach's alpha with subjects as items), ``1 - MS_residual / MS_cells``;
* a **normalized** summary (Experiment 1's beliefs, Experiment 2's arrangements): the exact
  delete-one jackknife of the normalized cell, ``(n - 1) / n sum_i (p_c^(-i) - p_c^(.))^2``
  (normalization mixes a subject's offset into the shape, so no centring).

In a bootstrap replicate the same estimator runs on the replicate's subjects (a subject drawn
``w`` times is ``w`` subjects; the jackknife deletes one draw at a time) and scenarios (counts as
cell weights), so the crossed bootstrap's replicates of ``r_c`` are the statistic recomputed.
``rel_hat`` at or below 0 leaves ``r_c`` undefined (NaN); ``r_c`` may exceed 1 (the estimate is
not clipped; its interval is, on Fisher's z).

The interval (:func:`.people.against.correlation_with_people`'s ``ci_corrected``) is the basic
interval on Fisher's z of those replicates, their errors taken about the bootstrap world's
parameter: resampling the subjects makes the sample the population, whose summary with
infinitely many draws is people's summary, so the corrected replicates estimate the observed r,
and the interval is ``[z_c - (z_c*(0.975) - z), z_c - (z_c*(0.025) - z)]``. Its coverage of the
population's r in simulations of the real designs: benchmarks/results_people_coverage.md (0.954,
0.940 and 0.927 for Experiment 1's desires and beliefs and Experiment 2, 1000 data sets).

The observed r is the paper's quantity (Baker et al. 2017) and stays what it is; ``r_c`` is an
estimate of another quantity, the correlation with the population's summary.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..data.judgments import People
from .resampling import (
    SCALE_MIN,
    _bootstrap_weights,
    _select,
    _summarize,
    _weighted_means,
    scenario_weights,
    subject_summary,
    weighted_pearson,
)

__all__ = ["summary_error_variance", "reliability", "bootstrap_reliability", "corrected_r",
           "split_half_reliability"]

CHUNK_VALUES = 4_000_000
"""Floats per temporary array in the normalized jackknife (replicates x subjects x cells)."""


def _mean_error_variance(ratings: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """Jackknife variance of each cell's weighted mean of subject-centred ratings (module docstring).

    :param ratings: (n, S, K), NaN missing; ``weights``: (B, n) subject counts.
    :returns: (B, S, K).
    """
    n, cells = len(ratings), ratings[0].size
    answered = ~np.isnan(ratings)
    a = answered.reshape(n, -1).astype(float)
    own = np.where(answered, ratings, 0.0).reshape(n, -1)
    own_mean = own.sum(axis=1) / np.maximum(a.sum(axis=1), 1.0)           # a subject's mean, 0 if none
    d = np.where(a > 0, own - own_mean[:, None], 0.0)
    counts, s1, s2 = weights @ a, weights @ d, weights @ (d * d)
    with np.errstate(invalid="ignore", divide="ignore"):
        ss = np.maximum(s2 - s1 * s1 / counts, 0.0)
        v = ss / (counts * (counts - 1)) * cells / max(cells - 1, 1)
    return v.reshape((len(weights),) + ratings.shape[1:])


def _normalized_error_variance(ratings: np.ndarray, weights: np.ndarray, bottom: float) -> np.ndarray:
    """Delete-one-draw jackknife variance of each normalized cell (module docstring).

    :param ratings: (n, S, K), NaN missing; ``weights``: (B, n) subject counts; ``bottom``: the
        scale's bottom (:data:`.people.against.SCALE_MIN`).
    :returns: (B, S, K).
    """
    n, shape = len(ratings), ratings.shape[1:]
    answered = ~np.isnan(ratings)
    x = np.where(answered, ratings - bottom, 0.0).reshape(n, -1)
    a = answered.reshape(n, -1).astype(float)
    totals, counts = weights @ x, weights @ a
    out = np.empty((len(weights), x.shape[1]))
    step = max(1, CHUNK_VALUES // (n * x.shape[1]))
    for start in range(0, len(weights), step):
        block = slice(start, start + step)
        w = weights[block][:, :, None]                                   # (b, n, 1)
        with np.errstate(invalid="ignore", divide="ignore"):
            means = (totals[block][:, None] - x[None]) / (counts[block][:, None] - a[None])
            p = means.reshape(means.shape[:2] + shape)
            p = (p / p.sum(axis=-1, keepdims=True)).reshape(means.shape)  # (b, n, S*K)
        used = np.broadcast_to(w > 0, p.shape)
        p = np.where(used, p, 0.0)
        total = w.sum(axis=1)                                            # (b, 1)
        centre = (w * p).sum(axis=1) / total
        spread = np.where(used, w * (p - centre[:, None]) ** 2, 0.0).sum(axis=1)
        out[block] = (total - 1) / total * spread
    return out.reshape((len(weights),) + shape)


def summary_error_variance(ratings: np.ndarray, weights: np.ndarray, experiment: int,
                           quantity: str) -> np.ndarray:
    """The sampling variance across subjects of each cell of people's summary (module docstring).

    :param ratings: (n, S, K) one quantity's ratings, NaN missing.
    :param weights: (B, n) subject counts (ones for the data themselves).
    :returns: (B, S, K); NaN where a cell has fewer than two answering subjects.
    """
    ratings, weights = np.asarray(ratings, dtype=float), np.atleast_2d(np.asarray(weights, dtype=float))
    if (experiment, quantity) in SCALE_MIN:
        return _normalized_error_variance(ratings, weights, SCALE_MIN[(experiment, quantity)])
    return _mean_error_variance(ratings, weights)


def reliability(summary: np.ndarray, error_variance: np.ndarray,
                counts: np.ndarray | None = None) -> np.ndarray:
    """``1 - mean_cells(v) / var_cells(summary)`` (module docstring).

    :param summary: (B, S, K) people's summaries; ``error_variance``: (B, S, K) their ``v``.
    :param counts: (B, S) scenario counts weighting the cells, or None (all 1).
    :returns: (B,).
    """
    summary, v = np.asarray(summary, dtype=float), np.asarray(error_variance, dtype=float)
    B, S, K = summary.shape
    c = np.ones((B, S)) if counts is None else np.asarray(counts, dtype=float)
    w = np.repeat(c, K, axis=1).reshape(B, S, K)
    w = np.where(np.isfinite(summary), w, 0.0)
    y = np.where(w > 0, summary, 0.0)
    ok = w * np.isfinite(v)
    with np.errstate(invalid="ignore", divide="ignore"):
        total = w.sum(axis=(1, 2))
        centre = (w * y).sum(axis=(1, 2)) / total
        spread = (w * (y - centre[:, None, None]) ** 2).sum(axis=(1, 2)) / (total - 1)
        noise = (ok * np.where(ok > 0, v, 0.0)).sum(axis=(1, 2)) / ok.sum(axis=(1, 2))
        return 1.0 - noise / spread


def bootstrap_reliability(people: People, quantity: str, scenarios: Sequence[int], n_boot: int, seed: int,
                          resample=("subjects", "scenarios")) -> tuple[float, np.ndarray]:
    """The reliability of people's summary and of each replicate of the crossed bootstrap of
    :func:`.people.against.correlation_with_people` (the same subjects' and scenarios' draws for
    the same ``n_boot`` and ``seed``).

    :returns: ``(point, boot)``: a float and (n_boot,).
    """
    ratings = _select(people, quantity, [int(s) for s in scenarios])
    n, S = ratings.shape[:2]
    weights = np.vstack([np.ones((1, n)), _bootstrap_weights(n, n_boot, seed) if "subjects" in resample
                         else np.ones((n_boot, n))])
    counts = np.vstack([np.ones((1, S)), scenario_weights(S, n_boot, seed) if "scenarios" in resample
                        else np.ones((n_boot, S))])
    summary = _summarize(_weighted_means(ratings, weights), people.experiment, quantity)
    v = summary_error_variance(ratings, weights, people.experiment, quantity)
    rel = reliability(summary, v, counts)
    return float(rel[0]), rel[1:]


def corrected_r(r, rel):
    """Spearman's correction ``r / sqrt(rel)``, NaN where ``rel <= 0``; arrays broadcast."""
    r, rel = np.asarray(r, dtype=float), np.asarray(rel, dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(rel > 0, r / np.sqrt(np.where(rel > 0, rel, 1.0)), np.nan)


def split_half_reliability(people: People, quantity: str, scenarios: Sequence[int], *, splits: int = 1000,
                           seed: int = 0) -> dict:
    """An independent estimate of the reliability of people's summary: the correlation over cells
    of the summaries of two random halves of the subjects, stepped up to all of them by
    Spearman-Brown, ``2 r_half / (1 + r_half)`` (Spearman 1910; Brown 1910), over ``splits``
    random halvings (``numpy.random.default_rng(seed)``; an odd subject goes unused).

    :returns: ``{"reliability": mean over splits, "range": (min, max), "r_half": mean r_half}``.
    """
    n = len(people.subjects)
    rng = np.random.default_rng(seed)
    order = np.argsort(rng.random((splits, n)), axis=1)
    half = n // 2
    a = np.zeros((splits, n))
    b = np.zeros((splits, n))
    np.put_along_axis(a, order[:, :half], 1.0, axis=1)
    np.put_along_axis(b, order[:, half:2 * half], 1.0, axis=1)
    sa = subject_summary(people, quantity, scenarios, a).reshape(splits, -1)
    sb = subject_summary(people, quantity, scenarios, b).reshape(splits, -1)
    ok = np.isfinite(sa) & np.isfinite(sb)
    r = weighted_pearson(np.where(ok, sa, 0.0), np.where(ok, sb, 0.0), ok.astype(float))
    stepped = 2 * r / (1 + r)
    return {"reliability": float(np.mean(stepped)), "range": (float(stepped.min()), float(stepped.max())),
            "r_half": float(np.mean(r))}
