"""Experiment 2's posterior over the 6 rated cart arrangements at many betas at once, exact and
differentiable in beta.

The observer (:func:`~..carts.model.observer`, Baker et al. 2017, Experiment 2) enumerates
the agent's candidate prior k and the world w; the agent's belief along the path,
b_t(k, w), is deterministic given them and does not depend on beta, so

    log p(a_{0:T} | k, w, β) = Σ_t [β Q(b_t, s_t, a_t) - log Σ_a exp(β Q(b_t, s_t, a))],
    P(w | a_{0:T}) ∝ P(w) Σ_k P(k) p(a_{0:T} | k, w, β).

:class:`CartPredictor` computes the beliefs once (under the model's lesion: TrueBelief's
``update_belief``, NoCost's ``plan``), keeps the Q rows of the distinct (belief, state)
pairs the paths visit, and evaluates the posterior at K betas with one log-softmax per row,
with its derivative d/dβ in closed form: d log p_t/dβ = Q(a_t) - E_π[Q], and
dP(h)/dβ = P(h) (dℓ_h - E_P[dℓ]) for the hypotheses h = (k, w).
"""

from __future__ import annotations

import torch

import ppl_ige as ige

from ..carts.model import CartAgent
from ..carts.world import CartScenario, CartScene
from ..lesions import lesion

__all__ = ["CartPredictor"]


class CartPredictor:
    """Posterior probabilities of the 6 rated arrangements, for any betas.

    :param scene: the scene (:meth:`~..carts.world.CartScene.from_data`).
    :param scenarios: the watched paths, S of them.
    :param model: "btom", "true-belief" or "no-cost".
    :param store: a plan cache store shared across calls.
    """

    quantities = ("world",)
    n_options = {"world": 6}

    def __init__(self, scene: CartScene, scenarios: list[CartScenario], model: str = "btom",
                 store: dict | None = None):
        if not scenarios:
            raise ValueError("CartPredictor needs at least one scenario")
        self.scene, self.scenarios, self.model = scene, list(scenarios), model
        with ige.handlers.cache(store=store), lesion(model, 2):
            plan = ige.plan(scene.world, scene.task)
            agent = CartAgent(scene, plan, 1.0)
            self._build(plan, agent)

    def _build(self, plan, agent: CartAgent) -> None:
        rows, self._paths = {}, []
        W = len(self.scene.world.arrangement)
        for sc in self.scenarios:
            priors = self.scene.prior_rows(sc.phase)
            belief = plan.beliefs.initial[priors][:, None].expand(-1, W)              # (k, W)
            worlds = torch.arange(W)[None, :].expand(len(priors), -1)
            index, taken = [], []
            for state, action in zip(sc.states, sc.actions):
                belief = ige.update_belief(agent, belief, state, worlds).sample()
                key = [rows.setdefault((b, state), len(rows)) for b in belief.reshape(-1).tolist()]
                index.append(torch.tensor(key))
                taken.append(action)
            log_prior = (torch.full((len(priors), 1), 1.0 / len(priors), dtype=torch.float64).log()
                         + self.scene.world_prior(sc.phase).log()[None, :]).reshape(-1)
            self._paths.append((torch.stack(index), torch.tensor(taken), log_prior))
        self._q = torch.stack([plan.q[b, s] for b, s in rows]).double()                # (U, A)
        self._onehot = torch.nn.functional.one_hot(self.scene.world.arrangement, 6).double()   # (W, 6)

    @property
    def n_scenarios(self) -> int:
        return len(self.scenarios)

    def _forward(self, betas: torch.Tensor, slopes: bool):
        logits = betas[:, None, None] * self._q[None]                                   # (K, U, A)
        logp = torch.log_softmax(logits, -1)
        pi = logp.exp()
        mean_q = (pi * self._q[None]).sum(-1)                                           # (K, U)
        out, d_out, log_z = [], [], []
        W = self._onehot.shape[0]
        for index, taken, log_prior in self._paths:
            rows = index                                                                # (T, H)
            ll = logp[:, rows, taken[:, None]].sum(1)                                   # (K, H)
            joint = ll + log_prior
            z = torch.logsumexp(joint, -1, keepdim=True)
            post = (joint - z).exp()
            world = post.reshape(len(betas), -1, W).sum(1)                               # (K, W)
            out.append(world @ self._onehot)
            log_z.append(z[:, 0])
            if slopes:
                dll = (self._q[rows, taken[:, None]][None] - mean_q[:, rows]).sum(1)     # (K, H)
                dpost = post * (dll - (post * dll).sum(-1, keepdim=True))
                d_out.append(dpost.reshape(len(betas), -1, W).sum(1) @ self._onehot)
        result = {"world": torch.stack(out, 1)}
        return result, ({"world": torch.stack(d_out, 1)} if slopes else None), torch.stack(log_z, 1)

    def predict(self, betas) -> dict:
        """``{"world": (K, S, 6)}``: P(arrangement w1..w6 | the whole path), scenarios in the
        order given."""
        return self._forward(_betas(betas), slopes=False)[0]

    def predict_with_slopes(self, betas) -> tuple[dict, dict]:
        """:meth:`predict` and its derivative with respect to beta."""
        out, d_out, _ = self._forward(_betas(betas), slopes=True)
        return out, d_out

    def log_evidence(self, betas) -> torch.Tensor:
        """log p(every action of each path | β), (K, S)."""
        return self._forward(_betas(betas), slopes=False)[2]


def _betas(betas) -> torch.Tensor:
    b = torch.as_tensor(betas, dtype=torch.float64).reshape(-1)
    if b.numel() == 0 or not bool(torch.isfinite(b).all() & (b > 0).all()):
        raise ValueError(f"betas must be finite and > 0, got {b.tolist()}")
    return b

