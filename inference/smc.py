"""``smc``: sequential Monte Carlo over a model's steps, with the log evidence kept.

How a model exposes its steps
-----------------------------
A step is an observed sample site; the steps are the observed sites in execution order
(docs/architecture.md, "Sequential models": one site per frame of a reach, per move of an
agent).
Any ordinary Pyro program therefore runs under ``smc`` unchanged:

* global latents first, then one observed site per step (reaching: ``goal``, then
  ``hand_0 .. hand_119``); or
* a ``pyro.markov`` loop whose latents are sampled between the observations (the
  food-truck observer's ``belief_t``, a hidden Markov chain).

An object with Pyro ``SMCFilter``-style ``init(state, ...)`` / ``step(state, y, ...)``
methods becomes such a program with :func:`steps_model`.

The algorithm
-------------
Particles are one vectorized run of the model (``pyro.plate`` over particles). At step t
each particle's weight gains ``log p(y_t | its latents, y_{0:t-1})``, the step's site
log-probability. Where an island's ESS falls below ``ess_threshold * M`` its particles are
resampled systematically (:func:`~ppl_ige.inference.resampling.systematic_resample`) and,
with ``rejuvenate``, moved by Metropolis-Hastings steps that leave p(latents | y_{0:t})
invariant (Chopin 2002's resample-move), so scored on all steps so far: a discrete latent
(the goal) by an independence proposal from its prior, accepted with
``min(1, p(y_{0:t} | z') / p(y_{0:t} | z))``; a continuous one (a target point, a noise
scale) by a Gaussian random walk in its unconstrained space, scaled by the particles'
spread. A particle filter of the goal alone can lose the true goal for good when its
particles die (the lock-in SIPS users report); the move brings it back once the data
favour it.

Two execution plans, chosen from one traced run:

* static: every latent is sampled before the first step (reaching, inverse planning
  over goals). Then each step's log-probability is a function of the latents alone, so one
  run gives the (N, T) table of increments and SMC only gathers its rows; a move costs one
  more run.
* general: latents between steps. The run for step t replays the particles' latents
  (resampled) and stops after step t, so the latents between steps t and t+1 are drawn
  afresh for each resampled particle in the next run; step t costs O(t) model work
  (O(T^2) overall).

The log evidence
----------------
Pyro's ``SMCFilter`` renormalises and drops it; here it is kept as the product over
resampling epochs of the mean incremental weight (Del Moral 2004), which is unbiased for
p(y). Its standard error comes from ``num_islands`` independent populations of
M = N / islands particles (Verge, Dubarry, Del Moral & Moulines 2015's island filter): the
evidence is the mean of the islands' estimates and the standard error of log Z is
``std(Z_k) / (sqrt(islands) mean(Z_k))``. The posterior pools the islands, each weighted
by its evidence.
"""

from __future__ import annotations

import math
import time

import torch
from pyro.contrib.autoname import scope

from .particles import (
    StepRecorder,
    is_discrete,
    plate_nesting,
    run_particles,
    site_order,
    site_values,
    support_of,
    weighted_posterior,
)
from .resampling import effective_sample_size, log_mean_exp, normalize, systematic_resample
from .smc_moves import GeneralParticles, StaticParticles

__all__ = ["smc", "steps_model"]


def steps_model(filter_model):
    """A Pyro program from an ``SMCFilter``-style object with ``init`` and ``step`` methods.

    ``model(observations, *args, **kwargs)`` calls ``filter_model.init(state, *args, **kwargs)``
    once, then ``filter_model.step(state, y, *args, **kwargs)`` for each ``y``, each under its
    own name scope ``step_<t>``, so the sites a step reuses (``"x"``, ``"obs"``) become
    ``step_0/x``, ``step_1/x``, ... The state is a dict the methods read and write.
    """
    for method in ("init", "step"):
        if not callable(getattr(filter_model, method, None)):
            raise TypeError(f"steps_model: {type(filter_model).__name__} has no {method}() method")

    def model(observations, *args, **kwargs):
        state = {}
        filter_model.init(state, *args, **kwargs)
        for t, y in enumerate(observations):
            with scope(prefix=f"step_{t}"):
                filter_model.step(state, y, *args, **kwargs)
        return state

    return model


class _Population:
    """N = islands x M particles: weights, per-island evidence so far, latent values."""

    def __init__(self, islands: int, size: int):
        self.islands, self.size = islands, size
        self.log_w = torch.zeros(islands, size, dtype=torch.float64)
        self.log_z = torch.zeros(islands, dtype=torch.float64)

    def island_evidence(self) -> torch.Tensor:
        """(islands,) log estimates of p(y_{0:t}) so far."""
        return self.log_z + log_mean_exp(self.log_w)

    def pooled_log_weights(self) -> torch.Tensor:
        """(N,) normalised weights pooling the islands, each weighted by its evidence."""
        z = self.island_evidence()
        return (normalize(self.log_w) + (z - z.logsumexp(0)).unsqueeze(-1)).reshape(-1)

    def evidence(self) -> tuple[float, float]:
        """log p(y_{0:t}) (the islands' mean) and its standard error."""
        z = self.island_evidence()
        log_ev = float(log_mean_exp(z))
        if self.islands < 2:
            return log_ev, float("nan")
        scaled = (z - z.max()).exp()
        return log_ev, float(scaled.std() / (math.sqrt(self.islands) * scaled.mean()))

    def resample(self, threshold: float) -> torch.Tensor | None:
        """Resample islands whose ESS < threshold * M; the (N,) ancestor index, or None."""
        low = effective_sample_size(self.log_w) < threshold * self.size
        if not low.any():
            return None
        idx = torch.arange(self.size).expand(self.islands, self.size).clone()
        idx[low] = systematic_resample(self.log_w[low])
        self.log_z[low] += log_mean_exp(self.log_w[low])
        self.log_w[low] = 0.0
        offsets = (torch.arange(self.islands) * self.size).unsqueeze(-1)
        return (idx + offsets).reshape(-1)


def _summaries(values: dict, sites: dict, mpn: int) -> dict:
    return {n: site_values({"value": v, "fn": sites[n]["fn"]}, mpn) for n, v in values.items()}


def _moved_sites(rejuvenate, static: list, latent: list) -> list:
    if rejuvenate is None or rejuvenate is False:
        return []
    if rejuvenate is True:
        return list(static)
    names = [rejuvenate] if isinstance(rejuvenate, str) else list(rejuvenate)
    unknown = [n for n in names if n not in latent]
    if unknown:
        raise ValueError(f"smc: cannot rejuvenate {unknown}: not latent sites of the model; latent: {latent}")
    return names


def smc(model, *args, num_particles: int = 1000, ess_threshold: float = 0.5, rejuvenate=False,
        moves: int = 1, num_islands: int = 10, seed: int | None = None, max_plate_nesting: int | None = None,
        dedupe: bool = True, batch_size: int | None = None, **kwargs):
    """Sequential Monte Carlo through the steps of ``model(*args, **kwargs)``.

    :param num_particles: N, split into ``num_islands`` independent populations of
        N // num_islands (N is rounded down to a multiple of the islands).
    :param ess_threshold: resample an island when its ESS falls below this fraction of its size.
    :param rejuvenate: after each resampling, move latents by Metropolis-Hastings (discrete:
        independence proposals from the prior; continuous: random walk): ``True`` for the
        static latents (those sampled before the first step, e.g. the goal), a site name or
        a list of names, or ``False`` (no moves).
    :param moves: Metropolis-Hastings moves per rejuvenation.
    :param num_islands: independent populations, for the evidence's standard error.
    :param seed: seed for this run's random numbers (the global RNG state is restored).
    :param max_plate_nesting: the model's plate depth (found by one trace if omitted).
    :param dedupe: for static models, score particles with equal latents once
        (``particles.static_run``).
    :param batch_size: for static models, particles per scoring run (bounds memory).
    :returns: :class:`Posterior` (method "smc"): ``step_marginals`` (T, K) and
        ``step_log_evidence`` (T,) after every step, final weighted ``samples`` and
        ``log_weights``, ``ess``, ``log_evidence`` with ``log_evidence_se``; diagnostics
        ``resampled_at`` (steps), ``acceptance`` (rate per move), ``step_ess`` (T,),
        ``step_means`` (site -> (T, ...)), ``step_seconds`` (T,), ``plan`` ("static"/"general").

    Example::

        post = smc(reaching, scene, observed, num_particles=20_000, rejuvenate=True, seed=0)
        post.step_probs("goal")      # (120, 16)
    """
    if not callable(model):
        raise TypeError(f"smc: model must be callable, got {type(model).__name__}")
    if not isinstance(num_islands, int) or num_islands < 1:
        raise ValueError(f"smc: num_islands must be a positive integer, got {num_islands!r}")
    if not isinstance(num_particles, int) or num_particles < 2 * num_islands:
        raise ValueError(f"smc: num_particles must be an integer >= 2 * num_islands = {2 * num_islands}, "
                         f"got {num_particles!r}")
    if not 0.0 <= float(ess_threshold) <= 1.0:
        raise ValueError(f"smc: ess_threshold must be in [0, 1], got {ess_threshold!r}")
    if not isinstance(moves, int) or moves < 1:
        raise ValueError(f"smc: moves must be a positive integer, got {moves!r}")
    with torch.random.fork_rng(), torch.no_grad():
        if seed is not None:
            torch.manual_seed(seed)
        mpn = plate_nesting(model, args, kwargs) if max_plate_nesting is None else max_plate_nesting
        return _run(model, args, kwargs, num_islands, num_particles // num_islands, float(ess_threshold),
                    rejuvenate, moves, mpn, dedupe, batch_size)


def _run(model, args, kwargs, islands, size, threshold, rejuvenate, moves, mpn, dedupe, batch_size):
    n = islands * size
    t_start = time.perf_counter()
    probe = run_particles(model, args, kwargs, 1, mpn)
    order = site_order(probe)
    step_names = [name for name, obs in order if obs]
    if not step_names:
        raise ValueError("smc: the model has no observed site, so no steps to filter over")
    first = order.index((step_names[0], True))
    static = [name for name, _ in order[:first]]
    latent = [name for name, obs in order if not obs]
    if not latent:
        raise ValueError("smc: the model has no latent site to infer")
    moved = _moved_sites(rejuvenate, static, latent)
    sites = {name: probe.nodes[name] for name in latent}
    discrete = {name: support_of(s) for name, s in sites.items() if is_discrete(s)}
    is_static = len(static) == len(latent)
    if is_static:
        particles = StaticParticles(model, args, kwargs, n, mpn, latent, step_names, sites, moved, dedupe,
                                     batch_size)
    else:
        particles = GeneralParticles(model, args, kwargs, n, mpn, static, sites, moved)
    pop = _Population(islands, size)
    recorder, step_evidence, step_seconds = StepRecorder(discrete), [], []
    resampled_at, acceptance = [], []
    num_steps = len(step_names)
    for t in range(num_steps):
        pop.log_w += particles.increment(t).reshape(islands, size)
        recorder.record(pop.pooled_log_weights(), _summaries(particles.values, sites, mpn))
        step_evidence.append(pop.evidence()[0])
        if t < num_steps - 1 or moved:
            index = pop.resample(threshold)
            if index is not None:
                resampled_at.append(t)
                particles.take(index)
                for _ in range(moves if moved else 0):
                    acceptance.append(particles.move(t))
        step_seconds.append(time.perf_counter() - t_start)
    log_ev, se = pop.evidence()
    seconds = torch.tensor(step_seconds)
    diagnostics = dict(resampled_at=resampled_at, acceptance=acceptance, num_islands=islands,
                       plan="static" if is_static else "general", moved=moved,
                       step_seconds=torch.diff(seconds, prepend=torch.zeros(1)))
    return weighted_posterior("smc", pop.pooled_log_weights(), _summaries(particles.values, sites, mpn),
                              discrete, log_ev, se, step_names, recorder, step_evidence, diagnostics)


