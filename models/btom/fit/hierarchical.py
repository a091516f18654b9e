"""The hierarchical model of people's ratings and its fits by Pyro's SVI and NUTS.

Each subject i has a rationality β_i (how rational it takes the agent to be) and, per
quantity q, a rating offset a_{i,q} and scale b_{i,q} (:mod:`.ratings`), drawn from group
distributions (non-centred, so NUTS sees a well-scaled posterior):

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

The observer's own inference over desires, beliefs and worlds is enumerated exactly inside
μ(β) (:class:`.table.BetaTable` of the exact predictors). A model without beta (the motion
heuristic, :class:`.table.FixedPredictions`) has no β sites.
"""

from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass, field

import pyro
import pyro.distributions as dist
import torch

from .marginal import node_log_lik, node_log_weights, sample_nodes
from .ratings import Ratings

__all__ = ["ratings_model", "derived", "log_likelihood", "Fit", "fit_svi", "fit_nuts", "latent_sites",
           "model_predictions", "standardized", "STANDARDIZE", "MARGINAL", "LOG_BETA_FLOOR",
           "with_beta_draws"]

STANDARDIZE = True
"""The default model: predictions standardized per beta (module docstring)."""
MARGINAL = True
"""The default model: each subject's log beta on the table's nodes, summed out (:mod:`.marginal`)."""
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


def latent_sites(table, amplitude: bool = False, marginal: bool = False) -> tuple[str, ...]:
    """The model's sample sites, in order (``amplitude``: "scale_amp" in place of "scale_z";
    ``marginal``: no "beta_z", summed out). A fit's draws have the sites of the defaults."""
    beta = ("beta_mu", "beta_sd") + (() if marginal else ("beta_z",)) if table.uses_beta else ()
    last = "scale_amp" if amplitude and table.uses_beta else "scale_z"
    return beta + ("cut0", "log_gaps", "offset_sd", "scale_mu", "scale_sd", "offset_z", last)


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
                  amplitude: bool = False, standardize: bool = STANDARDIZE, marginal: bool = MARGINAL):
    """The generative model (module docstring); observes ``ratings.y``.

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
    if amplitude and (standardize or marginal):
        raise ValueError("the amplitude parameterization is of the continuous, unstandardized model "
                         "(standardize=False, marginal=False)")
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
        values["offset_z"] = pyro.sample("offset_z", standard)
        if amplitude and table.uses_beta:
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


@dataclass
class Fit:
    """A fit: posterior draws of every site and how they were made.

    :param method: "svi" or "nuts".
    :param draws: site -> (chains, draws, ...) tensor (SVI: one chain of draws from the guide).
    :param uses_beta: whether the model has beta sites.
    :param diagnostics: NUTS: ``{"divergences", "r_hat_max", "ess_bulk_min", "chains", "warmup",
        "samples"}``; SVI: ``{"elbo_final", "steps", "guide"}``.
    :param timing_s: wall seconds of the fit.
    :param idata: an ``arviz.InferenceData`` of the draws (for summaries and plots).
    :param standardize, marginal: the model's options (:func:`ratings_model`).
    """

    method: str
    draws: dict
    uses_beta: bool
    diagnostics: dict = field(default_factory=dict)
    timing_s: float = 0.0
    idata: object = field(default=None, repr=False)
    guide: object = field(default=None, repr=False)
    standardize: bool = STANDARDIZE
    marginal: bool = MARGINAL

    def flat(self) -> dict:
        """site -> (chains x draws, ...)."""
        return {k: v.reshape((-1,) + v.shape[2:]) for k, v in self.draws.items()}


def _model_args(ratings: Ratings, table):
    centre, spread = ratings.centre_spread()
    return ratings, table, centre, spread


def _standard(values: dict, ratings: Ratings, table, options: dict, seed: int) -> dict:
    """The sites' values with "scale_amp" (``amplitude=True``) turned back into "scale_z", and
    with "beta_z" drawn from its conditional (``marginal=True``, :func:`with_beta_draws`)."""
    if options["marginal"] and table.uses_beta:
        return with_beta_draws(values, ratings, table, options["standardize"], seed)
    if "scale_amp" not in values:
        return values
    centre, spread = ratings.centre_spread()
    out = dict(values)
    out["scale_z"] = out.pop("scale_amp") - amplitude_shift(out, table, centre, spread, ratings.quantities)
    return out


def fit_svi(ratings: Ratings, table, *, steps: int = 2000, lr: float = 0.02, draws: int = 1000,
            seed: int = 0, progress: bool = False, guide: str | None = None, amplitude: bool = False,
            standardize: bool = STANDARDIZE, marginal: bool = MARGINAL) -> Fit:
    """Stochastic variational inference (``pyro.infer.SVI``, ``Trace_ELBO``, Adam with a
    decaying rate) with a multivariate normal guide (``AutoMultivariateNormal``; ``AutoNormal``
    above 400 latent dimensions, e.g. Experiment 2's 176 subjects).

    :param steps: optimization steps; ``draws``: posterior draws taken from the guide.
    :param guide: "mvn" or "normal" (default: by the latent dimension).
    :param amplitude: fit :func:`ratings_model` with ``amplitude`` (the draws are returned in
        the standard sites all the same; needs ``standardize=False, marginal=False``).
    :param standardize, marginal: the model's options (:func:`ratings_model`); with ``marginal``
        the guide is over the continuous sites and each draw's beta is drawn from its
        conditional given them (:func:`with_beta_draws`).
    """
    from pyro.infer import SVI, Trace_ELBO
    from pyro.infer.autoguide import AutoMultivariateNormal, AutoNormal, init_to_median
    from tqdm import tqdm

    if guide not in (None, "mvn", "normal"):
        raise ValueError(f"guide must be 'mvn' or 'normal', got {guide!r}")
    pyro.clear_param_store()
    pyro.set_rng_seed(seed)
    args = _model_args(ratings, table)
    n_latent = (len(ratings.subjects) * (1 + 2 * len(ratings.quantities))
                + len(ratings.quantities) * (ratings.n_levels + 2))
    guide = guide or ("mvn" if n_latent <= 400 else "normal")
    options = {"amplitude": amplitude, "standardize": standardize, "marginal": marginal}
    model = functools.partial(ratings_model, **options)
    auto = (AutoMultivariateNormal if guide == "mvn" else AutoNormal)(model,
                                                                     init_loc_fn=init_to_median(num_samples=15))
    optim = pyro.optim.ClippedAdam({"lr": lr, "lrd": 0.1 ** (1.0 / steps)})
    svi = SVI(model, auto, optim, Trace_ELBO())
    t0 = time.perf_counter()
    losses = []
    for _ in tqdm(range(steps), desc="SVI", disable=not progress, leave=False):
        losses.append(svi.step(*args))
    with torch.no_grad():
        samples = [auto(*args) for _ in range(draws)]
        out = _standard({k: torch.stack([s[k] for s in samples]) for k in latent_sites(table, amplitude,
                                                                                        marginal)},
                        ratings, table, options, seed)
    out = {k: out[k][None] for k in latent_sites(table)}
    tail = losses[-max(1, steps // 10):]
    return Fit("svi", out, table.uses_beta, {"elbo_final": -float(sum(tail) / len(tail)), "steps": steps,
                                             "guide": guide, **options},
               time.perf_counter() - t0, guide=auto, standardize=standardize, marginal=marginal)


def fit_nuts(ratings: Ratings, table, *, warmup: int = 300, samples: int = 500, chains: int = 2,
             seed: int = 0,
             progress: bool = False, init: Fit | None = None, target_accept: float = 0.85,
             svi_steps: int = 1500, amplitude: bool = False, standardize: bool = STANDARDIZE,
             marginal: bool = MARGINAL) -> Fit:
    """The No-U-Turn sampler (``pyro.infer.NUTS``, ``MCMC``) on the model preconditioned by an
    SVI fit's multivariate normal guide (``NeuTraReparam``, Hoffman et al. 2019: the sampler
    moves in the guide's whitened coordinates, where the posterior is close to a standard
    normal, so warm-up finds a large step size at once). ``chains`` chains run one after
    another, each from its own seed and a draw of the guide.

    :param init: the SVI fit (with an "mvn" guide, of the same ``amplitude``) to precondition
        with; None (or another kind) fits one with ``svi_steps`` steps.
    :param amplitude: sample :func:`ratings_model` with ``amplitude`` (draws returned in the
        standard sites); ``standardize``, ``marginal``: as :func:`fit_svi`'s (with ``marginal`` the
        sampler moves in the continuous sites only; R-hat and ESS include the drawn betas).
    :returns: the draws with R-hat, bulk ESS (ArviZ: rank-normalized split R-hat) and the
        number of divergent transitions after warm-up.
    """
    import arviz as az
    from pyro import poutine
    from pyro.infer import MCMC, NUTS
    from pyro.infer.reparam import NeuTraReparam

    t0 = time.perf_counter()
    options = {"amplitude": amplitude, "standardize": standardize, "marginal": marginal}
    if (init is None or init.guide is None or init.diagnostics.get("guide") != "mvn"
            or any(init.diagnostics.get(k, False) != v for k, v in options.items())):
        init = fit_svi(ratings, table, steps=svi_steps, seed=seed, progress=progress, guide="mvn", draws=10,
                       **options)
    args = _model_args(ratings, table)
    names, sampled = latent_sites(table), latent_sites(table, amplitude, marginal)
    per_chain, diverging = [], []
    for c in range(chains):
        pyro.set_rng_seed(seed + 1000 * c)
        neutra = NeuTraReparam(init.guide.requires_grad_(False))
        model = poutine.reparam(functools.partial(ratings_model, **options), config=lambda _: neutra)
        kernel = NUTS(model, target_accept_prob=target_accept, jit_compile=True, ignore_jit_warnings=True)
        mcmc = MCMC(kernel, num_samples=samples, warmup_steps=warmup, disable_progbar=not progress)
        mcmc.run(*args)
        latent = next(v for k, v in mcmc.get_samples().items() if k.endswith("_shared_latent"))
        with torch.no_grad():       # one draw at a time: a batch dimension would collide with the plates
            one = [neutra.transform_sample(z) for z in latent]
            chain = _standard({k: torch.stack([o[k] for o in one]) for k in sampled}, ratings, table, options,
                              seed + 1000 * c)
            per_chain.append({k: chain[k] for k in names})
        flags = torch.zeros(samples, dtype=torch.bool)
        for idx in mcmc.diagnostics()["divergences"]["chain 0"]:
            flags[idx] = True
        diverging.append(flags)
    draws = {k: torch.stack([s[k] for s in per_chain]) for k in names}
    idata = az.from_dict(posterior={k: v.numpy() for k, v in draws.items()},
                         sample_stats={"diverging": torch.stack(diverging).numpy()})
    rhat, ess = az.rhat(idata), az.ess(idata)
    diagnostics = {"divergences": int(torch.stack(diverging).sum()), "chains": chains, "warmup": warmup,
                   "samples": samples, "preconditioner": "NeuTraReparam(AutoMultivariateNormal)",
                   **options,
                   "r_hat_max": float(max(float(rhat[v].max()) for v in rhat.data_vars)),
                   "ess_bulk_min": float(min(float(ess[v].min()) for v in ess.data_vars))}
    return Fit("nuts", draws, table.uses_beta, diagnostics, time.perf_counter() - t0, idata,
               standardize=standardize, marginal=marginal)
