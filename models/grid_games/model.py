"""Joint intentions in grid games: coordinate to cooperate or compete (Kleiman-Weiner et al. 2016).

Two players, blue (0) and yellow (1), play a grid game (:mod:`ppl_ige.planning.markov_game`)
for many rounds. In each round a player either cooperates (acts on its marginal of the
group agent's joint plan, :class:`~ppl_ige.planning.joint_planning.JointPlanner`) or
competes (level-1 best response, :class:`~ppl_ige.planning.level_k.LevelKPlanner`). While
it plays it infers which of the two the other player is doing from the other's moves:

    P(I_j | moves of j) ∝ P(I_j) prod_t pi_{I_j}(a_{j,t} | s_t),

written as a Pyro program (:func:`intention_model`): the intention latent picks the planner
behind the ``ige.plan`` primitive, and each of the other's moves is one observed site, so
``ppl_ige.inference.enumerate`` gives the posterior after every move (and SMC runs the same
program). Between rounds (repeated play, :func:`play_match`):

* reciprocity: a player cooperates in the next round when its posterior that the other
  cooperates is >= 0.5; its belief is carried across rounds (the posterior of one round is
  the prior of the next); the opening intention is drawn from the prior;
* virtual bargaining: the weight ``w`` of the group utility ``w U_b + (1 - w) U_y`` is
  re-inferred after each round from the joint moves so far,
  ``P(w | moves) ∝ prod_t pi_G(a_t | s_t; w)`` on a grid of 21 weights (uniform prior), and
  the next joint plan uses the grid weight nearest the posterior mean;
* the norm bonus (optional): counts of earlier joint actions added to the joint Q.

Lesions (the paper's "only cooperate" / "only compete") are the same program with the
intention prior conditioned to a point mass, P(cooperative) = 1 or 0: the posterior never
moves, and reciprocity then fixes the player's own intention.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np
import pyro
import pyro.distributions as dist
import torch

import ppl_ige as ige
from ppl_ige.planning.joint_planning import JointPlanner, joint_policy, joint_q, marginals
from ppl_ige.planning.level_k import LevelKPlanner
from ppl_ige.planning.markov_game import (
    ACTIONS,
    N_ACTIONS,
    N_JOINT,
    GridMap,
    MarkovGame,
    PlayerPolicy,
    PlayerTask,
    parse_grid,
)

__all__ = ["MAPS", "GAME_KINDS", "LESIONS", "make_game", "ByIntention", "intention_model",
           "intention_log_odds", "weight_posterior", "Round", "Match", "play_match", "play_round",
           "policy_tables", "PolicyTables", "W_GRID"]

MAPS = {
    "A": """
Y . B
. . .
b . y
""",
    "B": """
  Y   B
. b . y .
.   .   .
""",
    "C": """
. .
Y B
""",
    "D": """
        B
B . . b . y . . Y
        Y
""",
}
"""The four games of the paper's Fig. 3, as drawn in issue 5 (rows from the top; a cell every
second character, so the goals of B stand over columns 1 and 3: each goal is above the other
player, and the two must pass each other using the alcoves). In C blue starts on the Y goal
and yellow on the B goal."""

GAME_KINDS = {"A": "coordination", "B": "coordination", "C": "dilemma", "D": "dilemma"}
LESIONS = ("only-cooperate", "only-compete")
W_GRID = torch.linspace(0.0, 1.0, 21, dtype=torch.float64)
"""The weights over which virtual bargaining infers w (uniform prior)."""


@functools.lru_cache(maxsize=None)
def make_game(name: str) -> MarkovGame:
    """The grid game ``name`` in "A".."D" (cached)."""
    if name not in MAPS:
        raise ValueError(f"unknown grid game {name!r}; choose one of {', '.join(MAPS)}")
    grid = parse_grid(MAPS[name])
    if name == "C":
        grid = GridMap(cells=grid.cells, goals=grid.goals, starts=(grid.goals[1][0], grid.goals[0][0]))
    return MarkovGame(grid, name=name)


@dataclass(frozen=True)
class ByIntention:
    """A ``plan`` planner that lets an intention latent pick the planner.

    ``ige.plan(game, task, planner=ByIntention(competitive, cooperative), intention=I)`` runs
    both planners through ``ige.plan`` (so ``ige.handlers.cache`` memoizes each) and returns
    the :class:`PlayerPolicy` of ``cooperative`` where ``I == 1`` and of ``competitive``
    where ``I == 0``: ``probs`` has shape ``I.shape + (S, 5)``, so the plan broadcasts over
    an enumerated intention (DESIGN.md batching rule).
    """

    competitive: LevelKPlanner
    cooperative: JointPlanner

    def __call__(self, game: MarkovGame, task: PlayerTask, intention) -> PlayerPolicy:
        intention = torch.as_tensor(intention)
        plans = [ige.plan(game, task, planner=p) for p in (self.competitive, self.cooperative)]
        stacked = torch.stack([p.probs for p in plans])
        return PlayerPolicy(probs=stacked[intention.long()], player=task.player)


def planners(w: float = 0.5, beta: float = 4.0, k: int = 1, norm_counts=None, norm_weight: float = 0.0):
    """The two planners an intention chooses between."""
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

    :param states: (T,) joint states before each move.
    :param moves: (T,) the other player's actions (indices into ``ACTIONS``).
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
    """The log likelihood ratio of cooperation after each move, (T,): the direct vectorized
    Bayes update of :func:`intention_model` (add the prior log odds for the posterior)."""
    states, moves = np.asarray(states, dtype=int), np.asarray(moves, dtype=int)
    return np.cumsum(np.log(coop_policy[states, moves]) - np.log(comp_policy[states, moves]))


@dataclass
class Round:
    """One round of play.

    ``states`` (T,) joint states before each move; ``moves`` (T, 2) actions of blue and
    yellow; ``scores`` (2,) undiscounted points; ``p_cooperative`` (2,) at the end (blue's
    posterior that yellow cooperates, and the reverse); ``p_trace`` (T, 2) after each move;
    ``intentions`` (2,) 1 = cooperated; ``w`` the group weight the round was planned with;
    ``log_odds`` (2,) the posterior log odds at the end (carried to the next round).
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
    """A match: the game's name, its :class:`Round` s in order, and the lesion (or None)."""

    game: str
    rounds: list = field(default_factory=list)
    lesion: str | None = None

    @property
    def joint_success(self) -> np.ndarray:
        """(rounds,) bool."""
        return np.array([r.joint_success for r in self.rounds])

    def to_json(self) -> dict:
        return {"game": self.game, "lesion": self.lesion, "rounds": [r.to_json() for r in self.rounds]}


class PolicyTables:
    """The policy tables of one game for the simulator (numpy arrays).

    ``compete`` (2, S, 5) each player's level-k policy; ``q_grid`` (21, S, 25) the joint Q at
    every weight of ``W_GRID``; ``log_joint_grid`` the log joint policies there (virtual
    bargaining's likelihood); ``coop_grid`` (21, 2, S, 5) the players' marginals.
    """

    def __init__(self, game: MarkovGame, beta: float, k: int):
        self.game, self.beta = game, beta
        level_k = LevelKPlanner(k=k, beta=beta)
        with ige.handlers.cache(store=_PLAN_STORE):
            self.compete = np.stack([ige.plan(game, PlayerTask(i), planner=level_k).probs.numpy()
                                     for i in (0, 1)])                                # (2, S, 5)
        self.q_grid = joint_q(game, W_GRID)                                          # (W, S, 25)
        self.log_joint_grid = torch.log_softmax(beta * self.q_grid, -1).numpy()       # (W, S, 25)
        self.coop_grid = marginals(joint_policy(self.q_grid, beta)).numpy()            # (W, 2, S, 5)
        self.w_grid = W_GRID.numpy()

    def cooperate(self, w: float, norm_counts=None, norm_weight: float = 0.0) -> np.ndarray:
        """(2, S, 5) each player's marginal of the joint policy at weight ``w`` (a point of ``W_GRID``
        plans from the stored Q; any other weight runs value iteration)."""
        i = int(np.abs(self.w_grid - w).argmin())
        on_grid = abs(self.w_grid[i] - w) < 1e-12
        if on_grid and (norm_counts is None or not norm_weight):
            return self.coop_grid[i]
        q = self.q_grid[i] if on_grid else joint_q(self.game, w)
        counts = None if norm_counts is None else torch.from_numpy(norm_counts)
        return marginals(joint_policy(q, self.beta, counts, norm_weight)).numpy()


_PLAN_STORE: dict = {}


@functools.lru_cache(maxsize=32)
def policy_tables(name: str, beta: float = 4.0, k: int = 1) -> PolicyTables:
    """The :class:`PolicyTables` of game ``name`` (cached per process)."""
    return PolicyTables(make_game(name), beta, k)


def weight_posterior(name: str, rounds, beta: float = 4.0, k: int = 1) -> np.ndarray:
    """Virtual bargaining: P(w | joint moves) on ``W_GRID`` (uniform prior), (21,).

    ``rounds``: iterable of ``(states (T,), moves (T, 2))``; the likelihood of each joint move
    is the group agent's joint policy ``pi_G(a_b, a_y | s; w)``.
    """
    tables = policy_tables(name, float(beta), int(k))
    log_post = np.zeros(len(W_GRID))
    for states, moves in rounds:
        states, moves = np.asarray(states, dtype=int), np.asarray(moves, dtype=int)
        log_post = log_post + tables.log_joint_grid[:, states, moves[:, 0] * N_ACTIONS + moves[:, 1]].sum(-1)
    post = np.exp(log_post - log_post.max())
    return post / post.sum()


def _nearest_weight(w: float) -> float:
    """The point of ``W_GRID`` nearest ``w`` (the group plans with grid weights)."""
    grid = W_GRID.numpy()
    return float(grid[int(np.abs(grid - float(w)).argmin())])


def _p(log_odds):
    with np.errstate(over="ignore"):
        return 1.0 / (1.0 + np.exp(-np.asarray(log_odds, dtype=float)))


def play_match(name: str, rounds: int = 30, seed: int = 0, lesion: str | None = None, beta: float = 4.0,
               prior: float = 0.5, k: int = 1, norm_weight: float = 0.0, bargain: bool = True) -> Match:
    """Repeated play of game ``name`` between two model players.

    Each round: every player acts on its intention (joint-plan marginal, or level-k); each
    infers the other's intention move by move (the direct Bayes update of
    :func:`intention_model`, which the tests hold equal to ``enumerate`` on the program); the
    round ends when a goal is entered or after ``game.max_moves`` moves. Then reciprocity
    sets the next intentions, virtual bargaining re-infers ``w`` (unless ``bargain`` is
    False) and the norm counts grow (when ``norm_weight`` > 0).

    :param lesion: None, "only-cooperate" or "only-compete" (fixes both players' intention).
    :returns: :class:`Match`.
    """
    if lesion is not None and lesion not in LESIONS:
        raise ValueError(f"play_match: unknown lesion {lesion!r}; choose one of {', '.join(LESIONS)}")
    if rounds < 1:
        raise ValueError(f"play_match: rounds must be >= 1, got {rounds}")
    if not beta >= 0:
        raise ValueError(f"play_match: beta must be >= 0, got {beta}")
    if not 0.0 <= prior <= 1.0:
        raise ValueError(f"play_match: prior must be in [0, 1], got {prior}")
    game = make_game(name)
    tables = policy_tables(name, float(beta), int(k))
    rng = np.random.default_rng(seed)
    if lesion is not None:
        prior = 1.0 if lesion == "only-cooperate" else 0.0
    with np.errstate(divide="ignore"):
        log_odds = np.full(2, np.log(prior) - np.log1p(-prior))
    intentions = (rng.random(2) < prior).astype(int)
    log_post_w = np.zeros(len(W_GRID))
    norm_counts = np.zeros((game.n_states, N_JOINT)) if norm_weight else None
    match = Match(game=name, lesion=lesion)
    for _ in range(rounds):
        post_w = np.exp(log_post_w - log_post_w.max())
        w = _nearest_weight(np.dot(post_w / post_w.sum(), W_GRID.numpy())) if bargain else 0.5
        coop = tables.cooperate(w, norm_counts, norm_weight)
        rnd = play_round(game, rng, coop, tables.compete, intentions, log_odds)
        rnd.w = w
        match.rounds.append(rnd)
        log_odds = rnd.log_odds
        joint = rnd.moves[:, 0] * N_ACTIONS + rnd.moves[:, 1]
        if bargain:
            log_post_w = log_post_w + tables.log_joint_grid[:, rnd.states, joint].sum(-1)
        if norm_counts is not None:
            np.add.at(norm_counts, (rnd.states, joint), 1.0)
        intentions = (rnd.p_cooperative >= 0.5).astype(int)
    return match


def play_round(game: MarkovGame, rng, coop: np.ndarray, comp: np.ndarray, intentions, log_odds) -> Round:
    """One round: each player acts on ``coop[i]`` (2, S, 5) if ``intentions[i]`` else ``comp[i]``;
    ``log_odds`` (2,) are the players' prior log odds that the other cooperates."""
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
    trace = _p(log_odds[None, :] + ratio)
    return Round(states=states, moves=moves, scores=scores, entered=np.asarray(entered, dtype=bool),
                 p_cooperative=trace[-1], p_trace=trace, intentions=np.array(intentions), w=0.5,
                 log_odds=log_odds + ratio[-1])
