"""Repeated play as one generative model: intentions that can change between rounds.

Each player j has an intention per round, ``I_j^r`` (1 = cooperate: act on the group agent's
marginal; 0 = compete: level-K), a latent Markov chain over rounds whose transition is the
reciprocity the players use (Kleiman-Weiner et al. 2016: a player cooperates with one it
believes cooperative, competes with one it believes competitive):

    P(I_j^{r+1} = 1 | I_j^r, D_{1..r}) = lambda I_j^r + (1 - lambda) rho(c_j^r),
    rho(c) = epsilon + (1 - 2 epsilon) [c >= 1/2]        (``rule="threshold"``)
    rho(c) = epsilon + (1 - 2 epsilon) c                  (``rule="matching"``)

where ``c_j^r = P(I_i^r = 1 | D_{1..r})`` is j's belief, at the end of round r, that the
other player i cooperated in it; ``lambda`` (inertia) keeps a player's own intention and
``epsilon`` (a lapse) lets mutual competition, or cooperation, end. ``I_j^1 ~
Bernoulli(prior)``. Within a round each move is observed: ``a_{j,t} ~ pi_{I_j^r}(. | s_t)``.

The players' beliefs are this model's filtered posteriors. Given the data, the two chains
are independent (each player's moves depend on its own intention only, and a transition
depends on its own previous intention and on the data), so the filter runs per player:
the prior of round r+1 is ``lambda P(I_j^r = 1 | D_{1..r}) + (1 - lambda) rho(c_j^r)`` and
the posterior after move t of round r is the prior times the moves' likelihood so far,
normalized. :func:`filter_match` is that filter (the fast path, used by play and by the
observer); :func:`repeated_play_model` is the same model as a Pyro program with
``pyro.markov`` over rounds, inverted exactly by ``ppl_ige.inference.enumerate`` (the tests
hold the two equal, and both equal to brute-force enumeration over intention sequences).
A lesioned model fixes every intention (``prior`` 1 or 0 and no lapse).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pyro
import pyro.distributions as dist
import torch

from ppl_ige.deprecation import renamed_exports

from .constants import INERTIA, LAPSE, RECIPROCITY_RULE

__all__ = ["Reciprocity", "RoundPolicies", "filter_match", "round_posteriors", "next_round_prior",
           "repeated_play_model", "MatchPosteriors"]


@dataclass(frozen=True)
class Reciprocity:
    """The transition of the intention chain.

    :param lapse: epsilon, the probability of acting against what the belief recommends.
    :param inertia: lambda, the weight of a player's own previous intention.
    :param rule: "threshold" (cooperate when the belief is >= 1/2) or "matching" (cooperate
        with the probability the other cooperated).

    The defaults and the criteria that chose them are in :mod:`.constants`.
    """

    lapse: float = LAPSE
    inertia: float = INERTIA
    rule: str = RECIPROCITY_RULE

    def __post_init__(self):
        if not 0.0 <= self.lapse <= 0.5:
            raise ValueError(f"Reciprocity: lapse must be in [0, 0.5], got {self.lapse}")
        if not 0.0 <= self.inertia <= 1.0:
            raise ValueError(f"Reciprocity: inertia must be in [0, 1], got {self.inertia}")
        if self.rule not in ("threshold", "matching"):
            raise ValueError(f"Reciprocity: rule must be 'threshold' or 'matching', got {self.rule!r}")

    def reciprocate(self, belief):
        """rho(c): P(cooperate next round) recommended by the belief ``c`` that the other cooperated."""
        belief = np.asarray(belief, dtype=float)
        target = (belief >= 0.5).astype(float) if self.rule == "threshold" else belief
        return self.lapse + (1.0 - 2.0 * self.lapse) * target

    def next_cooperative(self, own, belief):
        """P(I^{r+1} = 1) given the player's own intention (or its probability) ``own`` and its
        belief ``belief`` about the other."""
        return self.inertia * np.asarray(own, dtype=float) + (1.0 - self.inertia) * self.reciprocate(belief)


@dataclass(frozen=True)
class RoundPolicies:
    """What each player's intention would make it do in one round.

    :param cooperate: (2, S, 5) each player's marginal of the group plan this round (its w and norms).
    :param compete: (2, S, 5) each player's level-K policy.
    """

    cooperate: np.ndarray
    compete: np.ndarray


@dataclass
class MatchPosteriors:
    """The filter over a match: each player's intention posteriors, round by round
    (``FilterResult`` before issue 29, a name the food trucks' filter shares; the old name warns).

    :param priors: (R, 2) P(I_j^r = 1 | D_{1..r-1}) for player j = blue, yellow.
    :param traces: R arrays (T_r, 2): P(I_j^r = 1 | D_{1..r-1}, moves 0..t of round r).
    :param ends: (R, 2) the posteriors at the end of each round.
    """

    priors: np.ndarray
    traces: list
    ends: np.ndarray

    @property
    def both_cooperated(self) -> np.ndarray:
        """(R,) P(both cooperated in round r | D_{1..r}) (the chains are independent given the data)."""
        return self.ends.prod(-1)


def round_log_likelihoods(policies: RoundPolicies, states, moves) -> np.ndarray:
    """log pi_I(a_{j,t} | s_t) of every move, cumulated over the round: (T, 2 players, 2 intentions),
    intention 0 = compete, 1 = cooperate."""
    states, moves = np.asarray(states, dtype=int), np.asarray(moves, dtype=int)
    out = np.empty((len(states), 2, 2))
    with np.errstate(divide="ignore"):                 # a move one intention never makes rules it out
        for j in (0, 1):
            out[:, j, 0] = np.log(policies.compete[j][states, moves[:, j]])
            out[:, j, 1] = np.log(policies.cooperate[j][states, moves[:, j]])
    impossible = np.isneginf(out).all(-1)
    if impossible.any():
        t, j = np.argwhere(impossible)[0]
        raise ValueError(f"move {t} of {'blue' if j == 0 else 'yellow'} has probability 0 under both "
                         "intentions: the moves are not of this game's model")
    return np.cumsum(out, 0)


def posterior_cooperative(prior, log_lik) -> np.ndarray:
    """P(I = 1 | moves) from P(I = 1) = ``prior`` (...,) and cumulative log likelihoods
    (..., 2) of intentions 0 and 1 (a point-mass prior stays a point mass)."""
    prior = np.asarray(prior, dtype=float)
    with np.errstate(divide="ignore"):
        log_post = np.stack([np.log1p(-prior) + log_lik[..., 0], np.log(prior) + log_lik[..., 1]], -1)
    top = log_post.max(-1, keepdims=True)
    p = np.exp(log_post - top)
    return p[..., 1] / p.sum(-1)


def round_posteriors(prior, policies: RoundPolicies, states, moves) -> np.ndarray:
    """The filter within a round: (T, 2) P(I_j = 1 | the round's prior (2,), moves 0..t of the round)."""
    prior = np.broadcast_to(np.asarray(prior, dtype=float), (2,))
    return posterior_cooperative(prior[None, :], round_log_likelihoods(policies, states, moves))


def next_round_prior(rule: Reciprocity, start, end) -> np.ndarray:
    """The next round's prior (2,): the chain's transition under this round's posterior ``end``
    (2,), each player's belief about the other being the other's entry of ``end``; a point-mass
    ``start`` (a lesion) stays fixed."""
    start = np.broadcast_to(np.asarray(start, dtype=float), (2,))
    return np.where(np.isin(start, (0.0, 1.0)), start, rule.next_cooperative(end, end[::-1]))


def filter_match(rounds, policies, rule: Reciprocity, prior=0.5) -> MatchPosteriors:
    """The players' (and any observer's) beliefs over a match: the exact filter of the model.

    :param rounds: R pairs ``(states (T,), moves (T, 2))``.
    :param policies: R :class:`RoundPolicies` (or one for every round).
    :param rule: the :class:`Reciprocity` of the chain.
    :param prior: P(I_j^1 = 1), a number or (2,); 1 or 0 fixes every round's intention (a lesion).
    :returns: the :class:`MatchPosteriors`.
    """
    rounds = list(rounds)
    if isinstance(policies, RoundPolicies):
        policies = [policies] * len(rounds)
    if len(policies) != len(rounds):
        raise ValueError(f"filter_match: {len(rounds)} rounds but {len(policies)} round policies")
    start = np.broadcast_to(np.asarray(prior, dtype=float), (2,)).copy()
    priors, traces = [], []
    current = start
    for (states, moves), pol in zip(rounds, policies):
        priors.append(current)
        traces.append(round_posteriors(current, pol, states, moves))
        current = next_round_prior(rule, start, traces[-1][-1])
    return MatchPosteriors(priors=np.array(priors), traces=traces, ends=np.array([t[-1] for t in traces]))


def repeated_play_model(rounds, policies, rule: Reciprocity, beliefs, prior=0.5):
    """The repeated-play model as a Pyro program (intention chains over rounds, moves observed).

    ``I_j^1 ~ Bernoulli(prior)``; ``I_j^{r+1} ~ Bernoulli(lambda I_j^r + (1 - lambda) rho(c_j^r))``
    under ``pyro.markov``; each move ``a_{j,t} ~ Categorical(pi_{I_j^r}(. | s_t))``. Sites:
    ``intent_{j}_{r}`` and ``move_{r}_{t}_{j}`` (in play order: round, move, blue then yellow).

    :param rounds: R pairs ``(states (T,), moves (T, 2))``.
    :param policies: R :class:`RoundPolicies`.
    :param rule: the :class:`Reciprocity`.
    :param beliefs: (R, 2) c_j^r, each player's belief at the end of round r that the other
        cooperated: a function of the data, the players' own inference (:func:`filter_match`'s
        ``ends[:, ::-1]``), passed in so the program stays one Markov chain per player.
    :param prior: P(I_j^1 = 1); 1 or 0: every round's intention fixed (a lesion).
    :returns: the last round's intentions.
    """
    start = np.broadcast_to(np.asarray(prior, dtype=float), (2,))
    beliefs = np.asarray(beliefs, dtype=float)
    intent = [None, None]
    for r in pyro.markov(range(len(rounds))):
        states, moves = rounds[r]
        pol = policies[r]
        for j in (0, 1):
            if r == 0 or start[j] in (0.0, 1.0):
                p = torch.tensor(float(start[j]), dtype=torch.float64)
            else:
                recip = float(rule.reciprocate(beliefs[r - 1, j]))
                p = rule.inertia * intent[j].double() + (1.0 - rule.inertia) * recip
            intent[j] = pyro.sample(f"intent_{j}_{r}", dist.Bernoulli(p))
        table = [torch.stack([torch.as_tensor(pol.compete[j]), torch.as_tensor(pol.cooperate[j])])
                 for j in (0, 1)]                                             # (2 intentions, S, 5)
        for t, (s, pair) in enumerate(zip(states, moves)):
            for j in (0, 1):
                move = dist.Categorical(probs=table[j][intent[j].long(), int(s)])
                pyro.sample(f"move_{r}_{t}_{j}", move, obs=torch.tensor(int(pair[j])))
    return intent


__getattr__ = renamed_exports(__name__, {"FilterResult": "MatchPosteriors"}, globals())  # one release
