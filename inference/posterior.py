"""``Posterior``: what every inference handler returns.

Enumeration fills exact marginals; importance sampling and SMC fill weighted samples
(``samples``, ``log_weights``) from which the same marginals are estimated. For a
sequential model (one observed site per step; docs/architecture.md, "Sequential models")
each method also gives the posterior after every step and the running log evidence.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import torch


@dataclass
class Posterior:
    """A posterior over a model's latent sites.

    :param method: "enumerate", "importance" or "smc".
    :param log_evidence: log p(all observations).
    :param log_evidence_se: its Monte Carlo standard error (0 for enumeration).
    :param marginals: site -> probabilities over ``supports[site]``, shape (K,) (or
        ``(*plates, K)``); exact under enumeration, weighted histograms for the samplers.
    :param supports: site -> the K support values, shape ``(K, *event)``.
    :param step_names: the observed sites in execution order (the model's steps).
    :param step_marginals: site -> (T, K) posterior after each step (row t: steps 0..t seen).
    :param step_log_evidence: (T,) log p(observations 0..t).
    :param samples: site -> ``(N, *shape)`` particle values (samplers only).
    :param log_weights: (N,) normalised log weights of ``samples`` (samplers only).
    :param ess: effective sample size of the final weights (samplers only).
    :param diagnostics: anything else a method reports (resampling steps, acceptance rates).
    """

    method: str
    log_evidence: float
    log_evidence_se: float = 0.0
    marginals: dict = field(default_factory=dict)
    supports: dict = field(default_factory=dict)
    step_names: list = field(default_factory=list)
    step_marginals: dict = field(default_factory=dict)
    step_log_evidence: torch.Tensor | None = None
    samples: dict | None = None
    log_weights: torch.Tensor | None = None
    ess: float | None = None
    diagnostics: dict = field(default_factory=dict)

    @property
    def sites(self) -> list:
        """Latent sites with a marginal (discrete) or samples (any)."""
        names = list(self.marginals)
        if self.samples:
            names += [n for n in self.samples if n not in self.marginals]
        return names

    def _need(self, site, table, what):
        if site not in table:
            raise KeyError(f"no {what} for site {site!r}; known: {sorted(table)}")
        return table[site]

    def probs(self, site: str) -> torch.Tensor:
        """Marginal probabilities of a discrete site over :meth:`support`, shape (K,)."""
        return self._need(site, self.marginals, "marginal")

    def support(self, site: str) -> torch.Tensor:
        """The support values of a discrete site, shape ``(K, *event)``, in ``probs`` order."""
        return self._need(site, self.supports, "support")

    def map(self, site: str):
        """The most probable value of a discrete site."""
        return self.support(site)[int(self.probs(site).argmax(-1))]

    def mean(self, site: str, fn=None) -> torch.Tensor:
        """Posterior mean of ``site`` (or of ``fn(value)``).

        Discrete sites use their marginal; sampled sites their weighted particles.
        """
        if site in self.marginals:
            values = self.support(site)
            values = fn(values) if fn is not None else values
            p = self.probs(site)
            return torch.tensordot(p.to(torch.get_default_dtype()), values.to(torch.get_default_dtype()),
                                   dims=([-1], [0]))
        if self.samples and site in self.samples:
            w = self.log_weights.exp()
            values = self.samples[site]
            values = fn(values) if fn is not None else values
            w = w.reshape((-1,) + (1,) * (values.dim() - 1))
            return (w * values.to(w.dtype)).sum(0)
        raise KeyError(f"no marginal or samples for site {site!r}")

    def step_probs(self, site: str) -> torch.Tensor:
        """(T, K): the posterior of a discrete site after each step."""
        return self._need(site, self.step_marginals, "per-step posterior")

    def __repr__(self) -> str:
        parts = [f"method={self.method!r}", f"log_evidence={self.log_evidence:.4f}"]
        if self.log_evidence_se:
            parts.append(f"se={self.log_evidence_se:.4f}")
        if self.ess is not None:
            parts.append(f"ess={self.ess:.1f}")
        parts.append(f"sites={self.sites}")
        if self.step_names:
            parts.append(f"steps={len(self.step_names)}")
        return f"Posterior({', '.join(parts)})"
