"""The best beta out of sample: fitted on some people and scenarios, scored on others.

Baker et al. (2017) chose beta as the value of a grid whose predictions correlate best with
people's mean judgments, and reported r at that beta on the same people and scenarios: an
in-sample figure (:func:`.people.against.best_beta`). Here the fit and the score use disjoint
data, chosen by seeded rules fixed before looking at any result:

- **subjects**: ``splits`` seeded random halves of the subjects (``numpy.random.default_rng([seed,
  j])``'s permutation, the first ``n // 2`` the tuning half, the rest the evaluation half; each
  split is used both ways, so 2 x ``splits`` (tuning, evaluation) pairs). Beta is the argmax of r
  with the tuning half's summary over every scenario; r is scored with the evaluation half's.
- **scenarios**: leave-folds-out over the scenarios (default each scenario its own fold; the
  caller passes Experiment 1's seven groups): for each fold, beta is fitted on the other
  scenarios (every subject) and the fold is predicted at that beta; r is that of the pooled
  held-out predictions with people's summary.
- **both**: the two together, the strictest: fitted on the tuning half and the training folds,
  scored on the evaluation half over the held-out folds' pooled predictions.

Every r is :func:`.people.against.weighted_pearson` of the flattened (scenarios, options)
values, people summarized as :func:`.people.against.people_summary` does.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from ..data.judgments import People
from .against import BETA_FREE_TOLERANCE, _model_rows, _scenarios
from .resampling import subject_summary, weighted_pearson

__all__ = ["CV_SEED", "CV_SPLITS", "subject_halves", "scenario_folds", "cross_validated_beta"]

CV_SEED = 0
"""The seed of the subject halves (fixed before any result was seen)."""
CV_SPLITS = 10
"""Random halvings of the subjects; each is used both ways (20 tuning/evaluation pairs)."""


def subject_halves(n_subjects: int, splits: int = CV_SPLITS, seed: int = CV_SEED) -> list[tuple]:
    """(tuning, evaluation) pairs of subject indices: ``splits`` seeded halvings, each both ways.

    :returns: 2 * splits pairs of sorted index arrays, disjoint, together all subjects.
    """
    if n_subjects < 2 or splits < 1:
        raise ValueError(f"subject halves need >= 2 subjects and >= 1 split, got {n_subjects}, {splits}")
    pairs = []
    for j in range(splits):
        perm = np.random.default_rng([seed, j]).permutation(n_subjects)
        a, b = np.sort(perm[: n_subjects // 2]), np.sort(perm[n_subjects // 2:])
        pairs += [(a, b), (b, a)]
    return pairs


def scenario_folds(scenarios: Sequence[int], folds: Sequence[Sequence[int]] | None = None) -> list[list[int]]:
    """The folds of leave-scenarios-out: ``folds`` checked to partition ``scenarios``, or each
    scenario alone. :returns: lists of scenario numbers."""
    scenarios = [int(s) for s in scenarios]
    if folds is None:
        return [[s] for s in scenarios]
    folds = [[int(s) for s in fold] for fold in folds]
    flat = [s for fold in folds for s in fold]
    if sorted(flat) != sorted(scenarios) or len(folds) < 2:
        raise ValueError("the scenario folds must partition the compared scenarios into >= 2 folds")
    return folds


def _argmax(predicted: np.ndarray, means: np.ndarray, rows: np.ndarray) -> int:
    """The beta index whose predictions (n_beta, S, K) on ``rows`` correlate best with ``means``."""
    r = weighted_pearson(predicted[:, rows].reshape(len(predicted), -1), means[rows].ravel())
    return int(np.nanargmax(r))


def _held_out(predicted, fit_means, folds_rows) -> tuple[np.ndarray, list[int]]:
    """The predictions of each fold at the beta fitted on the other folds: (S, K) and the indices."""
    held = np.empty(predicted.shape[1:])
    chosen = []
    for rows in folds_rows:
        train = np.setdiff1d(np.arange(predicted.shape[1]), rows)
        best = _argmax(predicted, fit_means, train)
        held[rows] = predicted[best, rows]
        chosen.append(best)
    return held, chosen


def _spread(values) -> dict:
    values = np.asarray(values, dtype=float)
    return {"r": float(np.median(values)), "range": (float(values.min()), float(values.max()))}


def cross_validated_beta(predictions_by_beta: Mapping, people: People, quantity: str,
                         scenarios: Sequence[int] | None = None, *, folds=None, splits: int = CV_SPLITS,
                         seed: int = CV_SEED, fixed=None) -> dict:
    """The best beta fitted and scored on disjoint subjects, scenarios, or both (module docstring).

    :param predictions_by_beta: beta -> predictions, each as ``model`` of
        :func:`.people.against.correlation_with_people`.
    :param people, quantity, scenarios: as there.
    :param folds: the leave-out folds of scenarios (:func:`scenario_folds`; default each alone).
    :param splits, seed: the subject halvings (:func:`subject_halves`).
    :param fixed: predictions at a beta chosen beforehand (e.g. the authors'), scored on the
        same evaluation data as the baseline (``r_fixed``), or None.
    :returns: ``{"subjects", "scenarios", "both"}``, each ``{"r", "range", "betas", "r_fixed",
        "r_fixed_range"}``: the held-out r (median over the 2 x ``splits`` evaluation halves and its
        range; "scenarios" uses every subject, so one value), the fitted betas (None where the
        predictions do not depend on beta), and the fixed predictions' r on the same data.
    """
    chosen = _scenarios(people, scenarios)
    betas = [float(b) for b in predictions_by_beta]
    predicted = np.stack([_model_rows(p, people, chosen) for p in predictions_by_beta.values()])
    beta_free = np.ptp(predicted, axis=0).max() <= BETA_FREE_TOLERANCE
    index = {s: j for j, s in enumerate(chosen)}
    folds_rows = [np.array([index[s] for s in fold]) for fold in scenario_folds(chosen, folds)]
    fixed = None if fixed is None else _model_rows(fixed, people, chosen)
    n = len(people.subjects)

    def means_of(subjects) -> np.ndarray:
        weights = np.zeros((1, n))
        weights[0, subjects] = 1.0
        return subject_summary(people, quantity, chosen, weights)[0]

    def r_of(pred, means) -> float:
        return float(weighted_pearson(pred.ravel(), means.ravel()))

    def beta_of(k):
        return None if beta_free else betas[k]

    everyone = means_of(np.arange(n))
    held, picks = _held_out(predicted, everyone, folds_rows)
    out = {"scenarios": {"r": r_of(held, everyone), "range": None, "betas": [beta_of(k) for k in picks],
                         "r_fixed": None if fixed is None else r_of(fixed, everyone), "r_fixed_range": None}}
    by_subjects, by_both, fixed_r, fit_betas, both_betas = [], [], [], [], []
    for tuning, evaluation in subject_halves(n, splits, seed):
        fit_means, eval_means = means_of(tuning), means_of(evaluation)
        best = _argmax(predicted, fit_means, np.arange(len(chosen)))
        by_subjects.append(r_of(predicted[best], eval_means))
        fit_betas.append(beta_of(best))
        held, picks = _held_out(predicted, fit_means, folds_rows)
        by_both.append(r_of(held, eval_means))
        both_betas += [beta_of(k) for k in picks]
        if fixed is not None:
            fixed_r.append(r_of(fixed, eval_means))
    fixed_spread = _spread(fixed_r) if fixed_r else {"r": None, "range": None}
    for key, values, chosen_betas in (("subjects", by_subjects, fit_betas), ("both", by_both, both_betas)):
        out[key] = {**_spread(values), "betas": chosen_betas, "r_fixed": fixed_spread["r"],
                    "r_fixed_range": fixed_spread["range"]}
    return out
