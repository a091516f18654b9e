"""Repeated play of a grid game between two model players (Kleiman-Weiner et al. 2016).

Play samples the generative model of :mod:`.repeated`, and the players' beliefs are that
model's filter:

* each round every player acts on its intention (the group plan's marginal, or level-K);
* each infers the other's intention move by move (:func:`~.repeated.filter_match`: the
  round's prior times the moves' likelihood);
* between rounds a player's next intention is drawn from the chain's transition,
  reciprocity with a lapse (:class:`~.repeated.Reciprocity`), and every belief's next prior
  is the same transition under the posterior, so an intention can change and mutual
  competition can end;
* virtual bargaining re-infers the group weight ``w`` from the joint moves of the rounds so
  far, each weighted by the posterior that both cooperated in it
  (:func:`~.policies.weight_posterior`); the next joint plan uses the grid weight nearest
  the posterior mean;
* the norm bonus (optional): counts of earlier joint actions, weighted the same way, added
  to the joint Q.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ppl_ige.planning.markov_game import ACTIONS, N_ACTIONS, N_JOINT, MarkovGame

from .constants import BETA, LEVEL_K, NORM_WEIGHT, PRIOR_COOPERATIVE
from .intention import lesioned_prior
from .maps import make_game
from .policies import W_GRID, PolicyTables, nearest_weight, weight_posterior_mean
from .repeated import MatchPosteriors, Reciprocity, RoundPolicies, next_round_prior, round_posteriors

__all__ = ["Round", "Match", "play_match", "play_round", "observe_match"]


@dataclass
class Round:
    """One round of play.

    :param states: (T,) joint states before each move.
    :param moves: (T, 2) actions of blue and yellow.
    :param scores: (2,) undiscounted points.
    :param entered: (2,) bool, whether each player entered its goal.
    :param p_cooperative: (2,) at the end: blue's posterior that yellow cooperates, and the reverse.
    :param p_trace: (T, 2) the same after each move.
    :param intentions: (2,) 1 = cooperated, 0 = competed.
    :param w: the group weight the round was planned with.
    :param prior: (2,) P(player j cooperates) under the model before the round's first move
        (blue, yellow).
    """

    states: np.ndarray
    moves: np.ndarray
    scores: np.ndarray
    entered: np.ndarray
    p_cooperative: np.ndarray
    p_trace: np.ndarray
    intentions: np.ndarray
    w: float
    prior: np.ndarray

    @property
    def joint_success(self) -> bool:
        """Both players entered their goals (necessarily on the same, last move)."""
        return bool(self.entered.all())

    def to_json(self) -> dict:
        """The round as plain JSON values (the ``ppl-ige grid-game --json`` rows).

        :returns: a dict of ``joint_success``, ``scores``, ``moves`` (action names),
            ``states`` (the joint state before each move: a contest's winner is not in the
            moves), ``p_cooperative``, ``intentions`` ("cooperate" / "compete") and ``w``.
        """
        return {
            "states": [int(x) for x in self.states],
            "joint_success": self.joint_success,
            "scores": [float(x) for x in self.scores],
            "moves": [[ACTIONS[a] for a in pair] for pair in self.moves.tolist()],
            "p_cooperative": [float(x) for x in self.p_cooperative],
            "intentions": ["cooperate" if i else "compete" for i in self.intentions.tolist()],
            "w": float(self.w),
        }


@dataclass
class Match:
    """A match.

    :param game: the game's name.
    :param rounds: its :class:`Round` s, in order.
    :param lesion: the lesion, or None (the full model).
    """

    game: str
    rounds: list = field(default_factory=list)
    lesion: str | None = None

    @property
    def joint_success(self) -> np.ndarray:
        """(rounds,) bool, per round."""
        return np.array([r.joint_success for r in self.rounds])

    def to_json(self) -> dict:
        """The match as plain JSON values: ``game``, ``lesion`` and ``rounds`` (:meth:`Round.to_json`)."""
        return {"game": self.game, "lesion": self.lesion, "rounds": [r.to_json() for r in self.rounds]}


def _match_tables(name: str, beta: float, k: int, tables: PolicyTables | None) -> PolicyTables:
    """The caller's ``tables`` checked against the match's settings, or new ones."""
    if tables is None:
        return PolicyTables(make_game(name), beta, k)
    if (tables.game.name, tables.beta, tables.k) != (name, float(beta), int(k)):
        raise ValueError(f"play_match: tables are of game {tables.game.name!r}, beta {tables.beta}, "
                         f"k {tables.k}; the match is of {name!r}, beta {beta}, k {k}")
    return tables


class LearnedAcrossRounds:
    """What the players learn from round to round, each round counted by the posterior ``q`` that
    both cooperated in it: the group weight (virtual bargaining, the running
    ``sum_r q_r log pi_G(moves_r; w)`` of :func:`~.policies.weight_posterior`) and the norm
    counts of earlier joint actions.

    :param tables: the game's :class:`PolicyTables`.
    :param norm_weight: eta (0: no norms).
    :param bargain: re-infer ``w`` (else 0.5 throughout).
    """

    def __init__(self, tables: PolicyTables, norm_weight: float, bargain: bool):
        self.tables, self.norm_weight, self.bargain = tables, norm_weight, bargain
        self.log_weight = np.zeros(len(W_GRID))
        self.norm_counts = np.zeros((tables.game.num_states, N_JOINT)) if norm_weight else None

    def round_policies(self) -> tuple[float, RoundPolicies]:
        """The next round's grid weight and the policies it is played with."""
        w = nearest_weight(weight_posterior_mean(self.log_weight)) if self.bargain else 0.5
        coop = self.tables.cooperate(w, self.norm_counts, self.norm_weight)
        return w, RoundPolicies(coop, self.tables.compete)

    def record(self, states, moves, both: float) -> None:
        """Learn from a round whose players both cooperated with probability ``both``."""
        if both > 0:
            self.log_weight = self.log_weight + both * self.tables.weight_log_likelihood(states, moves)
        if self.norm_counts is not None:
            joint = self.tables.game.joint_index(moves[:, 0], moves[:, 1])
            np.add.at(self.norm_counts, (states, joint), both)


def play_match(name: str, rounds: int = 30, seed: int = 0, lesion: str | None = None, beta: float = BETA,
               prior: float = PRIOR_COOPERATIVE, k: int = LEVEL_K, norm_weight: float = NORM_WEIGHT,
               bargain: bool = True, *,
               rule: Reciprocity | None = None, tables: PolicyTables | None = None) -> Match:
    """Repeated play of game ``name`` between two model players, sampled from the model of
    :mod:`.repeated`.

    Each round: every player acts on its intention (joint-plan marginal, or level-K) and
    infers the other's move by move; the round ends when a goal is entered or after
    ``game.max_moves`` moves. Then each player's next intention is drawn from the chain's
    transition (``rule``) given its own intention and its belief about the other, virtual
    bargaining re-infers ``w`` (unless ``bargain`` is False) from the rounds weighted by the
    posterior that both cooperated, and the norm counts grow (when ``norm_weight`` > 0) by
    the same weights.

    :param name: the game, "A" to "D".
    :param rounds: rounds to play, >= 1.
    :param seed: seeds the intentions and every move.
    :param lesion: None, "only-cooperate" or "only-compete" (fixes both players' intention).
    :param beta: the inverse temperature of every policy, >= 0.
    :param prior: the opening P(cooperative) of the full model.
    :param k: the competitors' level.
    :param norm_weight: eta, the norm bonus (0: none; the default is :data:`.constants.NORM_WEIGHT`).
    :param bargain: re-infer ``w`` between rounds (else w = 0.5 throughout).
    :param rule: the intention chain's :class:`~.repeated.Reciprocity` (default ``Reciprocity()``,
        the constants of :mod:`.constants`).
    :param tables: the game's :class:`PolicyTables` at ``beta`` and ``k``, built once by the
        caller to share between matches (default: new ones for this match).
    :returns: the :class:`Match`.
    :raises ValueError: for an unknown lesion, bad settings, or ``tables`` of other settings.
    """
    start_prior = lesioned_prior(prior, lesion)
    rule = Reciprocity() if rule is None else rule
    if rounds < 1:
        raise ValueError(f"play_match: rounds must be >= 1, got {rounds}")
    if not beta >= 0:
        raise ValueError(f"play_match: beta must be >= 0, got {beta}")
    if not 0.0 <= prior <= 1.0:
        raise ValueError(f"play_match: prior must be in [0, 1], got {prior}")
    tables = _match_tables(name, beta, k, tables)
    game = tables.game
    rng = np.random.default_rng(seed)
    fixed = start_prior in (0.0, 1.0)
    belief_prior = np.full(2, start_prior)
    intentions = (rng.random(2) < start_prior).astype(int)
    learning = LearnedAcrossRounds(tables, norm_weight, bargain)
    match = Match(game=name, lesion=lesion)
    for _ in range(rounds):
        w, policies = learning.round_policies()
        rnd = play_round(game, rng, policies.cooperate, policies.compete, intentions, belief_prior, w=w)
        match.rounds.append(rnd)
        end = rnd.p_cooperative[::-1]                      # P(player j cooperated), j = blue, yellow
        learning.record(rnd.states, rnd.moves, float(end.prod()))
        belief_prior = next_round_prior(rule, np.full(2, start_prior), end)
        if not fixed:
            intentions = (rng.random(2) < rule.next_cooperative(intentions, end[::-1])).astype(int)
    return match


def play_round(game: MarkovGame, rng: np.random.Generator, coop: np.ndarray, comp: np.ndarray, intentions,
               prior=(0.5, 0.5), *, w: float = 0.5) -> Round:
    """One round: each player acts on its cooperative or competitive policy, and each infers
    the other's intention after every move (the round's step of :func:`~.repeated.filter_match`).

    :param game: the Markov game.
    :param rng: the random generator (contests and moves).
    :param coop: (2, S, 5) each player's cooperative policy.
    :param comp: (2, S, 5) each player's competitive policy.
    :param intentions: (2,) 1 = player i acts on ``coop[i]``, 0 = on ``comp[i]``.
    :param prior: (2,) P(player j cooperates) before the round (blue, yellow).
    :param w: the group weight ``coop`` was planned with (recorded on the round).
    :returns: the :class:`Round`.
    """
    acting = [coop[i] if intentions[i] else comp[i] for i in (0, 1)]
    s, states, moves = game.start_state, [], []
    scores, entered = np.zeros(2), np.zeros(2, dtype=bool)
    for _ in range(game.max_moves):
        u = rng.random(2)
        a = [min(int(np.searchsorted(np.cumsum(acting[i][s]), u[i])), N_ACTIONS - 1) for i in (0, 1)]
        states.append(s)
        moves.append(a)
        s, rewards, entered = game.sample_step(s, a[0], a[1], rng)
        scores += rewards
        if s == game.terminal:
            break
    states, moves = np.array(states), np.array(moves)
    prior = np.broadcast_to(np.asarray(prior, dtype=float), (2,))
    trace = round_posteriors(prior, RoundPolicies(coop, comp), states, moves)
    observers = trace[:, ::-1]                              # observer i's belief about the other
    return Round(states=states, moves=moves, scores=scores, entered=np.asarray(entered, dtype=bool),
                 p_cooperative=observers[-1], p_trace=observers, intentions=np.array(intentions), w=w,
                 prior=prior.copy())


def observe_match(tables: PolicyTables, rounds, *, lesion: str | None = None,
                  prior: float = PRIOR_COOPERATIVE, norm_weight: float = NORM_WEIGHT, bargain: bool = True,
                  rule: Reciprocity | None = None):
    """An observer's judgments of a played (or recorded) match, by the model the players use.

    Round by round, as play does: the group weight from virtual bargaining over the earlier
    rounds (each weighted by the posterior that both cooperated), the norm counts, the
    round's policies, and the filter of :func:`~.repeated.filter_match` over the moves.

    :param tables: the game's :class:`PolicyTables` (its beta and k are the model's).
    :param rounds: R pairs ``(states (T,), moves (T, 2))``.
    :param lesion, prior, norm_weight, bargain, rule: as for :func:`play_match`.
    :returns: ``(result, ws)``: the :class:`~.repeated.MatchPosteriors` (``traces[r][t, j]`` is
        P(player j cooperates in round r | everything up to move t)) and the (R,) weights.
    """
    rule = Reciprocity() if rule is None else rule
    start = np.full(2, lesioned_prior(prior, lesion))
    learning = LearnedAcrossRounds(tables, norm_weight, bargain)
    ws, priors, traces = [], [], []
    current = start
    for states, moves in rounds:
        states, moves = np.asarray(states, dtype=int), np.asarray(moves, dtype=int)
        w, policies = learning.round_policies()
        ws.append(w)
        priors.append(current)
        traces.append(round_posteriors(current, policies, states, moves))
        end = traces[-1][-1]
        learning.record(states, moves, float(end.prod()))
        current = next_round_prior(rule, start, end)
    result = MatchPosteriors(priors=np.array(priors), traces=traces, ends=np.array([t[-1] for t in traces]))
    return result, np.array(ws)
