"""Cooperative joint planning: the group as one agent over joint actions.

Kleiman-Weiner, Ho, Austerweil, Littman & Tenenbaum (2016): a cooperating player imagines a
group agent that maximizes the weighted utility ``U_G = w U_0 + (1 - w) U_1`` (w = the weight
of blue) over joint actions. Its action values come from value iteration over joint states x
joint actions,

    Q_G(s, a) = w R_0(s, a) + (1 - w) R_1(s, a) + gamma sum_s' P(s, a, s') max_a' Q_G(s', a'),

the joint policy is Boltzmann, ``pi_G(a | s) ∝ exp(beta (Q_G(s, a) + eta N(s, a)))``, and
each player acts on its own marginal ``pi_i(a_i | s) = sum_{a_-i} pi_G(a_i, a_-i | s)``.
``N(s, a)`` is the optional norm bonus: how often joint action ``a`` was taken in state
``s`` in earlier rounds, weighted by ``eta`` (it breaks ties between equally good joint
plans, e.g. clockwise against counter-clockwise in game A, in favour of precedent).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from .markov_game import (
    N_ACTIONS,
    MarkovGame,
    PlayerPolicy,
    PlayerTask,
    mdp_value_iteration,
    reject_options,
    soft_policy,
)

__all__ = ["JointPlanner", "joint_q", "joint_policy", "marginals"]


def joint_q(game: MarkovGame, w) -> torch.Tensor:
    """The group agent's action values ``Q_G`` (the equation above).

    :param game: the Markov game.
    :param w: blue's weight(s) in the group utility, a float or a tensor of shape (...).
    :returns: (..., S, 25) over joint states and joint actions ``a0 * 5 + a1``.
    """
    w = torch.as_tensor(w, dtype=game.reward.dtype)
    weights = torch.stack([w, 1.0 - w], -1)
    rewards = torch.einsum("sap,...p->...sa", game.reward, weights)
    return mdp_value_iteration(game.transition, rewards, discount=game.gamma)


def joint_policy(q: torch.Tensor, beta: float, norm_counts: torch.Tensor | None = None,
                 norm_weight: float = 0.0) -> torch.Tensor:
    """The group agent's Boltzmann policy ``pi_G(a | s) ∝ exp(beta (Q_G(s, a) + eta N(s, a)))``.

    :param q: (..., S, 25) the joint action values ``Q_G``.
    :param beta: the inverse temperature.
    :param norm_counts: (S, 25) ``N``, counts of earlier joint actions, or None (no norm).
    :param norm_weight: ``eta``, the bonus per earlier use of a joint action.
    :returns: (..., S, 25).
    """
    if norm_counts is not None and norm_weight:
        q = q + norm_weight * norm_counts.to(q.dtype)
    return soft_policy(q, beta)


def marginals(joint: torch.Tensor) -> torch.Tensor:
    """Each player's marginal ``pi_i(a_i | s) = sum_{a_-i} pi_G(a_i, a_-i | s)``.

    :param joint: (..., S, 25) a joint policy.
    :returns: (..., 2, S, 5): blue's marginal, then yellow's.
    """
    pairs = joint.reshape(joint.shape[:-1] + (N_ACTIONS, N_ACTIONS))
    return torch.stack([pairs.sum(-1), pairs.sum(-2)], -3)


@dataclass(frozen=True, eq=False)
class JointPlanner:
    """Plan as the group agent and return one player's marginal (a planner for ``ige.plan``).

    ``JointPlanner(w=0.5, beta=4)(game, PlayerTask(i))`` is a :class:`PlayerPolicy` with
    ``probs`` (S, 5) = player i's marginal, ``joint`` (S, 25) and ``q`` (S, 25).

    :param w: blue's weight in the group utility (yellow's is 1 - w).
    :param beta: inverse temperature of the joint policy.
    :param norm_counts: (S, 25) counts of earlier joint actions (the norm), or None.
    :param norm_weight: eta, the bonus per earlier use of a joint action.
    """

    w: float = 0.5
    beta: float = 4.0
    norm_counts: torch.Tensor | None = None
    norm_weight: float = 0.0

    def __post_init__(self):
        if not 0.0 <= float(self.w) <= 1.0:
            raise ValueError(f"JointPlanner: w must be in [0, 1], got {self.w}")
        if float(self.beta) < 0:
            raise ValueError(f"JointPlanner: beta must be >= 0, got {self.beta}")

    def cache_key(self):
        """What makes two joint planners plan the same (the counts only count when eta != 0)."""
        counts = None if self.norm_counts is None or not self.norm_weight else self.norm_counts
        return ("JointPlanner", float(self.w), float(self.beta), counts, float(self.norm_weight))

    def __call__(self, body: MarkovGame, task: PlayerTask, **options) -> PlayerPolicy:
        """Plan for ``task.player`` in the game ``body``.

        :param body: the :class:`MarkovGame` (the ``body`` of ``ige.plan``).
        :param task: the :class:`PlayerTask`.
        :param options: none are taken (``TypeError`` otherwise).
        :returns: the :class:`PlayerPolicy` of the player's marginal.
        """
        reject_options(self, options)
        q = joint_q(body, self.w)
        joint = joint_policy(q, self.beta, self.norm_counts, self.norm_weight)
        return PlayerPolicy(probs=marginals(joint)[task.player], player=task.player, q=q, joint=joint)
