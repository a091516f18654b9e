"""Repeated play of a grid game between two model players (Kleiman-Weiner et al. 2016).

Each round every player acts on its intention (the joint plan's marginal, or level-k) and
infers the other's intention move by move (the direct Bayes update of
:func:`~.intention.intention_model`). Between rounds:

* reciprocity: a player cooperates in the next round when its posterior that the other
  cooperates is >= 0.5; its belief is carried across rounds (the posterior of one round is
  the prior of the next); the opening intention is drawn from the prior;
* virtual bargaining: the group weight ``w`` is re-inferred from the joint moves so far
  (:func:`~.policies.weight_posterior`) and the next joint plan uses the grid weight
  nearest the posterior mean;
* the norm bonus (optional): counts of earlier joint actions added to the joint Q.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ppl_ige.planning.markov_game import ACTIONS, N_ACTIONS, N_JOINT, MarkovGame

from .intention import intention_log_odds, lesioned_prior
from .maps import make_game
from .policies import W_GRID, PolicyTables, nearest_weight, weight_posterior

__all__ = ["Round", "Match", "play_match", "play_round"]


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
    :param log_odds: (2,) the posterior log odds at the end (carried to the next round).
    """

    states: np.ndarray
    moves: np.ndarray
    scores: np.ndarray
    entered: np.ndarray
    p_cooperative: np.ndarray
    p_trace: np.ndarray
    intentions: np.ndarray
    w: float
    log_odds: np.ndarray

    @property
    def joint_success(self) -> bool:
        """Both players entered their goals (necessarily on the same, last move)."""
        return bool(self.entered.all())

    def to_json(self) -> dict:
        """The round as plain JSON values (the ``ppl-ige grid-game --json`` rows).

        :returns: a dict of ``joint_success``, ``scores``, ``moves`` (action names),
            ``p_cooperative``, ``intentions`` ("cooperate" / "compete") and ``w``.
        """
        return {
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


def _probability(log_odds):
    """The logistic function: probabilities of log odds (``inf`` -> 1, ``-inf`` -> 0)."""
    with np.errstate(over="ignore"):
        return 1.0 / (1.0 + np.exp(-np.asarray(log_odds, dtype=float)))


def _match_tables(name: str, beta: float, k: int, tables: PolicyTables | None) -> PolicyTables:
    """The caller's ``tables`` checked against the match's settings, or new ones."""
    if tables is None:
        return PolicyTables(make_game(name), beta, k)
    if (tables.game.name, tables.beta, tables.k) != (name, float(beta), int(k)):
        raise ValueError(f"play_match: tables are of game {tables.game.name!r}, beta {tables.beta}, "
                         f"k {tables.k}; the match is of {name!r}, beta {beta}, k {k}")
    return tables


def play_match(name: str, rounds: int = 30, seed: int = 0, lesion: str | None = None, beta: float = 4.0,
               prior: float = 0.5, k: int = 1, norm_weight: float = 0.0, bargain: bool = True, *,
               tables: PolicyTables | None = None) -> Match:
    """Repeated play of game ``name`` between two model players.

    Each round: every player acts on its intention (joint-plan marginal, or level-k); each
    infers the other's intention move by move (the direct Bayes update of
    :func:`~.intention.intention_model`, which the tests hold equal to ``enumerate`` on the
    program); the round ends when a goal is entered or after ``game.max_moves`` moves. Then
    reciprocity sets the next intentions, virtual bargaining re-infers ``w`` (unless
    ``bargain`` is False) and the norm counts grow (when ``norm_weight`` > 0).

    :param name: the game, "A" to "D".
    :param rounds: rounds to play, >= 1.
    :param seed: seeds the opening intentions and every move.
    :param lesion: None, "only-cooperate" or "only-compete" (fixes both players' intention).
    :param beta: the inverse temperature of every policy, >= 0.
    :param prior: the opening P(cooperative) of the full model.
    :param k: the competitors' level.
    :param norm_weight: eta, the norm bonus (0: none).
    :param bargain: re-infer ``w`` between rounds (else w = 0.5 throughout).
    :param tables: the game's :class:`PolicyTables` at ``beta`` and ``k``, built once by the
        caller to share between matches (default: new ones for this match).
    :returns: the :class:`Match`.
    :raises ValueError: for an unknown lesion, bad settings, or ``tables`` of other settings.
    """
    start_prior = lesioned_prior(prior, lesion)
    if rounds < 1:
        raise ValueError(f"play_match: rounds must be >= 1, got {rounds}")
    if not beta >= 0:
        raise ValueError(f"play_match: beta must be >= 0, got {beta}")
    if not 0.0 <= prior <= 1.0:
        raise ValueError(f"play_match: prior must be in [0, 1], got {prior}")
    tables = _match_tables(name, beta, k, tables)
    game = tables.game
    rng = np.random.default_rng(seed)
    with np.errstate(divide="ignore"):
        log_odds = np.full(2, np.log(start_prior) - np.log1p(-start_prior))
    intentions = (rng.random(2) < start_prior).astype(int)
    history = []
    norm_counts = np.zeros((game.n_states, N_JOINT)) if norm_weight else None
    match = Match(game=name, lesion=lesion)
    for _ in range(rounds):
        w = nearest_weight(np.dot(weight_posterior(tables, history), W_GRID.numpy())) if bargain else 0.5
        coop = tables.cooperate(w, norm_counts, norm_weight)
        rnd = play_round(game, rng, coop, tables.compete, intentions, log_odds, w=w)
        match.rounds.append(rnd)
        log_odds = rnd.log_odds
        history.append((rnd.states, rnd.moves))
        if norm_counts is not None:
            np.add.at(norm_counts, (rnd.states, game.joint_index(rnd.moves[:, 0], rnd.moves[:, 1])), 1.0)
        intentions = (rnd.p_cooperative >= 0.5).astype(int)
    return match


def play_round(game: MarkovGame, rng: np.random.Generator, coop: np.ndarray, comp: np.ndarray, intentions,
               log_odds, *, w: float = 0.5) -> Round:
    """One round: each player acts on its cooperative or competitive policy, and each infers
    the other's intention after every move (:func:`~.intention.intention_log_odds`).

    :param game: the Markov game.
    :param rng: the random generator (contests and moves).
    :param coop: (2, S, 5) each player's cooperative policy.
    :param comp: (2, S, 5) each player's competitive policy.
    :param intentions: (2,) 1 = player i acts on ``coop[i]``, 0 = on ``comp[i]``.
    :param log_odds: (2,) the players' prior log odds that the other cooperates.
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
    # observer i watches player 1 - i
    ratio = np.stack([intention_log_odds(coop[1 - i], comp[1 - i], states, moves[:, 1 - i])
                      for i in (0, 1)], -1)
    trace = _probability(log_odds[None, :] + ratio)
    return Round(states=states, moves=moves, scores=scores, entered=np.asarray(entered, dtype=bool),
                 p_cooperative=trace[-1], p_trace=trace, intentions=np.array(intentions), w=w,
                 log_odds=log_odds + ratio[-1])
