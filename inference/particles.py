"""Running a model on a population of particles, and summarising weighted particles.

Shared by :func:`~ppl_ige.inference.importance` and :func:`~ppl_ige.inference.smc`.

A population of N particles is one vectorized run of the model inside a
``pyro.plate("_particles", N)`` placed left of the model's own plates (dimension
``-1 - max_plate_nesting``), as Pyro's ``vectorized_importance_weights`` does: every
sample site then carries N values along that dimension, and every log-probability is a
tensor with the particles on that dimension. The model must broadcast over a leading
batch dimension (docs/architecture.md, "Batching"); the engine's primitives do.

The model's steps are its observed sample sites in execution order (docs/architecture.md,
"Sequential models"); ``pyro.deterministic`` sites are not steps.
"""

from __future__ import annotations

import pyro
import torch
from pyro import poutine
from pyro.poutine.messenger import Messenger
from pyro.poutine.util import site_is_subsample

from .posterior import Posterior
from .resampling import effective_sample_size, normalize

PARTICLE_PLATE = "_particles"


class _Stop(Exception):
    """Raised by :class:`StopAfterStep` to end a model run early."""


class StopAfterStep(Messenger):
    """End the run at the first sample site after the observed site of step ``step`` (0-based).

    The trace then holds every site up to and including step ``step``'s observation, and
    no latent that comes after it: those are drawn in the next step's run, after resampling.
    """

    def __init__(self, step: int):
        super().__init__()
        self.step = step
        self.count = 0

    def _pyro_sample(self, msg):
        if self.count > self.step:
            raise _Stop()
        if is_step(msg):
            self.count += 1


class StopAfterSite(Messenger):
    """End the run right after the sample site ``name`` (the last latent before the steps)."""

    def __init__(self, name: str):
        super().__init__()
        self.name = name

    def _postprocess_message(self, msg):
        if msg["type"] == "sample" and msg["name"] == self.name:
            raise _Stop()


class ReplayValues(Messenger):
    """Give the latent sites named in ``values`` those values instead of sampling them.

    A lighter ``poutine.replay`` that takes a plain dict ``{site: tensor}``; observed
    sites are left alone.
    """

    def __init__(self, values: dict):
        super().__init__()
        self.values = values

    def _pyro_sample(self, msg):
        if msg["is_observed"] or msg["name"] not in self.values:
            return
        msg["value"] = self.values[msg["name"]]
        msg["done"] = True


def is_step(site) -> bool:
    """Whether a sample site is one of the model's steps (an observed, non-deterministic site)."""
    return (site["type"] == "sample" and site["is_observed"]
            and not site["infer"].get("_deterministic", False))


def is_latent(site) -> bool:
    """Whether a site is a latent sample site (what the samplers propose); plates' subsample
    sites are not."""
    return site["type"] == "sample" and not site["is_observed"] and not site_is_subsample(site)


def plate_nesting(model, args, kwargs) -> int:
    """The model's plate depth, from one run (as Pyro's ``_guess_max_plate_nesting``)."""
    trace = poutine.trace(poutine.block(model, hide_fn=lambda m: False)).get_trace(*args, **kwargs)
    depth = 0
    for site in trace.nodes.values():
        if site["type"] == "sample":
            depth = max(depth, sum(1 for f in site["cond_indep_stack"] if f.vectorized))
    return depth


def run_particles(model, args, kwargs, num: int, max_plate_nesting: int, values: dict | None = None,
                  stop_after: int | None = None, stop_after_site: str | None = None):
    """Trace one vectorized run of ``model`` on ``num`` particles.

    :param values: latent site -> particle values to replay (shape as in a trace).
    :param stop_after: end the run after the observed site of this step.
    :param stop_after_site: end the run right after this sample site.
    :returns: the ``pyro.poutine.Trace``, log-probabilities computed.
    """
    fn = model
    if stop_after is not None:
        fn = StopAfterStep(stop_after)(fn)
    if stop_after_site is not None:
        fn = StopAfterSite(stop_after_site)(fn)
    if values:
        fn = ReplayValues(values)(fn)
    tracer = poutine.trace(fn)
    try:
        with pyro.plate(PARTICLE_PLATE, num, dim=-1 - max_plate_nesting):
            tracer(*args, **kwargs)
    except _Stop:
        pass
    trace = tracer.trace
    trace.compute_log_prob()
    return trace


def site_order(trace) -> list:
    """``(name, is_step)`` for the latent and step sites of a trace, in execution order."""
    return [(name, is_step(s)) for name, s in trace.nodes.items() if is_step(s) or is_latent(s)]


def take(values: dict, sites: dict, index: torch.Tensor, max_plate_nesting: int) -> dict:
    """Trace-shaped particle values taken at ``index`` along the particle dimension."""
    out = {}
    for name, v in values.items():
        v = torch.as_tensor(v)
        d = max_plate_nesting + 1 + len(sites[name]["fn"].event_shape)
        out[name] = v if v.dim() < d or v.shape[-d] == 1 else v.index_select(v.dim() - d, index)
    return out


MEMO_LIMIT = 200_000
"""Most latent values a :func:`static_run` memo keeps (rows of T step log-probabilities)."""


def static_run(model, args, kwargs, num: int, max_plate_nesting: int, latent: list, steps: list,
               sites: dict, fixed: dict | None = None, dedupe: bool = True, batch_size: int | None = None,
               memo: dict | None = None):
    """Particles of a static model (all latents before the first step), scored on every step.

    First the latents alone: a run that ends right after the last latent (``fixed`` ones
    replayed, the others drawn from the prior), so nothing between the latents and the steps
    (planning, filtering) runs for all ``num`` particles. Then the scoring run, replaying
    them, ``batch_size`` particles per run. With ``dedupe``, particles whose latents are all
    equal (discrete latents: 20,000 particles over 16 goals) are scored once: the model is
    deterministic given its latents, so each distinct value costs one particle in the
    scoring run. A ``memo`` dict (latent values -> scores) carries scores across calls, so an
    SMC move that proposes a value scored before runs no model at all.

    :returns: (values: site -> trace-shaped (num, ...) values, table: (num, T) float64 step
        log-probabilities, latent_lp: site -> (num,) float64 prior log-densities, scored: the
        number of particles the model ran on).
    """
    mpn = max_plate_nesting
    head = run_particles(model, args, kwargs, num, mpn, values=fixed, stop_after_site=latent[-1])
    values = {n: torch.as_tensor(head.nodes[n]["value"]) for n in latent}
    if not dedupe:
        table, latent_lp = _score(model, args, kwargs, values, sites, torch.arange(num), mpn, latent, steps,
                                  batch_size)
        return values, table, latent_lp, num
    rows = [site_values({"value": values[n], "fn": sites[n]["fn"]}, mpn) for n in latent]
    rows = torch.cat([r.reshape(num, -1).double() for r in rows], -1)
    distinct, inverse = torch.unique(rows, dim=0, return_inverse=True)
    first = torch.full((distinct.shape[0],), num, dtype=torch.long).scatter_reduce(
        0, inverse, torch.arange(num), reduce="amin")
    memo = {} if memo is None else memo
    keys = [r.numpy().tobytes() for r in distinct]
    missing = [j for j, k in enumerate(keys) if k not in memo]
    fresh = {}
    if missing:
        table, latent_lp = _score(model, args, kwargs, values, sites, first[missing], mpn, latent, steps,
                                  batch_size)
        fresh = {keys[j]: (table[i], {n: latent_lp[n][i] for n in latent}) for i, j in enumerate(missing)}
        if len(memo) + len(fresh) <= MEMO_LIMIT:
            memo.update(fresh)
    entries = [fresh[k] if k in fresh else memo[k] for k in keys]
    table = torch.stack([e[0] for e in entries])[inverse]
    latent_lp = {n: torch.stack([e[1][n] for e in entries])[inverse] for n in latent}
    return values, table, latent_lp, len(missing)


def _score(model, args, kwargs, values, sites, index, mpn, latent, steps, batch_size):
    """Step log-probabilities (k, T) and latent log-densities of the particles at ``index``."""
    m = int(index.shape[0])
    size = batch_size or m
    tables, lps = [], []
    for start in range(0, m, size):
        chunk = index[start:start + size]
        k = int(chunk.shape[0])
        trace = run_particles(model, args, kwargs, k, mpn, values=take(values, sites, chunk, mpn))
        rows = [per_particle(trace.nodes[s]["log_prob"], k, mpn) for s in steps]
        tables.append(torch.stack(rows, -1).double())
        lps.append({n: per_particle(trace.nodes[n]["log_prob"], k, mpn).double() for n in latent})
    return torch.cat(tables), {n: torch.cat([lp[n] for lp in lps]) for n in latent}


def per_particle(log_prob, num: int, max_plate_nesting: int) -> torch.Tensor:
    """A site's log-probability summed over everything but the particles, shape (num,)."""
    lp = torch.as_tensor(log_prob)
    d = max_plate_nesting + 1
    while lp.dim() < d:
        lp = lp.unsqueeze(0)
    lp = lp.movedim(-d, 0)
    return lp.reshape(lp.shape[0], -1).sum(-1).expand(num)


def site_values(site, max_plate_nesting: int) -> torch.Tensor:
    """A site's particle values with the particles first: ``(N, *plates, *event)``.

    Plate dimensions of size 1 (plates the site is not in) are dropped.
    """
    value = torch.as_tensor(site["value"])
    event_dim = len(site["fn"].event_shape) if hasattr(site["fn"], "event_shape") else 0
    d = max_plate_nesting + 1
    batch = value.dim() - event_dim
    while batch < d:
        value = value.unsqueeze(0)
        batch += 1
    value = value.movedim(batch - d, 0)
    keep = [0] + [i for i in range(1, d) if value.shape[i] != 1] + list(range(d, value.dim()))
    if len(keep) != value.dim():
        value = value.reshape([value.shape[i] for i in keep])
    return value


def is_discrete(site) -> bool:
    """Whether a latent site has a finite support to report marginals over."""
    return bool(getattr(site["fn"], "has_enumerate_support", False))


def support_of(site) -> torch.Tensor:
    """A discrete site's support, ``(K, *event)``, in ``enumerate_support`` order (as ``enumerate``)."""
    values = site["fn"].enumerate_support(expand=False)
    return values.reshape((values.shape[0],) + tuple(site["fn"].event_shape))


def indicators(values: torch.Tensor, support: torch.Tensor) -> torch.Tensor:
    """``(N, *plates, K)`` float: whether each particle's value is support value k."""
    event_dim = support.dim() - 1
    v = values.unsqueeze(values.dim() - event_dim)
    eq = v == support.to(values.dtype)
    if event_dim:
        eq = eq.flatten(-event_dim).all(-1)
    return eq.to(torch.get_default_dtype())


def weighted_histogram(log_weights: torch.Tensor, ind: torch.Tensor) -> torch.Tensor:
    """Marginal probabilities from weights: (..., N) weights x ``(N, *plates, K)``
    -> ``(..., *plates, K)``."""
    w = normalize(log_weights).exp().to(ind.dtype)
    return torch.tensordot(w, ind, dims=([-1], [0]))


def weighted_mean(log_weights: torch.Tensor, values: torch.Tensor) -> torch.Tensor:
    """Weighted mean: (..., N) weights x ``(N, *shape)`` -> ``(..., *shape)``."""
    dtype = values.dtype if values.is_floating_point() else torch.get_default_dtype()
    w = normalize(log_weights).exp().to(dtype)
    return torch.tensordot(w, values.to(dtype), dims=([-1], [0]))


class StepRecorder:
    """Collects the posterior after every step from a population's weights and values.

    ``record(log_w, values)`` takes the normalised log weights (N,) after step t and the
    latent values then (site -> (N, ...)), and appends the discrete marginals, the means
    of the other latents and the ESS. Sites not present at every step (latents of a Markov
    chain, drawn as the steps come) get no per-step summary.
    """

    def __init__(self, discrete: dict):
        self.discrete = discrete
        self.marginals = {n: [] for n in discrete}
        self.means: dict = {}
        self.ess: list = []

    def record(self, log_w: torch.Tensor, values: dict) -> None:
        self.ess.append(effective_sample_size(log_w))
        for name, v in values.items():
            if name in self.discrete:
                self.marginals[name].append(weighted_histogram(log_w, indicators(v, self.discrete[name])))
            elif v.is_floating_point():
                self.means.setdefault(name, []).append(weighted_mean(log_w, v))

    def record_steps(self, log_w: torch.Tensor, values: dict) -> None:
        """Record T steps at once from (T, N) normalised log weights over fixed particle values."""
        self.ess.extend(effective_sample_size(log_w).unbind(0))
        for name, v in values.items():
            if name in self.discrete:
                ind = indicators(v, self.discrete[name])
                self.marginals[name].extend(weighted_histogram(log_w, ind).unbind(0))
            elif v.is_floating_point():
                self.means.setdefault(name, []).extend(weighted_mean(log_w, v).unbind(0))

    def step_marginals(self) -> dict:
        return {n: torch.stack(v) for n, v in self.marginals.items() if len(v) == len(self.ess)}

    def step_means(self) -> dict:
        return {n: torch.stack(v) for n, v in self.means.items() if len(v) == len(self.ess)}


def weighted_posterior(method: str, log_weights: torch.Tensor, values: dict, discrete: dict,
                       log_evidence: float, log_evidence_se: float, step_names: list,
                       recorder: StepRecorder | None, step_log_evidence, diagnostics: dict) -> Posterior:
    """A :class:`Posterior` from final normalised log weights (N,) and particle values."""
    marginals = {n: weighted_histogram(log_weights, indicators(values[n], s)) for n, s in discrete.items()}
    diagnostics = dict(diagnostics)
    diagnostics["num_particles"] = int(log_weights.shape[-1])
    if recorder is not None and recorder.ess:
        diagnostics["step_ess"] = torch.stack(recorder.ess)
        diagnostics["step_means"] = recorder.step_means()
    return Posterior(
        method=method,
        log_evidence=float(log_evidence),
        log_evidence_se=float(log_evidence_se),
        marginals=marginals,
        supports=dict(discrete),
        step_names=list(step_names),
        step_marginals=recorder.step_marginals() if recorder is not None else {},
        step_log_evidence=(torch.as_tensor(step_log_evidence, dtype=torch.float64)
                           if step_log_evidence is not None and len(step_log_evidence) else None),
        samples=values,
        log_weights=log_weights,
        ess=float(effective_sample_size(log_weights)),
        diagnostics=diagnostics,
    )
