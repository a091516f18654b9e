"""The policy tables of repeated play and virtual bargaining's weight posterior.

Repeated play (:mod:`.play`) acts on numpy tables planned once per game: each player's
level-k policy, and the group agent's joint Q, joint policy and marginals at every weight of
``W_GRID``. Virtual bargaining (Kleiman-Weiner et al. 2016) infers the weight ``w`` of the
group utility ``w U_b + (1 - w) U_y`` from the joint moves so far,

    P(w | moves) ∝ prod_t pi_G(a_t | s_t; w),

on the 21 weights of ``W_GRID`` (uniform prior), each round weighted by the posterior that
both players cooperated in it, and the next joint plan uses the grid weight nearest the
posterior mean.

A :class:`PolicyTables` is an object the caller builds once and passes on: nothing is
cached behind the caller's back.
"""

from __future__ import annotations

import numpy as np
import torch

import ppl_ige as ige
from ppl_ige.planning.joint_planning import joint_policy, joint_q, marginals
from ppl_ige.planning.level_k import LevelKPlanner
from ppl_ige.planning.markov_game import MarkovGame, PlayerTask

__all__ = ["W_GRID", "PolicyTables", "weight_posterior", "weight_posterior_mean", "nearest_weight"]

W_GRID = torch.linspace(0.0, 1.0, 21, dtype=torch.float64)
"""The weights over which virtual bargaining infers w (uniform prior)."""


def _grid_index(w: float) -> int:
    """The index of the point of ``W_GRID`` nearest ``w``."""
    return int(np.abs(W_GRID.numpy() - float(w)).argmin())


def nearest_weight(w: float) -> float:
    """The point of ``W_GRID`` nearest ``w`` (the group plans with grid weights).

    :param w: a weight in [0, 1].
    :returns: the grid weight.
    """
    return float(W_GRID.numpy()[_grid_index(w)])


class PolicyTables:
    """The policy tables of one game for the simulator (numpy arrays).

    The level-k policies are planned through ``ige.plan`` under
    ``ige.handlers.cache(store=store)``, so a caller that passes the store of its own
    inference shares those plans.

    :param game: the Markov game.
    :param beta: the inverse temperature of every policy.
    :param k: the competitors' level.
    :param store: a plan store (a dict) to read and write, or None (a new one).

    The attributes: ``compete`` (2, S, 5) each player's level-k policy; ``q_grid``
    (21, S, 25) the joint Q at every weight of ``W_GRID``; ``log_joint_grid`` (21, S, 25)
    the log joint policies there (virtual bargaining's likelihood); ``coop_grid``
    (21, 2, S, 5) the players' marginals; ``w_grid`` (21,).
    """

    def __init__(self, game: MarkovGame, beta: float = 4.0, k: int = 1, *, store: dict | None = None):
        self.game, self.beta, self.k = game, float(beta), int(k)
        level_k = LevelKPlanner(k=self.k, beta=self.beta)
        with ige.handlers.cache(store=store):
            self.compete = np.stack([ige.plan(game, PlayerTask(i), planner=level_k).probs.numpy()
                                     for i in (0, 1)])                                # (2, S, 5)
        self.q_grid = joint_q(game, W_GRID)                                          # (W, S, 25)
        self.log_joint_grid = torch.log_softmax(self.beta * self.q_grid, -1).numpy()  # (W, S, 25)
        self.coop_grid = marginals(joint_policy(self.q_grid, self.beta)).numpy()       # (W, 2, S, 5)
        self.w_grid = W_GRID.numpy()

    def cooperate(self, w: float, norm_counts=None, norm_weight: float = 0.0) -> np.ndarray:
        """Each player's marginal of the joint policy at weight ``w``.

        A point of ``W_GRID`` plans from the stored Q; any other weight runs value iteration.

        :param w: blue's weight in the group utility.
        :param norm_counts: (S, 25) counts of earlier joint actions (numpy), or None.
        :param norm_weight: eta, the norm bonus per earlier use.
        :returns: (2, S, 5).
        """
        i = _grid_index(w)
        on_grid = abs(self.w_grid[i] - w) < 1e-12
        if on_grid and (norm_counts is None or not norm_weight):
            return self.coop_grid[i]
        q = self.q_grid[i] if on_grid else joint_q(self.game, w)
        counts = None if norm_counts is None else torch.from_numpy(norm_counts)
        return marginals(joint_policy(q, self.beta, counts, norm_weight)).numpy()

    def weight_log_likelihood(self, states, moves) -> np.ndarray:
        """``sum_t log pi_G(a_t | s_t; w)`` of one round at every weight of ``W_GRID``.

        :param states: (T,) joint states before each move.
        :param moves: (T, 2) the actions of blue and yellow.
        :returns: (21,).
        """
        states, moves = np.asarray(states, dtype=int), np.asarray(moves, dtype=int)
        joint = self.game.joint_index(moves[:, 0], moves[:, 1])
        return self.log_joint_grid[:, states, joint].sum(-1)


def weight_posterior(tables: PolicyTables, rounds, weights=None) -> np.ndarray:
    """Virtual bargaining: P(w | joint moves) on ``W_GRID`` (uniform prior).

    The joint plan explains a round's moves only if both players cooperated in it, so each
    round's log likelihood counts with the posterior that they did:
    ``log P(w | D) = sum_r q_r sum_t log pi_G(a_{r,t} | s_{r,t}; w) + const``.

    :param tables: the game's :class:`PolicyTables`.
    :param rounds: iterable of ``(states (T,), moves (T, 2))``; the likelihood of each joint
        move is the group agent's joint policy ``pi_G(a_b, a_y | s; w)``.
    :param weights: (R,) q_r, P(both cooperated in round r) (default 1 for every round).
    :returns: (21,) the posterior.
    """
    rounds = list(rounds)
    weights = np.ones(len(rounds)) if weights is None else np.asarray(weights, dtype=float)
    if len(weights) != len(rounds):
        raise ValueError(f"weight_posterior: {len(rounds)} rounds but {len(weights)} weights")
    log_post = np.zeros(len(W_GRID))
    for (states, moves), q in zip(rounds, weights):
        if q > 0:
            log_post = log_post + q * tables.weight_log_likelihood(states, moves)
    return normalized(log_post)


def normalized(log_post) -> np.ndarray:
    """The posterior (21,) on ``W_GRID`` of an unnormalized log posterior."""
    post = np.exp(log_post - log_post.max())
    return post / post.sum()


def weight_posterior_mean(log_post) -> float:
    """The posterior mean of w from an unnormalized log posterior (21,) on ``W_GRID``."""
    return float(np.dot(normalized(log_post), W_GRID.numpy()))
