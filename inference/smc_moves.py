"""SMC's particles under its two execution plans, and their Metropolis-Hastings moves.

Used by :func:`ppl_ige.inference.smc.smc` (whose module docstring describes the algorithm):
a static model's particles keep their (N, T) table of step log-probabilities; a general
model's re-run the model up to each step. Both move latents after a resampling by
independence proposals from the prior (discrete sites) or a Gaussian random walk in the
unconstrained space (continuous sites), accepted on all steps so far (Chopin 2002).
"""

from __future__ import annotations

import math

import torch
from torch.distributions import biject_to

from .particles import (
    is_discrete,
    is_latent,
    is_step,
    per_particle,
    run_particles,
    site_values,
    static_run,
    take,
)

__all__ = ["StaticParticles", "GeneralParticles"]


def _scores(trace, num, mpn, moved, upto):
    """Per particle: log joint of the run's sites (observations up to step ``upto``), less the
    moved sites' own prior terms (their proposal), shape (num,)."""
    total = torch.zeros(num, dtype=torch.float64)
    count = 0
    for name, site in trace.nodes.items():
        if is_step(site):
            if count > upto:
                break
            count += 1
        elif not is_latent(site) or name in moved:
            continue
        total += per_particle(site["log_prob"], num, mpn).double()
    return total


def _random_walk(values: dict, sites: dict, names: list, mpn: int, n: int):
    """Gaussian random-walk proposals for continuous sites, in their unconstrained space.

    Each site's value z maps to u = T^{-1}(z) (``biject_to`` of its support); u' = u + s e,
    e ~ N(0, I), with s the particles' std of u per coordinate times 2.38 / sqrt(d)
    (Roberts, Gelman & Gilks 1997). Returns the proposed values and the log Jacobian
    correction log|dT(u')| - log|dT(u)| per particle, (n,).
    """
    proposed, log_jac = dict(values), torch.zeros(n, dtype=torch.float64)
    for k in names:
        fn = sites[k]["fn"]
        transform = biject_to(fn.support)
        z = torch.as_tensor(values[k])
        u = transform.inv(z)
        flat = site_values({"value": u, "fn": fn}, mpn)
        scale = flat.std(0).clamp_min(1e-6) * 2.38 / math.sqrt(flat[0].numel())
        right = u.dim() - len(fn.event_shape) - mpn
        u_new = u + torch.randn_like(u) * scale.reshape(u.shape[right:])
        z_new = transform(u_new)
        proposed[k] = z_new
        log_jac += per_particle(transform.log_abs_det_jacobian(u_new, z_new), n, mpn).double()
        log_jac -= per_particle(transform.log_abs_det_jacobian(u, z), n, mpn).double()
    return proposed, log_jac


def _kernels(moved: list, sites: dict) -> tuple[list, list]:
    """Split the moved sites: discrete ones move by prior proposals, continuous by random walk."""
    discrete = [k for k in moved if is_discrete(sites[k])]
    return discrete, [k for k in moved if k not in discrete]


class StaticParticles:
    """Particles of a static model: latent values and their (N, T) table of step log-probabilities."""

    def __init__(self, model, args, kwargs, n, mpn, latent, steps, sites, moved, dedupe, batch_size):
        self.call = (model, args, kwargs, n, mpn, latent, steps, sites)
        self.moved, self.options = moved, dict(dedupe=dedupe, batch_size=batch_size, memo={})
        self.values, self.table, self.latent_lp, _ = static_run(*self.call, **self.options)

    def increment(self, t):
        return self.table[:, t]

    def take(self, index):
        self.values = take(self.values, self.call[7], index, self.call[4])
        self.table = self.table[index]
        self.latent_lp = {k: v[index] for k, v in self.latent_lp.items()}

    def _score(self, table, latent_lp, t, exclude):
        kept = [v for k, v in latent_lp.items() if k not in exclude]
        return table[:, : t + 1].sum(-1) + sum(kept, torch.zeros(table.shape[0], dtype=torch.float64))

    def _accept(self, values, table, latent_lp, log_ratio, names):
        sites, mpn = self.call[7], self.call[4]
        accept = torch.rand(log_ratio.shape, dtype=torch.float64).log() < log_ratio
        for k in names:
            self.values[k] = _where_particles(accept, values[k], self.values[k], sites[k], mpn)
        self.table = torch.where(accept.unsqueeze(-1), table, self.table)
        self.latent_lp = {k: torch.where(accept, latent_lp[k], v) for k, v in self.latent_lp.items()}
        return float(accept.double().mean())

    def move(self, t) -> float:
        """Metropolis-Hastings moves of the moved latents (discrete: independence from the prior;
        continuous: random walk); the mean acceptance rate."""
        sites, mpn, n = self.call[7], self.call[4], self.call[3]
        discrete, continuous = _kernels(self.moved, sites)
        rates = []
        if discrete:
            fixed = {k: v for k, v in self.values.items() if k not in discrete}
            values, table, latent_lp, _ = static_run(*self.call, fixed=fixed, **self.options)
            log_ratio = (self._score(table, latent_lp, t, discrete)
                         - self._score(self.table, self.latent_lp, t, discrete))
            rates.append(self._accept(values, table, latent_lp, log_ratio, discrete))
        if continuous:
            proposed, log_jac = _random_walk(self.values, sites, continuous, mpn, n)
            values, table, latent_lp, _ = static_run(*self.call, fixed=proposed, **self.options)
            log_ratio = (self._score(table, latent_lp, t, ()) - self._score(self.table, self.latent_lp, t, ())
                         + log_jac)
            rates.append(self._accept(values, table, latent_lp, log_ratio, continuous))
        return sum(rates) / len(rates)


class GeneralParticles:
    """Particles of a model with latents between its steps: each step re-runs the model up to it."""

    def __init__(self, model, args, kwargs, n, mpn, static, sites, moved):
        self.call = (model, args, kwargs, n, mpn)
        self.sites, self.moved = sites, moved
        head = run_particles(model, args, kwargs, n, mpn, stop_after_site=static[-1]) if static else None
        self.values = {k: head.nodes[k]["value"] for k in static} if static else {}
        self.scores = {}

    def _record_scores(self, trace, t):
        discrete, _ = _kernels(self.moved, self.sites)
        n, mpn = self.call[3], self.call[4]
        self.scores = {"prior": _scores(trace, n, mpn, discrete, t), "all": _scores(trace, n, mpn, (), t)}

    def increment(self, t):
        model, args, kwargs, n, mpn = self.call
        trace = run_particles(model, args, kwargs, n, mpn, values=self.values, stop_after=t)
        for name, site in trace.nodes.items():
            if is_latent(site) and name not in self.values:
                self.values[name] = site["value"]
        step = [site for site in trace.nodes.values() if is_step(site)][t]
        if self.moved:
            self._record_scores(trace, t)
        return per_particle(step["log_prob"], n, mpn).double()

    def take(self, index):
        self.values = take(self.values, self.sites, index, self.call[4])
        self.scores = {k: v[index] for k, v in self.scores.items()}

    def move(self, t) -> float:
        model, args, kwargs, n, mpn = self.call
        present = [k for k in self.moved if k in self.values]
        discrete, continuous = _kernels(present, self.sites)
        rates = []
        for names in (discrete, continuous):
            if not names:
                continue
            if names is discrete:
                fixed = {k: v for k, v in self.values.items() if k not in names}
                prop = run_particles(model, args, kwargs, n, mpn, values=fixed, stop_after=t)
                log_ratio = _scores(prop, n, mpn, names, t) - self.scores["prior"]
            else:
                proposed, log_jac = _random_walk(self.values, self.sites, names, mpn, n)
                prop = run_particles(model, args, kwargs, n, mpn, values=proposed, stop_after=t)
                log_ratio = _scores(prop, n, mpn, (), t) - self.scores["all"] + log_jac
            accept = torch.rand(n, dtype=torch.float64).log() < log_ratio
            for k in names:
                new_value = prop.nodes[k]["value"]
                self.values[k] = _where_particles(accept, new_value, self.values[k], self.sites[k], mpn)
            old = dict(self.scores)
            self._record_scores(prop, t)
            self.scores = {k: torch.where(accept, v, old[k]) for k, v in self.scores.items()}
            rates.append(float(accept.double().mean()))
        return sum(rates) / len(rates) if rates else float("nan")


def _where_particles(accept: torch.Tensor, new: torch.Tensor, old: torch.Tensor, site, mpn: int):
    """Per particle, ``new`` where accepted else ``old`` (trace-shaped values)."""
    d = mpn + 1 + len(site["fn"].event_shape)
    new, old = torch.as_tensor(new), torch.as_tensor(old)
    shape = torch.broadcast_shapes(new.shape, old.shape)
    mask = accept.reshape((-1,) + (1,) * (d - 1)) if len(shape) >= d else accept
    return torch.where(mask, new, old)
