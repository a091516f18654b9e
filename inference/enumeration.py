"""``enumerate_posterior``: the exact posterior over a model's discrete latents.

(Named so as not to shadow the built-in ``enumerate``; the old name ``enumerate`` still imports
from here and from :mod:`ppl_ige.inference` for one release, with a ``DeprecationWarning``.)

Runs the model under Pyro's parallel enumeration (``config_enumerate`` +
``poutine.enum``), so every discrete latent is a tensor dimension and every observed site a
log-probability tensor over those dimensions. Two ways to contract them:

* No dimension is recycled (no ``pyro.markov`` chain) and no plate: the log joint is the
  broadcast sum of all sites' log-probabilities, and the posterior after every step is a
  running sum over the observed sites (one O(T) pass; docs/architecture.md, "Sequential models").
* Otherwise (Markov chains, plates): Pyro's ``TraceEnum_ELBO`` contraction gives the exact
  marginals and log evidence; the posterior after step t is the same contraction with the
  observed sites after t masked out (O(T) contractions).
"""

from __future__ import annotations

import pyro
import torch
from pyro import poutine
from pyro.infer import TraceEnum_ELBO, config_enumerate
from pyro.poutine.messenger import Messenger
from pyro.poutine.util import site_is_subsample

from ppl_ige.deprecation import renamed_exports

from .posterior import Posterior


class _MaskStepsAfter(Messenger):
    """Mask every observed sample site after the first ``keep`` of them."""

    def __init__(self, keep: int):
        super().__init__()
        self.keep = keep
        self.count = 0

    def _pyro_sample(self, msg):
        if not msg["is_observed"]:
            return
        self.count += 1
        if self.count > self.keep:
            msg["mask"] = torch.tensor(False)


def _empty_guide(*args, **kwargs):
    return None


def _enum_trace(model, args, kwargs, max_plate_nesting):
    enum_model = poutine.enum(config_enumerate(model, default="parallel"),
                              first_available_dim=-1 - max_plate_nesting)
    trace = poutine.trace(enum_model).get_trace(*args, **kwargs)
    trace.compute_log_prob()
    return trace


def _plate_nesting(trace) -> int:
    return max((sum(1 for f in site["cond_indep_stack"] if f.vectorized)
                for site in trace.nodes.values() if site["type"] == "sample"), default=0)


def _enum_trace_finding_plates(model, args, kwargs):
    """Trace assuming no plates (one run for plate-free models); if the model has plates,
    learn their depth from an ordinary trace and trace again."""
    try:
        trace = _enum_trace(model, args, kwargs, 0)
        if _plate_nesting(trace) == 0:
            return trace, 0
    except ValueError:
        pass
    depth = _plate_nesting(poutine.trace(model).get_trace(*args, **kwargs))
    return _enum_trace(model, args, kwargs, depth), depth


def _latent_and_observed(trace):
    latent, observed = [], []
    for name, site in trace.nodes.items():
        if site["type"] != "sample" or site_is_subsample(site) or site["infer"].get("_deterministic"):
            continue  # pyro.deterministic records (and sites a lesion fixes) are not steps
        if site["is_observed"]:
            observed.append(name)
        elif site["infer"].get("_enumerate_dim") is not None:
            latent.append(name)
        else:
            raise ValueError(
                f"enumerate_posterior: latent site {name!r} ({type(site['fn']).__name__}) cannot be "
                "enumerated; "
                "only discrete latents are supported (use importance or smc for continuous ones)"
            )
    return latent, observed


def _support(site) -> torch.Tensor:
    values = site["fn"].enumerate_support(expand=False)
    return values.reshape((values.shape[0],) + tuple(site["fn"].event_shape))


def _is_simple(trace, latent) -> bool:
    dims = [trace.nodes[n]["infer"]["_enumerate_dim"] for n in latent]
    no_plates = _plate_nesting(trace) == 0
    return len(set(dims)) == len(dims) and no_plates


def _marginal(logjoint: torch.Tensor, dim: int) -> torch.Tensor:
    """Normalised marginal over enumeration dimension ``dim`` (negative) of a log joint."""
    shape = logjoint.shape
    if -dim > len(shape) or shape[dim] == 1:
        return torch.ones(1, dtype=logjoint.dtype)
    moved = logjoint.movedim(dim, 0).reshape(shape[dim], -1)
    return torch.softmax(moved.logsumexp(-1), 0)


def _simple_posterior(trace, latent, observed) -> Posterior:
    latent_lp = sum(trace.nodes[n]["log_prob"] for n in latent)
    latent_lp = torch.as_tensor(latent_lp)
    obs_lps = [torch.as_tensor(trace.nodes[n]["log_prob"]) for n in observed]
    running = latent_lp
    shape = torch.broadcast_shapes(latent_lp.shape, *[lp.shape for lp in obs_lps])
    running = running.expand(shape)
    step_evidence, step_marginals = [], {n: [] for n in latent}
    dims = {n: trace.nodes[n]["infer"]["_enumerate_dim"] for n in latent}
    for lp in obs_lps:
        running = running + lp
        step_evidence.append(running.logsumexp(tuple(range(running.dim()))) if running.dim() else running)
        for n in latent:
            step_marginals[n].append(_marginal(running, dims[n]))
    marginals = {n: _marginal(running, dims[n]) for n in latent}
    log_evidence = running.logsumexp(tuple(range(running.dim()))) if running.dim() else running
    return Posterior(
        method="enumerate",
        log_evidence=float(log_evidence),
        marginals=marginals,
        supports={n: _support(trace.nodes[n]) for n in latent},
        step_names=list(observed),
        step_marginals={n: torch.stack(v) for n, v in step_marginals.items()} if observed else {},
        step_log_evidence=torch.stack(step_evidence) if observed else None,
    )


def _contracted(model, args, kwargs, max_plate_nesting, keep=None):
    """Exact marginals and log evidence by Pyro's TraceEnum_ELBO contraction."""
    def run(*a, **k):
        if keep is None:
            return model(*a, **k)
        with _MaskStepsAfter(keep):
            return model(*a, **k)

    enum_model = config_enumerate(run, default="parallel")
    elbo = TraceEnum_ELBO(max_plate_nesting=max_plate_nesting)
    with torch.no_grad():
        log_evidence = -elbo.loss(enum_model, _empty_guide, *args, **kwargs)
        marginals = elbo.compute_marginals(enum_model, _empty_guide, *args, **kwargs)
    probs = {}
    for name, d in marginals.items():
        logits = d.logits if not isinstance(d, pyro.distributions.Bernoulli) else torch.stack(
            [torch.zeros_like(d.logits), d.logits], -1)
        probs[name] = torch.softmax(logits, -1)
    return float(log_evidence), probs


def _general_posterior(model, args, kwargs, trace, latent, observed, max_plate_nesting, steps) -> Posterior:
    log_evidence, marginals = _contracted(model, args, kwargs, max_plate_nesting)
    step_marginals, step_evidence = {}, []
    if steps and observed:
        per_step = [_contracted(model, args, kwargs, max_plate_nesting, keep=t + 1)
                    for t in range(len(observed))]
        step_evidence = [e for e, _ in per_step]
        for n in latent:
            if all(n in m for _, m in per_step):
                step_marginals[n] = torch.stack([m[n] for _, m in per_step])
    return Posterior(
        method="enumerate",
        log_evidence=log_evidence,
        marginals=marginals,
        supports={n: _support(trace.nodes[n]) for n in latent},
        step_names=list(observed),
        step_marginals=step_marginals,
        step_log_evidence=torch.tensor(step_evidence) if step_evidence else None,
    )


def enumerate_posterior(model, *args, max_plate_nesting: int | None = None, steps: bool = True,
                        **kwargs) -> Posterior:
    """The exact posterior over all discrete latent sites of ``model(*args, **kwargs)``.

    Every latent must be discrete (``enumerate_support``); observed sites are the model's
    steps, in execution order. ``pyro.markov`` chains and plates are contracted exactly
    (Pyro's tensor-variable elimination); a model with only global latents gets the
    posterior after every step in a single O(T) pass.

    :param max_plate_nesting: plate depth of the model (if omitted: a first trace assumes none, and
        only a model with plates is traced again).
    :param steps: also compute the posterior after every step (for Markov models this
        costs one contraction per step).
    :returns: :class:`Posterior` with ``marginals``, ``log_evidence``, ``step_marginals``
        (site -> (T, K)) and ``step_log_evidence`` (T,).

    Example::

        post = enumerate_posterior(reaching, scene, observed)
        post.probs("goal")          # (16,)
        post.step_probs("goal")     # (120, 16): P(goal | frames 0..t)
    """
    if not callable(model):
        raise TypeError(f"enumerate_posterior: model must be callable, got {type(model).__name__}")
    with torch.no_grad():
        if max_plate_nesting is None:
            trace, max_plate_nesting = _enum_trace_finding_plates(model, args, kwargs)
        else:
            trace = _enum_trace(model, args, kwargs, max_plate_nesting)
    latent, observed = _latent_and_observed(trace)
    if not latent:
        raise ValueError("enumerate_posterior: the model has no discrete latent site to infer")
    if _is_simple(trace, latent):
        return _simple_posterior(trace, latent, observed)
    return _general_posterior(model, args, kwargs, trace, latent, observed, max_plate_nesting, steps)


# the old name, for one release, with a warning
__getattr__ = renamed_exports(__name__, {"enumerate": "enumerate_posterior"}, globals(),
                              "the old name shadowed the built-in")
