"""What a fit predicts, and how well it predicts people it has not seen.

* :func:`expected_ratings`: the model's mean rating per (scenario, option), E[y] = lowest +
  Σ_{k=1}^{L-1} P(y ≥ k), for the fitted subjects or for new subjects drawn from the group
  (the posterior predictive of a held-out person).
* :func:`psis_loo`: Pareto-smoothed importance-sampling leave-one-out (Vehtari, Gelman & Gabry
  2017; ``arviz.loo``) over (subject, scenario) units, every rating of a subject in a scenario
  left out together.
* :func:`cross_validate`: k-fold cross-validation over subjects (each fold's subjects predicted
  as new members of the group fitted to the others) or over scenarios (each fold's scenarios
  predicted for every subject from the fit to the other scenarios), with the held-out elpd
  (scenario folds) and the Pearson r between the cross-validated predictions and people's mean
  ratings, each summarized as Baker et al. (2017) did (desires: the mean; a distribution's
  ratings: the mean less the scale's bottom, normalized per scenario).
"""

from __future__ import annotations

import math

import numpy as np
import torch

from .generative import derived, log_likelihood, model_predictions
from .inference_fits import Fit
from .ratings import SCALES, Ratings

__all__ = ["expected_ratings", "pointwise_unit_log_lik", "psis_loo", "cross_validate", "summary_r",
           "DRAW_CHUNK"]

DRAW_CHUNK = 250
"""Posterior draws evaluated at once (memory: draws x subjects x columns)."""


def _expected(eta: torch.Tensor, cut: torch.Tensor, lowest: int) -> torch.Tensor:
    """E[y] of an ordered logistic with linear predictor ``eta`` (...) and cutpoints (..., L-1)."""
    return lowest + (1 - torch.sigmoid(cut - eta[..., None])).sum(-1)


def expected_ratings(fit: Fit, ratings: Ratings, table, *, new_subjects: int = 0,
                     seed: int = 0) -> torch.Tensor:
    """The posterior mean of each subject's expected rating, or of a new subject's.

    :param new_subjects: 0: the fitted subjects, (n, C); M > 0: M new subjects per posterior
        draw, drawn from the group distributions, averaged, (C,).
    """
    centre, spread = ratings.centre_spread()
    lowest = SCALES[ratings.experiment][0]
    qcol = torch.cat([torch.full((len(ratings.scenarios) * ratings.n_options[q],), i)
                      for i, q in enumerate(ratings.quantities)])
    gen = torch.Generator().manual_seed(seed)
    flat = fit.flat()
    total, count = 0.0, 0
    n_draws = next(iter(flat.values())).shape[0]
    for i in range(0, n_draws, DRAW_CHUNK):
        values = {k: v[i:i + DRAW_CHUNK] for k, v in flat.items()}
        if new_subjects:
            values = _new_subjects(values, new_subjects, gen, fit.uses_beta)
            if fit.uses_beta and fit.marginal:
                values = _to_nodes(values, table)
        d = derived(values, fit.uses_beta)
        log_beta = (d["log_beta"] if fit.uses_beta
                    else torch.zeros(d["offset"].shape[:-1], dtype=torch.float64))
        m = model_predictions(table, log_beta, centre, spread, fit.standardize)       # (c, n, C)
        eta = d["offset"][..., qcol] + d["log_scale"][..., qcol].exp() * m
        cut = d["cutpoints"][..., qcol, :][:, None]                                   # (c, 1, C, L-1)
        e = _expected(eta, cut, lowest)                                                # (c, n, C)
        total = total + (e.mean(1).sum(0) if new_subjects else e.sum(0))
        count += e.shape[0]
    return total / count


def _new_subjects(values: dict, m: int, gen: torch.Generator, uses_beta: bool) -> dict:
    """Replace the subject-level standard normals by ``m`` fresh draws per posterior draw."""
    out = dict(values)
    c = values["offset_z"].shape[0]
    q = values["offset_z"].shape[-1]
    normal = lambda *shape: torch.randn(*shape, generator=gen, dtype=torch.float64)
    if uses_beta:
        out["beta_z"] = normal(c, m)
    out["offset_z"], out["scale_z"] = normal(c, m, q), normal(c, m, q)
    return out


def _to_nodes(values: dict, table) -> dict:
    """The marginal model's group draws of log beta rounded to the nearest node (its prior)."""
    mu, sd = values["beta_mu"][:, None], values["beta_sd"][:, None]
    i = ((mu + sd * values["beta_z"] - table.x[0]) / table.h).round().clamp(0, len(table.x) - 1).long()
    return dict(values, beta_z=(table.x[i] - mu) / sd)


def pointwise_unit_log_lik(fit: Fit, ratings: Ratings, table) -> tuple[np.ndarray, np.ndarray]:
    """log p(ratings of unit u | draw) for every (subject, scenario) unit with ratings.

    :returns: ``(units, ll)``: the unit ids (subject * S + scenario) and (chains, draws, U).
    """
    units, inverse = torch.unique(ratings.unit, return_inverse=True)
    chains, draws = next(iter(fit.draws.values())).shape[:2]
    flat = fit.flat()
    parts = []
    for i in range(0, chains * draws, DRAW_CHUNK):
        values = {k: v[i:i + DRAW_CHUNK] for k, v in flat.items()}
        ll = log_likelihood(values, ratings, table, fit.standardize)                 # (c, N)
        parts.append(torch.zeros(ll.shape[0], len(units), dtype=torch.float64).index_add_(1, inverse, ll))
    return units.numpy(), torch.cat(parts).reshape(chains, draws, len(units)).numpy()


def psis_loo(fit: Fit, ratings: Ratings, table) -> dict:
    """PSIS-LOO over (subject, scenario) units (``arviz.loo``).

    :returns: ``{"elpd", "se", "p_loo", "n_units", "pareto_k_max", "pareto_k_over_0.7", "idata"}``;
        ``pareto_k_max`` is None where a unit's k could not be estimated (ArviZ gives k = inf when
        the draws are too few for the tail fit, under about 25), and such a unit counts over 0.7.
    """
    import arviz as az

    _, ll = pointwise_unit_log_lik(fit, ratings, table)
    idata = az.from_dict(posterior={"beta_z" if fit.uses_beta else "offset_z":
                                    fit.draws["beta_z" if fit.uses_beta else "offset_z"].numpy()},
                         log_likelihood={"y": ll})
    loo = az.loo(idata, pointwise=True)
    k = np.asarray(loo.pareto_k)
    return {"elpd": float(loo.elpd_loo), "se": float(loo.se), "p_loo": float(loo.p_loo),
            "n_units": int(ll.shape[-1]),
            "pareto_k_max": float(k.max()) if np.isfinite(k).all() else None,
            "pareto_k_over_0.7": int((k > 0.7).sum()), "idata": idata}


def summary_r(predicted: dict, people: dict, experiment: int) -> dict:
    """Pearson r per quantity between predicted and people's mean ratings, both summarized as the
    paper did (module docstring); scenarios where people have no mean are left out.

    :param predicted, people: quantity -> (S, O) mean ratings.
    :returns: quantity -> ``{"r", "r_raw", "n"}`` (r_raw: on the mean ratings themselves).
    """
    lowest = SCALES[experiment][0]
    out = {}
    for q in predicted:
        p, h = np.asarray(predicted[q], float), np.asarray(people[q], float)
        keep = ~np.isnan(h).any(axis=1)
        p, h = p[keep], h[keep]
        raw = float(np.corrcoef(p.ravel(), h.ravel())[0, 1])
        if q != "desire":
            p = (p - lowest) / (p - lowest).sum(1, keepdims=True)
            h = (h - lowest) / (h - lowest).sum(1, keepdims=True)
        out[q] = {"r": float(np.corrcoef(p.ravel(), h.ravel())[0, 1]), "r_raw": raw, "n": int(p.size)}
    return out


def _folds(n: int, k: int, seed: int) -> list[np.ndarray]:
    order = np.random.default_rng(seed).permutation(n)
    return [np.sort(f) for f in np.array_split(order, k)]


def cross_validate(ratings: Ratings, table, fitter, *, over: str, folds: int = 4, seed: int = 0,
                   progress: bool = False) -> dict:
    """k-fold cross-validation (module docstring).

    :param fitter: ``fitter(ratings, table, seed) -> Fit`` (e.g. a partial of :func:`.fit_svi`).
    :param over: "subjects" or "scenarios".
    :returns: ``{"over", "folds", "r": {quantity: {"r", "r_raw", "n"}}, "elpd", "se", "n_units"}``
        (elpd and se only over scenarios: the sum over held-out (subject, scenario) units of
        log E_posterior p(ratings), se = sqrt(U) sd).
    """
    from tqdm import tqdm

    if over not in ("subjects", "scenarios"):
        raise ValueError(f"cross-validation is over 'subjects' or 'scenarios', not {over!r}")
    n = len(ratings.subjects) if over == "subjects" else len(ratings.scenarios)
    if not 2 <= folds <= n:
        raise ValueError(f"{folds} folds over {n} {over}: need 2..{n}")
    predicted = torch.zeros(len(ratings.subjects), ratings.n_columns, dtype=torch.float64)
    pointwise = []
    for f, held in enumerate(tqdm(_folds(n, folds, seed), desc=f"CV over {over}", disable=not progress,
                                  leave=False)):
        held_t = torch.as_tensor(held)
        if over == "subjects":
            train = ratings.select_subjects(np.setdiff1d(np.arange(n), held))
            fit = fitter(train, table, seed + f)
            predicted[held_t] = expected_ratings(fit, train, table, new_subjects=8, seed=seed + f)
        else:
            in_fold = torch.isin(ratings.scenario, held_t)
            fit = fitter(ratings.subset(~in_fold), table, seed + f)
            cols = torch.isin(_column_scenario(ratings), held_t)
            predicted[:, cols] = expected_ratings(fit, ratings, table)[:, cols]
            test = ratings.subset(in_fold)
            _, ll = pointwise_unit_log_lik(fit, test, table)
            ll = ll.reshape(-1, ll.shape[-1])
            pointwise.append(torch.logsumexp(torch.as_tensor(ll), 0).numpy() - math.log(ll.shape[0]))
    answered = _answered(ratings)
    mean_pred = (predicted * answered).sum(0) / answered.sum(0)
    out = {"over": over, "folds": folds,
           "r": summary_r(ratings.split(mean_pred.numpy()), ratings.means(), ratings.experiment)}
    if pointwise:
        pw = np.concatenate(pointwise)
        out.update(elpd=float(pw.sum()), se=float(math.sqrt(len(pw)) * pw.std(ddof=1)), n_units=int(len(pw)))
    return out


def _column_scenario(ratings: Ratings) -> torch.Tensor:
    """(C,) the scenario index of each prediction column."""
    return torch.cat([torch.arange(len(ratings.scenarios)).repeat_interleave(ratings.n_options[q])
                      for q in ratings.quantities])


def _answered(ratings: Ratings) -> torch.Tensor:
    """(n, C) 1 where the subject rated the column."""
    out = torch.zeros(len(ratings.subjects), ratings.n_columns, dtype=torch.float64)
    out[ratings.subject, ratings.column] = 1.0
    return out
