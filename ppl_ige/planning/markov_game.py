"""Two-player grid games as a finite Markov game, one joint transition tensor.

The rules follow Kleiman-Weiner, Ho, Austerweil, Littman & Tenenbaum (2016), after
De Cote & Littman (2008). Two players move at once, each choosing N, S, E, W or stay:

* an attempted move costs 1 (also when it fails), staying is free;
* entering a goal of one's own colour pays +10 and ends the round; the round ends as soon
  as either player enters a goal, so both score only by entering on the same turn;
* one player per square: when both try to enter one square a random one (1/2 each) gets
  in, the other stays where it was (both pay);
* a move into the square of a player who stays (or whose own move fails) fails;
* players cannot swap squares (both moves fail);
* a move off the map or into a hole fails;
* rewards are discounted by ``gamma = 0.9`` per joint move, and a round in which no goal
  is entered ends after ``max_moves = 15`` joint moves (the simulator's rule; planners
  solve the stationary discounted game).

Joint states are ordered pairs of distinct cells ``(c0, c1)`` plus one absorbing
``terminal`` state (a goal was entered). Joint actions are ``a = a0 * 5 + a1``. The game
is the tensors ``transition`` (S, 25, S) and ``reward`` (S, 25, 2) (expected reward of
each player), built at once over all states and joint actions with numpy.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import torch

from ..deprecation import renamed

__all__ = ["ACTIONS", "MOVES", "STAY", "GridMap", "MarkovGame", "PlayerTask", "PlayerPolicy",
           "mdp_value_iteration", "soft_policy", "parse_grid", "reject_options"]

ACTIONS = ("N", "S", "E", "W", "stay")
"""Each player's actions, in index order."""
MOVES = np.array([[-1, 0], [1, 0], [0, 1], [0, -1], [0, 0]])
"""(row, column) displacement of each action."""
STAY = 4
N_ACTIONS = len(ACTIONS)
N_JOINT = N_ACTIONS * N_ACTIONS


@dataclass(frozen=True)
class GridMap:
    """A parsed map: open cells, each player's goal cells and start cell.

    :param cells: (row, col) of every open cell, in index order.
    :param goals: per player (0 = blue, 1 = yellow), the tuple of its goal cell indices.
    :param starts: the start cell index of each player.
    """

    cells: tuple
    goals: tuple
    starts: tuple


def parse_grid(text: str) -> GridMap:
    """Parse an ASCII map: one character every two columns, rows from the top.

    ``b`` / ``y`` are the blue / yellow players' starts, ``B`` / ``Y`` a blue / yellow goal,
    ``.`` an open cell, a blank no cell. A player may start on a goal: build the
    :class:`GridMap` with its ``starts`` instead (game C of Kleiman-Weiner et al. 2016, Fig. 3).

    :param text: the map, one line per row (blank lines ignored, common indent removed).
    :returns: the :class:`GridMap`.
    :raises ValueError: on an empty map, a character at an odd column or an unknown character.
    """
    lines = [ln for ln in text.splitlines() if ln.strip()]
    if not lines:
        raise ValueError("parse_grid: empty map")
    indent = min(len(ln) - len(ln.lstrip()) for ln in lines)
    indent -= indent % 2
    cells, goals, starts = [], ([], []), [None, None]
    for r, line in enumerate(lines):
        line = line[indent:]
        for i, ch in enumerate(line):
            if ch == " ":
                continue
            if i % 2:
                raise ValueError(f"parse_grid: character {ch!r} at an odd column in row {r}")
            if ch not in ".bByY":
                raise ValueError(f"parse_grid: unknown map character {ch!r}")
            index = len(cells)
            cells.append((r, i // 2))
            if ch in "BY":
                goals["BY".index(ch)].append(index)
            if ch in "by":
                starts["by".index(ch)] = index
    return GridMap(cells=tuple(cells), goals=(tuple(goals[0]), tuple(goals[1])), starts=tuple(starts))


@dataclass(eq=False)
class MarkovGame:
    """The grid game's joint transition and reward tensors.

    :param grid: the map.
    :param gamma: discount per joint move.
    :param max_moves: joint moves after which a round without a goal ends (simulation).
    :param move_cost: cost of an attempted move.
    :param goal_reward: reward for entering one's own goal.
    :param name: a label.

    The attributes built in ``__post_init__``: ``num_cells``; ``num_states`` S =
    num_cells * (num_cells - 1) + 1 (``n_cells``, ``n_states``: the old names, deprecated);
    ``terminal`` (the last state index); ``state_cells`` (S-1, 2) the cells of each non-terminal
    state; ``neighbour`` (num_cells, 5) the cell each action leads to (itself when blocked);
    ``is_goal`` (2, num_cells); ``transition``
    (S, 25, S) float64 ``P(s' | s, a0 * 5 + a1)``; ``reward`` (S, 25, 2) float64 the expected
    reward of each player.
    """

    grid: GridMap
    gamma: float = 0.9
    max_moves: int = 15
    move_cost: float = 1.0
    goal_reward: float = 10.0
    name: str = "game"
    transition: torch.Tensor = field(init=False, repr=False)
    reward: torch.Tensor = field(init=False, repr=False)
    n_states = renamed("num_states")
    n_cells = renamed("num_cells")

    def __post_init__(self):
        if not 0.0 <= self.gamma < 1.0:
            raise ValueError(f"MarkovGame: gamma must be in [0, 1), got {self.gamma}")
        if self.max_moves < 1:
            raise ValueError(f"MarkovGame: max_moves must be >= 1, got {self.max_moves}")
        if None in self.grid.starts or self.grid.starts[0] == self.grid.starts[1]:
            raise ValueError(f"MarkovGame: need two distinct start cells, got {self.grid.starts}")
        if not (self.grid.goals[0] and self.grid.goals[1]):
            raise ValueError("MarkovGame: each player needs at least one goal")
        n = self.num_cells = len(self.grid.cells)
        index = {cell: i for i, cell in enumerate(self.grid.cells)}
        self.neighbour = np.array([[index.get((r + dr, c + dc), i) for dr, dc in MOVES]
                                   for i, (r, c) in enumerate(self.grid.cells)])
        c0, c1 = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
        keep = c0 != c1
        self.state_cells = np.stack([c0[keep], c1[keep]], -1)
        self.num_states = len(self.state_cells) + 1
        self.terminal = self.num_states - 1
        self._state_of = np.full((n, n), -1)
        self._state_of[self.state_cells[:, 0], self.state_cells[:, 1]] = np.arange(self.num_states - 1)
        self.is_goal = np.zeros((2, n), dtype=bool)
        for p in (0, 1):
            self.is_goal[p, list(self.grid.goals[p])] = True
        self.transition, self.reward = self._build()

    def cache_key(self):
        """What makes two games the same for ``ige.handlers.cache``: the map and the rules.

        :returns: a tuple of the map's cells, goals and starts and the rule parameters.
        """
        return ("MarkovGame", self.grid.cells, self.grid.goals, self.grid.starts, self.gamma, self.max_moves,
                self.move_cost, self.goal_reward)

    @property
    def start_state(self) -> int:
        """The joint state of the two players on their start cells."""
        return self.state_index(*self.grid.starts)

    def state_index(self, cell0: int, cell1: int) -> int:
        """The joint state of blue on ``cell0`` and yellow on ``cell1``.

        :param cell0: blue's cell index.
        :param cell1: yellow's cell index.
        :returns: the state index, in [0, S - 1).
        :raises ValueError: when the two cells are the same.
        """
        s = int(self._state_of[cell0, cell1])
        if s < 0:
            raise ValueError(f"MarkovGame: players cannot share cell {cell0}")
        return s

    def outcomes(self, cell0, cell1, a0, a1):
        """Resolve simultaneous moves by the rules above, vectorized over broadcast arrays.

        :param cell0: blue's cells, any shape (...).
        :param cell1: yellow's cells, broadcastable with ``cell0``.
        :param a0: blue's actions (indices into ``ACTIONS``), broadcastable.
        :param a1: yellow's actions, broadcastable.
        :returns: ``(ends, prob)``: ``ends`` (..., 2 outcomes, 2 players) the final cells and
            ``prob`` (..., 2) their probabilities (outcome 1 is a contest's other winner; it
            has probability 0 when there is no contest).
        """
        p = np.broadcast_arrays(np.asarray(cell0), np.asarray(cell1))
        a = np.broadcast_arrays(np.asarray(a0), np.asarray(a1))
        p0, p1, a0, a1 = np.broadcast_arrays(p[0], p[1], a[0], a[1])
        t0, t1 = self.neighbour[p0, a0], self.neighbour[p1, a1]
        try0, try1 = t0 != p0, t1 != p1
        contest = try0 & try1 & (t0 == t1)
        swap = (t0 == p1) & (t1 == p0)
        f0 = np.where(swap, p0, t0)
        f1 = np.where(swap, p1, t1)
        f0 = np.where(~swap & (t0 == p1) & ~try1, p0, f0)
        f1 = np.where(~swap & (t1 == p0) & ~try0, p1, f1)
        first = np.stack([np.where(contest, t0, f0), np.where(contest, p1, f1)], -1)
        second = np.stack([np.where(contest, p0, f0), np.where(contest, t1, f1)], -1)
        ends = np.stack([first, second], -2)
        prob = np.stack([np.where(contest, 0.5, 1.0), np.where(contest, 0.5, 0.0)], -1)
        return ends, prob

    def _build(self):
        """The rules as tensors, at once over all states and joint actions.

        :returns: ``(transition (S, 25, S), reward (S, 25, 2))``, float64.
        """
        S, n_live = self.num_states, self.num_states - 1
        a0, a1 = np.divmod(np.arange(N_JOINT), N_ACTIONS)
        p0 = self.state_cells[:, 0, None]
        p1 = self.state_cells[:, 1, None]
        ends, prob = self.outcomes(p0, p1, a0[None], a1[None])          # (S-1, 25, 2, 2), (S-1, 25, 2)
        start = np.stack(np.broadcast_arrays(p0, p1), -1)[:, :, None]   # (S-1, 1, 1, 2)
        entered = (ends != start) & self.is_goal[np.arange(2), ends]      # (S-1, 25, 2, 2)
        cost = self.move_cost * np.stack([a0 != STAY, a1 != STAY], -1)   # (25, 2)
        reward_each = self.goal_reward * entered - cost[None, :, None, :]
        reward = (prob[..., None] * reward_each).sum(-2)
        done = entered.any(-1)
        nxt = np.where(done, self.terminal, self._state_of[ends[..., 0], ends[..., 1]])
        P = np.zeros((S, N_JOINT, S))
        rows = np.broadcast_to(np.arange(n_live)[:, None, None], nxt.shape)
        cols = np.broadcast_to(np.arange(N_JOINT)[None, :, None], nxt.shape)
        np.add.at(P, (rows, cols, nxt), prob)
        P[self.terminal, :, self.terminal] = 1.0
        R = np.zeros((S, N_JOINT, 2))
        R[:n_live] = reward
        return torch.from_numpy(P), torch.from_numpy(R)

    def solo_transition(self, player: int):
        """The game of ``player`` alone on the map (level 0's model of the world).

        :param player: 0 (blue) or 1 (yellow).
        :returns: ``(P, R)``: (num_cells + 1, 5, num_cells + 1) transitions over its own cell (the
            last index absorbing: its goal was entered) and (num_cells + 1, 5) rewards.
        """
        n = self.num_cells
        P = np.zeros((n + 1, N_ACTIONS, n + 1))
        R = np.zeros((n + 1, N_ACTIONS))
        for a in range(N_ACTIONS):
            t = self.neighbour[:, a]
            entered = (t != np.arange(n)) & self.is_goal[player, t]
            P[np.arange(n), a, np.where(entered, n, t)] = 1.0
            R[:n, a] = self.goal_reward * entered - self.move_cost * (a != STAY)
        P[n, :, n] = 1.0
        return torch.from_numpy(P), torch.from_numpy(R)

    def sample_step(self, state: int, a0: int, a1: int, rng: np.random.Generator):
        """One joint move from ``state``, a contest's winner drawn from ``rng``.

        :param state: the joint state before the move (not ``terminal``).
        :param a0: blue's action.
        :param a1: yellow's action.
        :param rng: the random generator.
        :returns: ``(next_state, rewards, entered)``: the next joint state, (2,) each player's
            reward and (2,) bool whether each entered its goal.
        """
        cells = self.state_cells[state]
        ends, prob = self.outcomes(cells[0], cells[1], a0, a1)
        k = 0 if prob[1] == 0 or rng.random() < prob[0] else 1
        end = ends[k]
        entered = (end != cells) & self.is_goal[np.arange(2), end]
        rewards = self.goal_reward * entered - self.move_cost * np.array([a0 != STAY, a1 != STAY])
        nxt = self.terminal if entered.any() else self.state_index(end[0], end[1])
        return nxt, rewards, entered

    def joint_index(self, a0, a1):
        """The joint action ``a0 * 5 + a1`` of blue's ``a0`` and yellow's ``a1`` (arrays broadcast)."""
        return a0 * N_ACTIONS + a1


def mdp_value_iteration(transitions: torch.Tensor, rewards: torch.Tensor, *, discount: float,
                        tol: float = 1e-9, max_iterations: int = 5000) -> torch.Tensor:
    """Optimal action values of a finite discounted MDP by value iteration (Bellman 1957).

    ``Q(s, a) = R(s, a) + discount * sum_s' P(s, a, s') max_a' Q(s', a')``, iterated from
    ``Q = 0`` until the largest change is below ``tol`` (or for ``max_iterations`` sweeps).
    Leading dimensions are independent MDPs (e.g. a grid of weights); one ``transitions``
    of shape (S, A, S') is shared by every leading index of ``rewards``.

    :param transitions: (..., S, A, S') ``P(s' | s, a)``.
    :param rewards: (..., S, A) expected reward of action ``a`` in state ``s``.
    :param discount: gamma in [0, 1).
    :param tol: stop when ``max |Q_new - Q| < tol``.
    :param max_iterations: the most sweeps.
    :returns: Q, shape (..., S, A) (broadcast leading dimensions; the action axis last).
    """
    S, A = rewards.shape[-2:]
    batch = torch.broadcast_shapes(transitions.shape[:-3], rewards.shape[:-2])
    shared = transitions.dim() == 3                                           # one P for every R
    flat_P = transitions.reshape(transitions.shape[:-3] + (S * A, S)).transpose(-1, -2)   # (..., S', S*A)
    Q = torch.zeros(batch + (S, A), dtype=rewards.dtype)
    for _ in range(max_iterations):
        V = Q.amax(-1)
        EV = V.reshape(-1, S) @ flat_P if shared else (V.unsqueeze(-2) @ flat_P)
        Q_new = rewards + discount * EV.reshape(batch + (S, A))
        if (Q_new - Q).abs().max() < tol:
            return Q_new
        Q = Q_new
    return Q


def soft_policy(Q: torch.Tensor, beta: float) -> torch.Tensor:
    """Boltzmann policy ``pi(a | s) = exp(beta Q(s, a)) / sum_a' exp(beta Q(s, a'))``.

    :param Q: (..., A) action values (the action axis last).
    :param beta: the inverse temperature (0: uniform).
    :returns: (..., A) probabilities.
    """
    return torch.softmax(beta * Q, -1)


@dataclass(frozen=True)
class PlayerTask:
    """The task handed to a game planner: act as ``player`` (a :class:`ppl_ige.protocols.Task`).

    :param player: 0 (blue) or 1 (yellow).
    """

    player: int

    def __post_init__(self):
        if self.player not in (0, 1):
            raise ValueError(f"PlayerTask: player must be 0 (blue) or 1 (yellow), got {self.player!r}")

    @property
    def batch_shape(self) -> tuple:
        """One player per task: ``()``."""
        return ()

    def cache_key(self):
        """What makes two tasks the same: the player."""
        return ("PlayerTask", int(self.player))


@dataclass(eq=False)
class PlayerPolicy:
    """What a game planner returns: one player's action distribution in every joint state.

    :param probs: (..., S, 5) P(action | joint state) of ``player`` (leading dims: a batch,
        e.g. an enumerated intention).
    :param player: whose policy it is.
    :param q: the action values the policy was made from ((S, 5) or (S, 25) joint), if any.
    :param joint: (S, 25) the joint policy it is a marginal of (joint planning only).
    """

    probs: torch.Tensor
    player: int
    q: torch.Tensor | None = None
    joint: torch.Tensor | None = None

    def at(self, state) -> torch.Tensor:
        """The action distribution in joint state ``state``.

        :param state: a joint state index.
        :returns: (..., 5) over ``ACTIONS`` (the batch of ``probs``).
        """
        return self.probs[..., state, :]


def reject_options(planner, options: dict) -> None:
    """Raise ``TypeError`` when a game planner is handed options it does not take.

    The game planners follow the planner protocol ``planner(body, task, **options)``
    (:class:`ppl_ige.protocols.Planner`); the joint and level-k planners take no options, so
    a misspelt option fails loudly instead of being ignored.

    :param planner: the planner called.
    :param options: the keyword options it was called with.
    :raises TypeError: when ``options`` is not empty.
    """
    if options:
        raise TypeError(f"{type(planner).__name__} takes no options, got {', '.join(sorted(options))}")
