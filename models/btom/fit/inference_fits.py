"""The hierarchical model's fits (:mod:`.generative`) by Pyro's SVI and NUTS.

SVI fits a multivariate normal guide (``AutoMultivariateNormal``) by the ELBO; NUTS (Hoffman &
Gelman 2014) samples the model preconditioned by that guide (``NeuTraReparam``, Hoffman et al.
2019). Both return the draws in the standard sites (:func:`.generative.latent_sites` of the
defaults) whatever form was sampled: amplitude, centred or marginal (:func:`_standard`).
"""

from __future__ import annotations

import functools
import time
from dataclasses import dataclass, field

import pyro
import torch

from .generative import (
    CENTRED,
    MARGINAL,
    STANDARDIZE,
    amplitude_shift,
    latent_sites,
    ratings_model,
    to_standard_sites,
    with_beta_draws,
)
from .nuts_defaults import NUTS_CENTRED, NUTS_CHAINS
from .ratings import Ratings

__all__ = ["Fit", "fit_svi", "fit_nuts", "NUTS_CHAINS", "NUTS_CENTRED"]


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
    :param standardize, marginal, centred: the model's options (:func:`.generative.ratings_model`).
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
    centred: bool | str = CENTRED

    def flat(self) -> dict:
        """site -> (chains x draws, ...)."""
        return {k: v.reshape((-1,) + v.shape[2:]) for k, v in self.draws.items()}


def _model_args(ratings: Ratings, table):
    centre, spread = ratings.centre_spread()
    return ratings, table, centre, spread


def _standard(values: dict, ratings: Ratings, table, options: dict, seed: int) -> dict:
    """The sites' values with "scale_amp" (``amplitude=True``) turned back into "scale_z", the
    centred sites into the standard ones (:func:`.generative.to_standard_sites`), and with
    "beta_z" drawn from its conditional (``marginal=True``, :func:`.generative.with_beta_draws`)."""
    values = to_standard_sites(values)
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
            standardize: bool = STANDARDIZE, marginal: bool = MARGINAL, centred: bool | str = CENTRED) -> Fit:
    """Stochastic variational inference (``pyro.infer.SVI``, ``Trace_ELBO``, Adam with a
    decaying rate) with a multivariate normal guide (``AutoMultivariateNormal``; ``AutoNormal``
    above 400 latent dimensions, e.g. Experiment 2's 176 subjects).

    :param steps: optimization steps; ``draws``: posterior draws taken from the guide.
    :param guide: "mvn" or "normal" (default: by the latent dimension).
    :param amplitude: fit :func:`ratings_model` with ``amplitude`` (the draws are returned in
        the standard sites all the same; needs ``standardize=False, marginal=False``).
    :param standardize, marginal, centred: the model's options (:func:`.generative.ratings_model`);
        with ``marginal``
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
    options = {"amplitude": amplitude, "standardize": standardize, "marginal": marginal, "centred": centred}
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
        sampled = latent_sites(table, amplitude, marginal, centred)
        out = _standard({k: torch.stack([s[k] for s in samples]) for k in sampled}, ratings, table, options,
                        seed)
    out = {k: out[k][None] for k in latent_sites(table)}
    tail = losses[-max(1, steps // 10):]
    return Fit("svi", out, table.uses_beta, {"elbo_final": -float(sum(tail) / len(tail)), "steps": steps,
                                             "guide": guide, **options},
               time.perf_counter() - t0, guide=auto, standardize=standardize, marginal=marginal,
               centred=centred)


def fit_nuts(ratings: Ratings, table, *, warmup: int = 300, samples: int = 500, chains: int = NUTS_CHAINS,
             seed: int = 0,
             progress: bool = False, init: Fit | None = None, target_accept: float = 0.85,
             svi_steps: int = 1500, amplitude: bool = False, standardize: bool = STANDARDIZE,
             marginal: bool = MARGINAL, centred: bool | str = NUTS_CENTRED, full_mass: bool = False,
             processes: int | None = None) -> Fit:
    """The No-U-Turn sampler (``pyro.infer.NUTS``, ``MCMC``) on the model preconditioned by an
    SVI fit's multivariate normal guide (``NeuTraReparam``, Hoffman et al. 2019: the sampler
    moves in the guide's whitened coordinates, where the posterior is close to a standard
    normal, so warm-up finds a large step size at once). Chain c starts from its own seed
    (``seed + 1000 c``) and a draw of the guide; the chains run in ``processes`` forked worker
    processes at once (:mod:`.parallel_chains`), with the same draws as one after another.

    :param init: the SVI fit (with an "mvn" guide, of the same options) to precondition
        with; None (or another kind, e.g. a fit in the other form of ``centred``) fits one with
        ``svi_steps`` steps.
    :param amplitude: sample :func:`.generative.ratings_model` with ``amplitude`` (draws returned
        in the standard sites); ``standardize``, ``marginal``, ``centred``: as :func:`fit_svi`'s (but
        ``centred`` defaults to :data:`NUTS_CENTRED`; with
        ``marginal`` the sampler moves in the continuous sites only; R-hat and ESS are of the
        standard sites, the drawn betas included).
    :param target_accept: NUTS's target acceptance probability (its step-size adaptation);
        ``full_mass``: adapt a dense mass matrix in the guide's whitened coordinates (else diagonal).
    :param processes: chains sampled at once (default: one per chain, at most the CPUs this
        process may use; 1: one after another here; where ``fork`` is not a start method, 1).
    :returns: the draws with R-hat, bulk ESS (ArviZ: rank-normalized split R-hat) and the
        number of divergent transitions after warm-up.
    """
    import arviz as az

    from .parallel_chains import ChainJob, run_chains

    t0 = time.perf_counter()
    options = {"amplitude": amplitude, "standardize": standardize, "marginal": marginal, "centred": centred}
    if (init is None or init.guide is None or init.diagnostics.get("guide") != "mvn"
            or any(init.diagnostics.get(k, False) != v for k, v in options.items())):
        init = fit_svi(ratings, table, steps=svi_steps, seed=seed, progress=progress, guide="mvn", draws=10,
                       **options)
    job = ChainJob(functools.partial(_sample_chain, ratings, table, init.guide, options, warmup, samples,
                                     target_accept, full_mass), seed)
    per_chain, diverging, used = run_chains(job, chains, processes, progress)
    names = latent_sites(table)
    draws = {k: torch.stack([s[k] for s in per_chain]) for k in names}
    idata = az.from_dict(posterior={k: v.numpy() for k, v in draws.items()},
                         sample_stats={"diverging": torch.stack(diverging).numpy()})
    rhat, ess = az.rhat(idata), az.ess(idata)
    diagnostics = {"divergences": int(torch.stack(diverging).sum()), "chains": chains, "warmup": warmup,
                   "samples": samples, "preconditioner": "NeuTraReparam(AutoMultivariateNormal)",
                   "target_accept": target_accept, "full_mass": full_mass, "processes": used, **options,
                   "r_hat_max": float(max(float(rhat[v].max()) for v in rhat.data_vars)),
                   "ess_bulk_min": float(min(float(ess[v].min()) for v in ess.data_vars))}
    return Fit("nuts", draws, table.uses_beta, diagnostics, time.perf_counter() - t0, idata,
               standardize=standardize, marginal=marginal, centred=centred)


def _sample_chain(ratings: Ratings, table, guide, options: dict, warmup: int, samples: int,
                  target_accept: float, full_mass: bool, chain_seed: int, progress: bool = False):
    """One NUTS chain from ``chain_seed``: (site -> (samples, ...) draws in the standard sites,
    (samples,) bool divergent transitions)."""
    from pyro import poutine
    from pyro.infer import MCMC, NUTS
    from pyro.infer.reparam import NeuTraReparam

    args = _model_args(ratings, table)
    pyro.set_rng_seed(chain_seed)
    neutra = NeuTraReparam(guide.requires_grad_(False))
    model = poutine.reparam(functools.partial(ratings_model, **options), config=lambda _: neutra)
    kernel = NUTS(model, target_accept_prob=target_accept, jit_compile=True, ignore_jit_warnings=True,
                  full_mass=full_mass)
    mcmc = MCMC(kernel, num_samples=samples, warmup_steps=warmup, disable_progbar=not progress)
    mcmc.run(*args)
    latent = next(v for k, v in mcmc.get_samples().items() if k.endswith("_shared_latent"))
    sampled = latent_sites(table, options["amplitude"], options["marginal"], options["centred"])
    with torch.no_grad():       # one draw at a time: a batch dimension would collide with the plates
        one = [neutra.transform_sample(z) for z in latent]
        chain = _standard({k: torch.stack([o[k] for o in one]) for k in sampled}, ratings, table, options,
                          chain_seed)
    flags = torch.zeros(samples, dtype=torch.bool)
    for idx in mcmc.diagnostics()["divergences"]["chain 0"]:
        flags[idx] = True
    return {k: chain[k] for k in latent_sites(table)}, flags
