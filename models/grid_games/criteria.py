"""The criteria behind the constants of :mod:`.constants`, as functions of a seed set, and the
bias-corrected interval every grid-game figure is reported with.

Every function here plays seeded matches (:func:`~.play.play_match`, one match a seed, a seed
being one dyad) and returns one value per match, so that a caller can bootstrap over seeds, the
unit that varies. ``benchmarks/bench_grid_games.py`` applies each criterion on
:data:`.constants.TUNING_SEEDS` and shows it on :data:`.constants.EVALUATION_SEEDS`; the tests
check the evaluation set.

The interval is the BCa bootstrap (Efron 1987) over seeds, ``scipy.stats.bootstrap(method="BCa")``;
statistics of several games resample each game's matches on their own (the games' matches are
independent simulations).
"""

from __future__ import annotations

import numpy as np
from scipy import stats

from ppl_ige.planning.markov_game import MarkovGame

from .constants import LEVEL_K
from .maps import make_game
from .play import play_match
from .policies import PolicyTables
from .repeated import Reciprocity

__all__ = ["GAMES", "bca", "game_tables", "success_per_match", "cooperators_success", "mutual_competition",
           "left_per_match", "late_success", "convention_rate", "joint_success_by_intentions",
           "intentions_read", "expected_points", "payoffs"]

GAMES = "ABCD"


def bca(samples, statistic=np.mean, *, n_resamples: int = 4999, seed: int = 0) -> tuple[float, float, float]:
    """``(estimate, low, high)``: the statistic and its 95% BCa bootstrap interval.

    :param samples: one (n,) array of per-match values, or a tuple of such arrays (independent
        samples, each resampled on its own) when ``statistic`` takes several.
    :param statistic: a function of the sample(s) (numpy arrays) returning a number.
    :param n_resamples: bootstrap resamples.
    :param seed: the bootstrap's random seed (the interval is reproducible).
    :returns: the estimate on the data and the interval's ends (nan, nan when every value is equal).
    """
    samples = (np.asarray(samples, dtype=float),) if not isinstance(samples, tuple) else \
        tuple(np.asarray(s, dtype=float) for s in samples)
    estimate = float(statistic(*samples))
    if all(np.ptp(s) == 0 for s in samples):
        return estimate, estimate, estimate
    with np.errstate(invalid="ignore", divide="ignore"):
        res = stats.bootstrap(samples, statistic, n_resamples=n_resamples, method="BCa", vectorized=False,
                              paired=False, random_state=np.random.default_rng(seed))
    return estimate, float(res.confidence_interval.low), float(res.confidence_interval.high)


def game_tables(beta: float, k: int = LEVEL_K, gamma: float = 0.9) -> dict:
    """Each game's :class:`PolicyTables` at ``beta``, ``k`` and the discount ``gamma``.

    :returns: ``{name: PolicyTables}`` for A-D.
    """
    return {n: PolicyTables(MarkovGame(make_game(n).grid, name=n, gamma=gamma), beta, k) for n in GAMES}


def success_per_match(name: str, seeds, tables: dict, rounds: int = 30, **play) -> np.ndarray:
    """(n,) each seeded match's per-round joint success (the fraction of its rounds).

    :param name: the game.
    :param seeds: the seeds, one match each.
    :param tables: ``{name: PolicyTables}`` (:func:`game_tables`).
    :param rounds: rounds a match.
    :param play: passed to :func:`~.play.play_match` (lesion, rule, norm_weight, ...).
    """
    t = tables[name]
    return np.array([play_match(name, rounds, seed=s, beta=t.beta, k=t.k, tables=t, **play)
                     .joint_success.mean() for s in seeds])


def cooperators_success(seeds, beta: float, rounds: int = 30, gamma: float = 0.9,
                        tables: dict | None = None) -> dict:
    """The criterion of ``BETA`` (and of the discount): two cooperators' joint success, norms off.

    :param tables: the games' tables at ``beta`` and ``gamma`` (default: new ones).
    :returns: ``{game: (n,) per-match joint success}`` of the only-cooperate model.
    """
    tables = game_tables(beta, gamma=gamma) if tables is None else tables
    return {n: success_per_match(n, seeds, tables, rounds, lesion="only-cooperate", norm_weight=0.0)
            for n in GAMES}


def mutual_competition(match) -> tuple[bool, bool, list]:
    """``(entered, left, spells)`` of one match: whether it reached a round where both competed,
    whether it left mutual competition after the first such round, and the lengths (rounds) of its
    spells of mutual competition."""
    mutual = (np.array([r.intentions for r in match.rounds]) == 0).all(1)
    if not mutual.any():
        return False, False, []
    left = bool((~mutual[np.argmax(mutual):]).any())
    edges = np.diff(np.concatenate([[0], mutual.astype(int), [0]]))
    spells = (np.flatnonzero(edges == -1) - np.flatnonzero(edges == 1)).tolist()
    return True, left, spells


def left_per_match(seeds, lapse: float, rounds: int = 30, tables: dict | None = None) -> np.ndarray:
    """The criterion of ``LAPSE``: over the four games, norms off, every match that fell into
    mutual competition, 1 if it left it and 0 if not.

    :returns: (m,) 0/1 over the m matches (of 4 x n) that entered mutual competition.
    """
    tables = game_tables(4.0) if tables is None else tables
    out = []
    for n in GAMES:
        for s in seeds:
            entered, left, _ = mutual_competition(play_match(n, rounds, seed=s, rule=Reciprocity(lapse),
                                                             norm_weight=0.0, tables=tables[n]))
            if entered:
                out.append(float(left))
    return np.array(out)


def late_success(seeds, norm_weight: float, rounds: int = 30, tables: dict | None = None,
                 first_late: int = 10) -> np.ndarray:
    """The criterion of ``NORM_WEIGHT``: each seed's joint success in rounds ``first_late + 1`` to
    ``rounds`` of the full model, averaged over the four games.

    :returns: (n,) one value a seed (the four games' matches of that seed averaged).
    """
    tables = game_tables(4.0) if tables is None else tables
    per_game = [[play_match(n, rounds, seed=s, norm_weight=norm_weight, tables=tables[n])
                 .joint_success[first_late:].mean() for s in seeds] for n in GAMES]
    return np.mean(per_game, 0)


def convention_rate(matches) -> float:
    """Of the successful rounds after a successful round, the fraction that repeat its joint moves
    exactly (a convention kept)."""
    kept = total = 0
    for m in matches:
        wins = [r for r in m.rounds if r.joint_success]
        for a, b in zip(wins, wins[1:]):
            total += 1
            kept += int(a.moves.shape == b.moves.shape and (a.moves == b.moves).all())
    return kept / total if total else float("nan")


def joint_success_by_intentions(matches) -> dict:
    """The full model's joint success split by the round's intentions: ``{pair: (share of rounds,
    joint success in them)}`` with pair "CC", "CK" (one of each) or "KK" (C cooperate, K compete)."""
    rows = [("CC", "CK", "KK")[2 - int(r.intentions.sum())] for m in matches for r in m.rounds]
    success = np.array([r.joint_success for m in matches for r in m.rounds])
    rows = np.array(rows)
    return {p: (float((rows == p).mean()), float(success[rows == p].mean()) if (rows == p).any() else np.nan)
            for p in ("CC", "CK", "KK")}




def intentions_read(matches) -> tuple[float, float]:
    """How well the players read each other: ``(hit, false_alarm)``, the fraction of end-of-round
    beliefs >= 1/2 that the other cooperated among rounds where it did cooperate, and among rounds
    where it competed."""
    seen, truth = [], []
    for m in matches:
        for r in m.rounds:
            seen.extend(r.p_cooperative >= 0.5)             # blue's belief about yellow, yellow's about blue
            truth.extend(r.intentions[::-1] == 1)
    seen, truth = np.array(seen), np.array(truth)
    return float(seen[truth].mean()), float(seen[~truth].mean())

def expected_points(tables: PolicyTables, intentions, w: float = 0.5) -> np.ndarray:
    """(2,) each player's exact expected undiscounted points in one round in which blue and yellow
    act on ``intentions`` (1 cooperate: the group plan's marginal at ``w``; 0 compete: level-K).

    Policy evaluation over the round's ``max_moves`` joint moves, the players acting independently
    (``pi(a0, a1 | s) = pi_0(a0 | s) pi_1(a1 | s)``, as in play):
    ``V_t(s) = sum_a pi(a | s) [R(s, a) + sum_s' P(s' | s, a) V_{t-1}(s')]``, ``V_0 = 0``.
    """
    game = tables.game
    coop = tables.cooperate(w)
    acting = [coop[i] if intentions[i] else tables.compete[i] for i in (0, 1)]          # (S, 5) each
    joint = (acting[0][:, :, None] * acting[1][:, None, :]).reshape(game.num_states, -1)  # (S, 25)
    reward = np.einsum("sa,sap->sp", joint, game.reward.numpy())                         # (S, 2)
    move = np.einsum("sa,sat->st", joint, game.transition.numpy())                       # (S, S)
    value = np.zeros((game.num_states, 2))
    for _ in range(game.max_moves):
        value = reward + move @ value
    return value[game.start_state]


def payoffs(tables: PolicyTables, n: int = 1500, seed: int = 0, w: float = 0.5) -> dict:
    """A game's one-round payoffs by intentions: ``{(blue, yellow): (points (2,), simulated points
    (2,), joint success)}`` for every pair of intentions (1 cooperate, 0 compete): the exact expected
    points (:func:`expected_points`), and the mean points and joint success of ``n`` rounds played at
    group weight ``w`` (undiscounted points; a round ends at the first goal entered).

    A coordination game pays a player no more for competing against a cooperator than for
    cooperating with it (T <= R, in the prisoner's dilemma's letters); a social dilemma does
    (T > R > P > S: temptation, reward, punishment, sucker).
    """
    from .play import play_round

    rng = np.random.default_rng(seed)
    coop = tables.cooperate(w)
    out = {}
    for pair in ((1, 1), (1, 0), (0, 1), (0, 0)):
        rounds = [play_round(tables.game, rng, coop, tables.compete, np.array(pair)) for _ in range(n)]
        out[pair] = (expected_points(tables, pair, w), np.mean([r.scores for r in rounds], 0),
                     float(np.mean([r.joint_success for r in rounds])))
    return out
