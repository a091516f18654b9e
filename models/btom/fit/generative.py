"""The hierarchical generative model of people's ratings (its fits by Pyro's SVI and NUTS:
:mod:`.inference_fits`; both under one name: :mod:`.hierarchical`).

Each subject i has a rationality β_i (how rational it takes the agent to be) and, per
quantity q, a rating offset a_{i,q} and scale b_{i,q} (:mod:`.ratings`), drawn from group
distributions, written non-centred (the sites z, u, v):

    log β_i = μ_β + σ_β z_i,               μ_β ~ N(log 2, 1), σ_β ~ HalfNormal(1),
    a_{i,q} = σ_{a,q} u_{i,q},             σ_{a,q} ~ HalfNormal(1),
    log b_{i,q} = μ_{b,q} + σ_{b,q} v_{i,q}, μ_{b,q} ~ N(1, 1), σ_{b,q} ~ HalfNormal(0.5),
    c_q = c_{q,1} + cumsum(0, exp g_q),    c_{q,1} ~ N(-2, 2), g_q ~ N(log(5 / (L-2)), 1),
    z, u, v ~ N(0, 1);  y ~ OrderedLogistic(η, c_q), η = a + b m_q(β_i),

    m_q(β) = (μ_q(β) - mean_q μ_q(β)) / sd_q μ_q(β)     (``standardize=True``, the default)

with the mean and the (population) sd over quantity q's columns (every scenario and option of
the table): the predictions standardized at each beta, so that b is rating logits per sd of the
prediction at every beta and beta only sets the predictions' shape (their pattern across
scenarios). Without standardizing (``standardize=False``, the model before issue 28's NUTS
diagnosis) m_q = (μ_q(β) - centre_q) / spread_q with fixed constants (:mod:`.ratings`): as
β -> 0 the predictions flatten like β, so a scale growing like 1/β made up for a near-random
observer, and β traded off against b and a along a curved ridge (NUTS's chains split there).
Per β the two are the same affine family of η in μ, so the likelihood maximized over (a, b) is
the same; only what the priors on a and b mean differs.

Standardizing alone leaves the posterior bimodal in some subjects' β: the shape of the
predictions as β -> 0 (the first-order effect of the actions) fits them better than the shape
at β ≈ 0.5, with a valley between. So by default (``marginal=True``, :mod:`.marginal`) log β_i
lies on the table's nodes, P(log β_i = x_g) the group normal N(μ_β, σ_β) rounded to the nearest
node, and is summed out of the likelihood; z_i is not sampled, and each draw's β_i is drawn
afterwards from its exact conditional (beta_z = (x_g - μ_β) / σ_β in the draws).

The offsets and log scales can be sampled centred (``centred=True``; the default,
:data:`CENTRED`, is the non-centred form above): a_{i,q} ~ N(0, σ_{a,q}) and log b_{i,q} ~
N(μ_{b,q}, σ_{b,q}) are then the sites "offset" and "log_scale", and u, v are computed from them
(the same model; a fit's draws are of u and v all the same, :func:`to_standard_sites`). Each
subject gives about 215 ratings per quantity, so its offset and scale are pinned down by its own
data, the regime where the centred form mixes better (Papaspiliopoulos, Roberts & Sköld 2007;
Betancourt & Girolami 2015): on Experiment 1 NUTS's smallest bulk ESS rose from 91-269 to
534-596 over three seeds and its CPU time fell by about a third, but R-hat < 1.01 on every seed was not
reached either way (benchmarks/results_fit_food_trucks.md). ``centred="offset"`` or ``"scale"``
centres one of the two.

The observer's own inference over desires, beliefs and worlds is enumerated exactly inside
μ(β) (:class:`.table.BetaTable` of the exact predictors). A model without beta (the motion
heuristic, :class:`.table.FixedPredictions`) has no β sites.
"""

from __future__ import annotations

import math

import pyro
import pyro.distributions as dist
import torch

from .marginal import node_log_lik, node_log_weights, sample_nodes
from .ratings import Ratings

__all__ = ["ratings_model", "derived", "log_likelihood", "latent_sites",
           "model_predictions", "standardized", "STANDARDIZE", "MARGINAL", "CENTRED", "LOG_BETA_FLOOR",
           "with_beta_draws", "centred_sites", "to_standard_sites", "amplitude_shift"]

STANDARDIZE = True
"""The default model: predictions standardized per beta (module docstring)."""
MARGINAL = True
"""The default model: each subject's log beta on the table's nodes, summed out (:mod:`.marginal`)."""
CENTRED = False
"""The default model's form of the offsets and scales (:func:`centred_sites`)."""
LOG_BETA_FLOOR = -25.0
"""Standardized predictions take log beta at least this (beta 1.4e-11): below, the table's
continuation's deviations from the beta = 0 limit (like β) are lost to float64 rounding; its
standardized shape has reached that limit long before (to ~1e-9)."""


def model_predictions(table, log_beta: torch.Tensor, centre: torch.Tensor, spread: torch.Tensor,
                      standardize: bool = STANDARDIZE) -> torch.Tensor:
    """m (..., C): the predictions at ``log_beta`` (...,) in the units the rating scale multiplies.

    ``standardize``: per quantity, (μ - mean) / sd over that quantity's columns (population sd,
    at each beta of ``log_beta`` separately); otherwise (μ - centre) / spread, centre and spread
    (C,) fixed (:meth:`.ratings.Ratings.centre_spread`).
    """
    if not standardize:
        return (table(log_beta) - centre) / spread
    return standardized(table, table(log_beta.clamp(min=LOG_BETA_FLOOR) if table.uses_beta else log_beta))


def standardized(table, mu: torch.Tensor) -> torch.Tensor:
    """(..., C) predictions ``mu`` standardized per quantity over its columns (population sd)."""
    parts, start = [], 0
    for q in table.quantities:
        block = mu[..., start:start + table.n_scenarios * table.n_options[q]]
        start += block.shape[-1]
        centred = block - block.mean(-1, keepdim=True)
        parts.append(centred / centred.square().mean(-1, keepdim=True).sqrt())
    return torch.cat(parts, -1)


def centred_sites(centred: bool | str) -> tuple[bool, bool]:
    """(offset centred, scale centred) of the option ``centred``: True (or "both"), "offset",
    "scale", or False (neither: the non-centred sites u, v)."""
    if centred not in (True, False, "both", "offset", "scale"):
        raise ValueError(f"centred must be True, False, 'both', 'offset' or 'scale', got {centred!r}")
    return centred in (True, "both", "offset"), centred in (True, "both", "scale")


def latent_sites(table, amplitude: bool = False, marginal: bool = False,
                 centred: bool | str = False) -> tuple[str, ...]:
    """The model's sample sites, in order (``amplitude``: "scale_amp" in place of "scale_z";
    ``marginal``: no "beta_z", summed out; ``centred``: "offset" and/or "log_scale" in place of
    "offset_z" and "scale_z", :func:`centred_sites`). A fit's draws have the sites of
    ``latent_sites(table)`` (:func:`to_standard_sites`)."""
    beta = ("beta_mu", "beta_sd") + (() if marginal else ("beta_z",)) if table.uses_beta else ()
    c_offset, c_scale = centred_sites(centred)
    last = "scale_amp" if amplitude and table.uses_beta else "log_scale" if c_scale else "scale_z"
    return beta + ("cut0", "log_gaps", "offset_sd", "scale_mu", "scale_sd",
                   "offset" if c_offset else "offset_z", last)


def to_standard_sites(values: dict) -> dict:
    """``values`` (any leading batch shape) with the centred sites turned into the standard ones:
    u = a / σ_a ("offset" -> "offset_z") and v = (log b - μ_b) / σ_b ("log_scale" -> "scale_z")."""
    out = dict(values)
    if "offset" in out:
        out["offset_z"] = out.pop("offset") / out["offset_sd"][..., None, :]
    if "log_scale" in out:
        mu, sd = out["scale_mu"][..., None, :], out["scale_sd"][..., None, :]
        out["scale_z"] = (out.pop("log_scale") - mu) / sd
    return out


def amplitude_shift(values: dict, table, centre: torch.Tensor, spread: torch.Tensor,
                    quantities) -> torch.Tensor:
    """log r_q(β_i) / σ_{b,q}, (..., n, Q): r_q(β) = sqrt(mean over q's columns of m_q(β)^2), the
    size of the centred predictions, which tends to 0 like β as β -> 0 (centre is the uniform
    observer's prediction), so that b r_q(β) is what a subject's ratings identify at any β."""
    log_beta = values["beta_mu"][..., None] + values["beta_sd"][..., None] * values["beta_z"]
    m = (table(log_beta) - centre) / spread                                          # (..., n, C)
    q_of_column = torch.tensor([quantities.index(q) for q, _, _ in table.columns])
    r = torch.stack([m[..., q_of_column == k].square().mean(-1).sqrt() for k in range(len(quantities))], -1)
    return r.log() / values["scale_sd"][..., None, :]


def ratings_model(ratings: Ratings, table, centre: torch.Tensor, spread: torch.Tensor,
                  amplitude: bool = False, standardize: bool = STANDARDIZE, marginal: bool = MARGINAL,
                  centred: bool | str = CENTRED):
    """The generative model (module docstring); observes ``ratings.y``.

    :param centred: sample a_{i,q} ~ N(0, σ_{a,q}) ("offset") and/or log b_{i,q} ~ N(μ_{b,q},
        σ_{b,q}) ("log_scale") directly (:func:`centred_sites`; the same model, u = a / σ_a and
        v = (log b - μ_b) / σ_b computed from them; Papaspiliopoulos, Roberts & Sköld 2007).

    :param standardize: the predictions standardized per beta (:func:`model_predictions`).
    :param marginal: log β_i on the table's nodes (the group normal rounded to the nearest
        node), summed out of the likelihood (:mod:`.marginal`): no "beta_z" site, the ratings
        enter as one ``pyro.factor`` ("y"); a model without beta ignores it.

    :param amplitude: sample v' = v + log r(β) / σ_b ("scale_amp", a subject's log amplitude
        b r(β) in units of σ_b) in place of v ("scale_z"), v' ~ N(log r(β) / σ_b, 1): the same
        model (v = v' - log r(β) / σ_b is still N(0, 1) given β), but the ridge b β ≈ const that
        a small β opens (the predictions are linear in β there, so only b β is identified) runs
        along β at fixed v'. Its SVI fit finds that ridge where the standard one does not; NUTS's
        chains split between modes all the same (benchmarks/results_fit_food_trucks.md). Only
        without ``standardize`` (whose scale has no ridge to straighten).
    """
    c_offset, c_scale = centred_sites(centred)
    if amplitude and (standardize or marginal or c_scale):
        raise ValueError("the amplitude parameterization is of the continuous, unstandardized, non-centred "
                         "model (standardize=False, marginal=False, centred=False or 'offset')")
    marginal = marginal and table.uses_beta
    n, Q, L = len(ratings.subjects), len(ratings.quantities), ratings.n_levels
    f64 = lambda v: torch.tensor(v, dtype=torch.float64)
    values = {}
    if table.uses_beta:
        values["beta_mu"] = pyro.sample("beta_mu", dist.Normal(f64(math.log(2.0)), f64(1.0)))
        values["beta_sd"] = pyro.sample("beta_sd", dist.HalfNormal(f64(1.0)))
    values["cut0"] = pyro.sample("cut0", dist.Normal(f64(-2.0), f64(2.0)).expand([Q]).to_event(1))
    values["log_gaps"] = pyro.sample("log_gaps", dist.Normal(f64(math.log(5.0 / (L - 2))), f64(1.0))
                                     .expand([Q, L - 2]).to_event(2))
    values["offset_sd"] = pyro.sample("offset_sd", dist.HalfNormal(f64(1.0)).expand([Q]).to_event(1))
    values["scale_mu"] = pyro.sample("scale_mu", dist.Normal(f64(1.0), f64(1.0)).expand([Q]).to_event(1))
    values["scale_sd"] = pyro.sample("scale_sd", dist.HalfNormal(f64(0.5)).expand([Q]).to_event(1))
    with pyro.plate("subjects", n):
        if table.uses_beta and not marginal:
            values["beta_z"] = pyro.sample("beta_z", dist.Normal(f64(0.0), f64(1.0)))
        standard = dist.Normal(f64(0.0), f64(1.0)).expand([n, Q]).to_event(1)
        if c_offset:
            offset = pyro.sample("offset", dist.Normal(f64(0.0), values["offset_sd"]).to_event(1))
            values["offset_z"] = offset / values["offset_sd"]
        else:
            values["offset_z"] = pyro.sample("offset_z", standard)
        if c_scale:
            log_scale = pyro.sample("log_scale",
                                    dist.Normal(values["scale_mu"], values["scale_sd"]).to_event(1))
            values["scale_z"] = (log_scale - values["scale_mu"]) / values["scale_sd"]
        elif amplitude and table.uses_beta:
            shift = amplitude_shift(values, table, centre, spread, ratings.quantities)
            amp = pyro.sample("scale_amp", dist.Normal(shift, f64(1.0)).to_event(1))
            values["scale_z"] = amp - shift
        else:
            values["scale_z"] = pyro.sample("scale_z", standard)
    if marginal:
        pyro.factor("y", _marginal_log_lik(values, ratings, table, centre, spread, standardize))
        return
    eta, cut = _linear_predictor(values, ratings, table, centre, spread, standardize)
    with pyro.plate("ratings", ratings.n):
        pyro.sample("y", dist.OrderedLogistic(eta, cut), obs=ratings.y)


def _node_terms(values: dict, ratings: Ratings, table, centre, spread, standardize: bool):
    """log P(x_g) (..., G), the per-node log-likelihoods (..., G, n) and the node-free rest (...)."""
    with torch.no_grad():        # at the nodes the table is the exact predictor's values
        m = standardized(table, table.values) if standardize else (table.values - centre) / spread
        m_nodes = m[:, ratings.column].float()
    d = derived(values, uses_beta=False)
    per_node, rest = node_log_lik(d["offset"], d["log_scale"], d["cutpoints"], ratings, m_nodes)
    return node_log_weights(table.x, values["beta_mu"], values["beta_sd"]), per_node, rest


def _marginal_log_lik(values, ratings, table, centre, spread, standardize) -> torch.Tensor:
    """log p(y | θ) with every subject's log β summed over the nodes (:mod:`.marginal`), (...)."""
    log_w, per_node, rest = _node_terms(values, ratings, table, centre, spread, standardize)
    return torch.logsumexp(log_w[..., :, None] + per_node, -2).sum(-1) + rest


def with_beta_draws(values: dict, ratings: Ratings, table, standardize: bool = STANDARDIZE, seed: int = 0,
                    chunk: int = 20) -> dict:
    """``values`` (draws (D, ...) of the marginal model's sites) with "beta_z" (D, n) added: each
    draw's log β_i drawn from its exact conditional over the nodes (:func:`.marginal.sample_nodes`),
    as beta_z = (x_g - μ_β) / σ_β."""
    centre, spread = ratings.centre_spread()
    gen = torch.Generator().manual_seed(seed)
    n_draws = values["beta_mu"].shape[0]
    parts = []
    with torch.no_grad():
        for i in range(0, n_draws, chunk):
            v = {k: t[i:i + chunk] for k, t in values.items()}
            log_w, per_node, _ = _node_terms(v, ratings, table, centre, spread, standardize)
            x = table.x[sample_nodes(log_w, per_node, gen)]                             # (c, n)
            parts.append((x - v["beta_mu"][:, None]) / v["beta_sd"][:, None])
    return dict(values, beta_z=torch.cat(parts))


def derived(values: dict, uses_beta: bool = True) -> dict:
    """Per-subject parameters from the sites' values (any leading batch shape).

    :returns: ``{"log_beta": (..., n) or None, "offset": (..., n, Q), "log_scale": (..., n, Q),
        "cutpoints": (..., Q, L-1), "group_log_beta": (...) or None}``.
    """
    gaps = values["log_gaps"].exp()
    cut = torch.cat([values["cut0"][..., None], values["cut0"][..., None] + gaps.cumsum(-1)], -1)
    log_beta = (values["beta_mu"][..., None] + values["beta_sd"][..., None] * values["beta_z"]
                if uses_beta else None)
    return {"log_beta": log_beta, "group_log_beta": values["beta_mu"] if uses_beta else None,
            "offset": values["offset_sd"][..., None, :] * values["offset_z"],
            "log_scale": (values["scale_mu"][..., None, :]
                          + values["scale_sd"][..., None, :] * values["scale_z"]),
            "cutpoints": cut}


def _linear_predictor(values: dict, ratings: Ratings, table, centre, spread, standardize: bool):
    """η (..., N) and the cutpoints of each rating (..., N, L-1)."""
    d = derived(values, table.uses_beta)
    shape = d["offset"].shape[:-1]                                                   # (..., n)
    log_beta = d["log_beta"] if table.uses_beta else torch.zeros(shape, dtype=torch.float64)
    m = model_predictions(table, log_beta, centre, spread, standardize)             # (..., n, C)
    m_obs = m[..., ratings.subject, ratings.column]
    offset = d["offset"][..., ratings.subject, ratings.quantity]
    scale = d["log_scale"][..., ratings.subject, ratings.quantity].exp()
    return offset + scale * m_obs, d["cutpoints"][..., ratings.quantity, :]


def log_likelihood(values: dict, ratings: Ratings, table, standardize: bool = STANDARDIZE) -> torch.Tensor:
    """log p(y_n | the sites' values) for every rating, (..., N) for values with leading (...)."""
    centre, spread = ratings.centre_spread()
    eta, cut = _linear_predictor(values, ratings, table, centre, spread, standardize)
    return dist.OrderedLogistic(eta, cut).log_prob(ratings.y)
