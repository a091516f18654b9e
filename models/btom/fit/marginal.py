"""Each subject's beta on the table's nodes, summed out of the likelihood (issue 28's NUTS fix).

NUTS on a continuous log β_i split its chains between two modes of some subjects' β (a
near-random observer, β ≈ 0.03, against β ≈ 0.5), whatever the parameterization: with the
predictions standardized per beta (:func:`.generative.model_predictions`), the profile of a
subject's log joint in log β (its offset and scale maximized) still has two maxima, up to 15 nats
apart with a deeper valley between (benchmarks/results_fit_food_trucks.md). A mode in one
dimension need not be sampled: this module puts log β_i on the table's G nodes x_g, the group
normal rounded to the nearest node (the end nodes take the tails),

    P(log β_i = x_g | μ_β, σ_β) = Φ((e_g - μ_β) / σ_β) - Φ((e_{g-1} - μ_β) / σ_β),

e_g the midpoints between nodes (e_{-1} = -∞, e_{G-1} = +∞), and sums it out exactly:

    log p(y_i | θ) = logsumexp_g [log P(x_g) + Σ_{n of i} log p(y_n | x_g, a_i, b_i, c)].

The sampler moves only in the continuous θ (group parameters, offsets, scales, cutpoints);
afterwards every draw's β_i is drawn from its exact conditional P(x_g | θ, y_i) ∝ P(x_g)
p(y_i | x_g, θ), so the draws are of the joint posterior (what PSIS-LOO and the summaries use).
The resolution is the node spacing (0.25 in log β over 0.001..40: β known to ±13%); at the nodes
the table is the exact predictor's values, so no interpolation enters.

The ordinal log-likelihood is in the form that needs only each rating's two cutpoints:
log(σ(c_hi - η) - σ(c_lo - η)) = log σ(c_hi - η) + log σ(η - c_lo) + log(1 - e^{-(c_hi - c_lo)}),
the last term free of η (so of the node).
"""

from __future__ import annotations

import torch
from torch.nn.functional import logsigmoid

__all__ = ["node_log_weights", "node_log_lik", "sample_nodes", "BIG"]

BIG = 1e6
"""The cutpoints below the lowest and above the highest category (±∞ in the closed form)."""


def node_log_weights(x: torch.Tensor, mu: torch.Tensor, sd: torch.Tensor) -> torch.Tensor:
    """log P(log β = x_g) (..., G): the mass of N(μ, σ) (batch (...)) over node g's cell.

    Each cell's mass Φ(u) - Φ(l) (l < u its edges' z-scores) is computed as Φ(-l) - Φ(-u) when
    l > 0, so that the two log-CDFs differed never round to 0 - 0 far in the upper tail (whose
    gradient would be NaN); both forms are exact.
    """
    edges = (x[1:] + x[:-1]) / 2                                                      # (G-1,)
    z = (edges - mu[..., None]) / sd[..., None]                                       # (..., G-1)
    first = torch.special.log_ndtr(z[..., :1])
    last = torch.special.log_ndtr(-z[..., -1:])
    lower, upper = z[..., :-1], z[..., 1:]
    flip = lower > 0
    p = torch.where(flip, -lower, upper)
    q = torch.where(flip, -upper, lower)
    lp, lq = torch.special.log_ndtr(p), torch.special.log_ndtr(q)
    inner = lp + torch.log(-torch.expm1(lq - lp))
    return torch.cat([first, inner, last], -1)


def _rating_cuts(cut: torch.Tensor, ratings) -> tuple[torch.Tensor, torch.Tensor]:
    """(c_lo, c_hi) (..., N) of every rating from the cutpoints (..., Q, L-1)."""
    big = torch.full(cut.shape[:-1] + (1,), BIG, dtype=cut.dtype)
    ext = torch.cat([-big, cut, big], -1)[..., ratings.quantity, :]                  # (..., N, L+1)
    y = ratings.y
    lo = ext.gather(-1, y.expand(ext.shape[:-1])[..., None])[..., 0]
    hi = ext.gather(-1, (y + 1).expand(ext.shape[:-1])[..., None])[..., 0]
    return lo, hi


def node_log_lik(offset: torch.Tensor, log_scale: torch.Tensor, cut: torch.Tensor, ratings,
                 m_nodes: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Each subject's ratings' log-likelihood at every node.

    :param offset, log_scale: (..., n, Q); ``cut``: (..., Q, L-1).
    :param m_nodes: (G, N) the standardized prediction of each rating's column at each node, in
        the dtype the (..., G, N) block is computed in (float32: half the time of float64, the
        log-probabilities' sums over a subject's ~430 ratings within ~1e-3 nats of float64's on
        Experiment 1, far below what moves NUTS's acceptance).
    :returns: ``(per_node, rest)``: (..., G, n) the η-dependent part summed over each subject's
        ratings, and (...,) the node-free part log(1 - e^{-(c_hi - c_lo)}) summed over all
        ratings (both float64); the log-likelihood of subject i at node g is per_node[g, i] plus
        its ratings' share of rest.
    """
    low = m_nodes.dtype
    a = offset[..., ratings.subject, ratings.quantity].to(low)                        # (..., N)
    b = log_scale[..., ratings.subject, ratings.quantity].exp().to(low)
    eta = a[..., None, :] + b[..., None, :] * m_nodes                                 # (..., G, N)
    lo, hi = _rating_cuts(cut, ratings)
    ll = logsigmoid(hi.to(low)[..., None, :] - eta) + logsigmoid(eta - lo.to(low)[..., None, :])
    n = int(offset.shape[-2])
    per_node = torch.zeros(ll.shape[:-1] + (n,), dtype=low).index_add_(-1, ratings.subject, ll)
    rest = torch.log(-torch.expm1(lo - hi)).sum(-1)
    return per_node.to(offset.dtype), rest


def sample_nodes(log_w: torch.Tensor, per_node: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
    """Node index of every subject, (..., n), drawn from P(x_g | θ, y_i) ∝ w_g e^{per_node[g, i]}.

    :param log_w: (..., G); ``per_node``: (..., G, n) (:func:`node_log_lik`).
    """
    logits = (log_w[..., :, None] + per_node).transpose(-1, -2)                      # (..., n, G)
    probs = torch.softmax(logits, -1)
    flat = probs.reshape(-1, probs.shape[-1])
    return torch.multinomial(flat, 1, generator=generator).reshape(probs.shape[:-1])
