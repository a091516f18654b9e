"""Intention inference: the observer's model of the other player (Kleiman-Weiner et al. 2016).

An intention latent picks the planner behind the ``ige.plan`` primitive, cooperative (the
group agent's marginal, :class:`~ppl_ige.planning.joint_planning.JointPlanner`) or
competitive (level-K, :class:`~ppl_ige.planning.level_k.LevelKPlanner`), and each of the
other player's moves is one observed site:

    P(I_j | moves of j) ∝ P(I_j) prod_t pi_{I_j}(a_{j,t} | s_t).

Lesions (the paper's "only cooperate" / "only compete") are the same program with the prior
conditioned to a point mass, P(cooperative) = 1 or 0 (:func:`lesioned_prior`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pyro
import pyro.distributions as dist
import torch

import ppl_ige as ige
from ppl_ige.planning.joint_planning import JointPlanner
from ppl_ige.planning.level_k import LevelKPlanner
from ppl_ige.planning.markov_game import MarkovGame, PlayerPolicy, PlayerTask

__all__ = ["LESIONS", "ByIntention", "planners", "intention_model", "intention_log_odds", "lesioned_prior"]

LESIONS = ("only-cooperate", "only-compete")
"""The paper's lesioned models: the intention prior fixed at P(cooperative) = 1 or 0."""


@dataclass(frozen=True)
class ByIntention:
    """A planner for ``ige.plan`` whose keyword option ``intention`` picks the planner.

    ``ige.plan(game, task, planner=ByIntention(competitive, cooperative), intention=I)`` runs
    both planners through ``ige.plan`` (so ``ige.handlers.cache`` memoizes each) and returns
    the :class:`PlayerPolicy` of ``cooperative`` where ``I == 1`` and of ``competitive``
    where ``I == 0``: ``probs`` has shape ``I.shape + (S, 5)``, so the plan broadcasts over
    an enumerated intention (the batching rule of docs/architecture.md).

    :param competitive: the planner of a competing player (``I == 0``).
    :param cooperative: the planner of a cooperating player (``I == 1``).
    """

    competitive: LevelKPlanner
    cooperative: JointPlanner

    def cache_key(self):
        """What makes two such planners plan the same: the two planners."""
        return ("ByIntention", self.competitive.cache_key(), self.cooperative.cache_key())

    def __call__(self, body: MarkovGame, task: PlayerTask, *, intention, **options) -> PlayerPolicy:
        """Plan ``task`` with the planner each intention picks.

        :param body: the :class:`MarkovGame` (the ``body`` of ``ige.plan``).
        :param task: the :class:`PlayerTask` of the player observed.
        :param intention: 1 = cooperative, 0 = competitive; a tensor of any shape (...).
        :param options: passed on to both planners' ``ige.plan``.
        :returns: the :class:`PlayerPolicy` with ``probs`` (..., S, 5).
        """
        intention = torch.as_tensor(intention)
        plans = [ige.plan(body, task, planner=p, **options) for p in (self.competitive, self.cooperative)]
        stacked = torch.stack([p.probs for p in plans])
        return PlayerPolicy(probs=stacked[intention.long()], player=task.player)


def planners(w: float = 0.5, beta: float = 4.0, k: int = 1, norm_counts=None,
             norm_weight: float = 0.0) -> ByIntention:
    """The two planners an intention chooses between.

    :param w: blue's weight in the group utility of the cooperative planner.
    :param beta: the inverse temperature of both.
    :param k: the competitor's level.
    :param norm_counts: (S, 25) counts of earlier joint actions (the norm bonus), or None.
    :param norm_weight: eta, the norm bonus per earlier use of a joint action.
    :returns: the :class:`ByIntention` planner.
    """
    return ByIntention(competitive=LevelKPlanner(k=k, beta=beta),
                       cooperative=JointPlanner(w=w, beta=beta, norm_counts=norm_counts,
                                                norm_weight=norm_weight))


def intention_model(game: MarkovGame, observer: int, states, moves, prior: float = 0.5, w: float = 0.5,
                    beta: float = 4.0, k: int = 1, norm_counts=None, norm_weight: float = 0.0):
    """``observer``'s model of the other player: its intention and its moves.

    ``cooperative ~ Bernoulli(prior)``; the intention picks the planner of
    ``ige.plan(game, PlayerTask(other), ...)`` (joint planning with weight ``w``, or level-k);
    then one observed site ``move_t ~ Categorical(pi(. | states[t]))`` per move of the other
    player, in order (the sequential protocol: ``enumerate`` gives the posterior after each
    move, SMC steps through them).

    :param game: the Markov game.
    :param observer: 0 (blue) or 1 (yellow); the other player is observed.
    :param states: (T,) joint states before each move.
    :param moves: (T,) the other player's actions (indices into ``ACTIONS``).
    :param prior: P(cooperative).
    :param w: blue's weight in the group utility.
    :param beta: the inverse temperature of both planners.
    :param k: the competitor's level.
    :param norm_counts: (S, 25) counts of earlier joint actions, or None.
    :param norm_weight: eta, the norm bonus.
    :returns: the sampled ``cooperative`` latent (a float64 tensor, 1 = cooperative).
    :raises ValueError: for an observer other than 0 or 1, or states and moves of different lengths.
    """
    if observer not in (0, 1):
        raise ValueError(f"intention_model: observer must be 0 (blue) or 1 (yellow), got {observer!r}")
    if len(states) != len(moves):
        raise ValueError(f"intention_model: {len(states)} states but {len(moves)} moves")
    other = 1 - observer
    cooperative = pyro.sample("cooperative", dist.Bernoulli(torch.tensor(float(prior), dtype=torch.float64)))
    policy = ige.plan(game, PlayerTask(other), planner=planners(w, beta, k, norm_counts, norm_weight),
                      intention=cooperative)
    for t, (s, a) in enumerate(zip(states, moves)):
        move = dist.Categorical(logits=policy.at(int(s)).log())
        pyro.sample(f"move_{t}", move, obs=torch.tensor(int(a)))
    return cooperative


def intention_log_odds(coop_policy: np.ndarray, comp_policy: np.ndarray, states, moves) -> np.ndarray:
    """The log likelihood ratio of cooperation after each move: the direct vectorized Bayes
    update of :func:`intention_model`, ``sum_{t' <= t} log pi_coop(a_t' | s_t') - log pi_comp(a_t' | s_t')``
    (add the prior log odds for the posterior's).

    :param coop_policy: (S, 5) the observed player's cooperative policy.
    :param comp_policy: (S, 5) its competitive policy.
    :param states: (T,) joint states before each move.
    :param moves: (T,) the observed player's actions.
    :returns: (T,) the cumulative log likelihood ratios.
    """
    states, moves = np.asarray(states, dtype=int), np.asarray(moves, dtype=int)
    return np.cumsum(np.log(coop_policy[states, moves]) - np.log(comp_policy[states, moves]))


def lesioned_prior(prior: float, lesion: str | None) -> float:
    """The intention prior P(cooperative) of a model: ``prior`` for the full model, a point
    mass for a lesion.

    :param prior: the full model's prior, in [0, 1].
    :param lesion: None, "only-cooperate" (P = 1) or "only-compete" (P = 0).
    :returns: the prior the model plays with.
    :raises ValueError: for an unknown lesion.
    """
    if lesion is None:
        return prior
    if lesion not in LESIONS:
        raise ValueError(f"unknown lesion {lesion!r}; choose one of {', '.join(LESIONS)}")
    return 1.0 if lesion == "only-cooperate" else 0.0
