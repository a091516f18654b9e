"""Competitive planning: level-K best response (Kleiman-Weiner et al. 2016).

Level 0 plans as if alone on the map: value iteration over its own cell
(:meth:`MarkovGame.solo_transition`), Boltzmann policy ``pi^0_i(a_i | c_i)``, lifted to joint
states by reading its own cell. Level k best-responds to the other player at level k - 1,
whose policy is folded into the transitions, which turns the game into an MDP over joint
states and the player's own actions::

    P^k_i(s, a_i, s') = sum_{a_-i} pi^{k-1}_{-i}(a_-i | s) P(s, (a_i, a_-i), s'),
    R^k_i(s, a_i)     = sum_{a_-i} pi^{k-1}_{-i}(a_-i | s) R_i(s, (a_i, a_-i)),

solved by value iteration; ``pi^k_i ∝ exp(beta Q^k_i)``. The paper's competitors use K = 1.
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

__all__ = ["LevelKPlanner", "level_zero_policy", "best_response", "level_k_policy"]


def level_zero_policy(game: MarkovGame, player: int, beta: float) -> torch.Tensor:
    """Level 0 of ``player``, who plans as if alone (``pi^0_i``, lifted to joint states).

    :param game: the Markov game.
    :param player: 0 (blue) or 1 (yellow).
    :param beta: the inverse temperature.
    :returns: (S, 5) over joint states (uniform at ``terminal``).
    """
    P, R = game.solo_transition(player)
    q = mdp_value_iteration(P, R, discount=game.gamma)
    solo = soft_policy(q, beta)
    out = torch.full((game.num_states, N_ACTIONS), 1.0 / N_ACTIONS, dtype=solo.dtype)
    out[:-1] = solo[torch.from_numpy(game.state_cells[:, player])]
    return out


def best_response(game: MarkovGame, player: int, other_policy: torch.Tensor, beta: float):
    """``player``'s Boltzmann best response to the other's policy (``P^k_i``, ``R^k_i`` above).

    :param game: the Markov game.
    :param player: 0 (blue) or 1 (yellow).
    :param other_policy: (S, 5) the other player's policy over joint states.
    :param beta: the inverse temperature.
    :returns: ``(policy, Q)``, each (S, 5).
    """
    pairs = game.transition.reshape(game.num_states, N_ACTIONS, N_ACTIONS, game.num_states)
    rewards = game.reward[..., player].reshape(game.num_states, N_ACTIONS, N_ACTIONS)
    if player == 1:
        pairs, rewards = pairs.transpose(1, 2), rewards.transpose(1, 2)
    P = torch.einsum("sabt,sb->sat", pairs, other_policy)
    R = torch.einsum("sab,sb->sa", rewards, other_policy)
    q = mdp_value_iteration(P, R, discount=game.gamma)
    return soft_policy(q, beta), q


def level_k_policy(game: MarkovGame, player: int, k: int, beta: float):
    """``player``'s level-``k`` policy, by recursion on the other's level ``k - 1``.

    :param game: the Markov game.
    :param player: 0 (blue) or 1 (yellow).
    :param k: the level, >= 0.
    :param beta: the inverse temperature (every level).
    :returns: ``(policy, Q)``, each (S, 5) (Q is None at level 0).
    """
    if k == 0:
        return level_zero_policy(game, player, beta), None
    other, _ = level_k_policy(game, 1 - player, k - 1, beta)
    return best_response(game, player, other, beta)


@dataclass(frozen=True)
class LevelKPlanner:
    """Play level ``k`` (a planner for ``ige.plan``).

    ``LevelKPlanner(k=1, beta=4)(game, PlayerTask(i))`` is a :class:`PlayerPolicy` with
    ``probs`` (S, 5) and ``q`` (S, 5).

    :param k: the level, a non-negative integer.
    :param beta: the inverse temperature of every level.
    """

    k: int = 1
    beta: float = 4.0

    def __post_init__(self):
        if int(self.k) != self.k or self.k < 0:
            raise ValueError(f"LevelKPlanner: k must be a non-negative integer, got {self.k}")
        if float(self.beta) < 0:
            raise ValueError(f"LevelKPlanner: beta must be >= 0, got {self.beta}")

    def cache_key(self):
        """What makes two level-k planners plan the same."""
        return ("LevelKPlanner", int(self.k), float(self.beta))

    def __call__(self, body: MarkovGame, task: PlayerTask, **options) -> PlayerPolicy:
        """Plan for ``task.player`` in the game ``body``.

        :param body: the :class:`MarkovGame` (the ``body`` of ``ige.plan``).
        :param task: the :class:`PlayerTask`.
        :param options: none are taken (``TypeError`` otherwise).
        :returns: the player's level-k :class:`PlayerPolicy`.
        """
        reject_options(self, options)
        probs, q = level_k_policy(body, task.player, int(self.k), float(self.beta))
        return PlayerPolicy(probs=probs, player=task.player, q=q)
