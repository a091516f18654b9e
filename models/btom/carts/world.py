"""The food-cart world of Baker, Jara-Ettinger, Saxe & Tenenbaum (2017), Experiment 2 ("what is
where"): states, moves, percepts, the agent's candidate priors and the watched paths, built
from ``exp2_stimuli.json``.

A hungry agent enters a 6x3 world (a corridor, three hallways ending in cart spots 13, 16,
18) holding one of 22 candidate prior beliefs over 24 worlds (which of carts A, B, C stands
at which spot; A and B open or closed). It likes A (reward 300) over B (100) over C (5),
pays 1 per action, discounts by 0.9999 and sees a cart from anywhere in that cart's
hallway column.

State conventions follow the data files: cells are indexed x + 6 (y - 1) (1-based, y = 1
the corridor), 19 is the limbo before entering, 20 "just ate", 21 finished; actions
1..6 = Le, Ri, Up, Do, Ca (eat), St (enter). Internally the 15 live states are numbered
0..14 (the 12 free cells in file order, then 19, 20, 21) and actions 0..5.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from ppl_ige.planning.reachable_beliefs import DeterministicPOMDP, reachable_belief_planner

from ..data.files import Exp2Data

__all__ = [
    "CARTS", "PERCEPT_LABELS", "ACTION_LABELS", "LIMBO_ID", "CASH_ID", "FINISHED_ID", "EAT", "ENTER",
    "CartWorld", "CartTask", "CartScenario", "CartScene", "make_scenario",
]

CARTS = ("A", "B", "C")
PERCEPT_LABELS = ("A open", "A closed", "B open", "B closed", "C", "nothing")
NOTHING = 5
LIMBO_ID, CASH_ID, FINISHED_ID = 19, 20, 21
EAT, ENTER = 4, 5
ACTION_LABELS = ("Le", "Ri", "Up", "Do", "Ca", "St")


@dataclass(frozen=True)
class CartWorld:
    """The body: states, moves and percepts of the food-cart world (world-independent of rewards).

    :param state_ids: (S,) the file's state id of each internal state (free cells, 19, 20, 21).
    :param next_state: (S, A, W) long, deterministic transitions (eating at an open cart -> 20).
    :param percept: (S, W) long, what the agent sees on arriving in s in world w
        (0 A open, 1 A closed, 2 B open, 3 B closed, 4 C, 5 nothing).
    :param cart_eaten: (S, A, W) long, the cart (0 A, 1 B, 2 C) eaten by taking a in s in w, else -1.
    :param terminal: (S,) bool, the absorbing state 21.
    :param arrangement: (W,) long, the rated arrangement (0..5 = w1..w6) of each world.
    :param all_open: (W,) bool, worlds where every cart is open (the training worlds).
    """

    state_ids: torch.Tensor
    next_state: torch.Tensor
    percept: torch.Tensor
    cart_eaten: torch.Tensor
    terminal: torch.Tensor
    arrangement: torch.Tensor
    all_open: torch.Tensor

    @property
    def default_planner(self):
        """:func:`~ppl_ige.planning.reachable_beliefs.reachable_belief_planner` (exact)."""
        return reachable_belief_planner

    def state_index(self, state_id: int) -> int:
        """Internal index of a file state id (a free cell 1..18, or 19, 20, 21).

        :raises ValueError: for a wall or a cell off the grid.
        """
        hit = (self.state_ids == int(state_id)).nonzero()
        if hit.numel() == 0:
            raise ValueError(f"state {state_id} is not a free cell of the food-cart world "
                             f"(free: {self.state_ids.tolist()})")
        return int(hit[0, 0])

    def pomdp(self, task: "CartTask") -> DeterministicPOMDP:
        """The POMDP of ``task``: reward = cart reward on eating it, minus the action cost in
        every state but the finished one.

        :returns: a :class:`~ppl_ige.planning.reachable_beliefs.DeterministicPOMDP` with
            reward (S, A, W).
        """
        rewards = torch.as_tensor(task.rewards, dtype=torch.float64)
        eaten = torch.where(self.cart_eaten >= 0, rewards[self.cart_eaten.clamp(min=0)],
                            torch.zeros((), dtype=torch.float64))
        cost = torch.where(self.terminal, 0.0, float(task.cost)).to(torch.float64)
        return DeterministicPOMDP(next_state=self.next_state, percept=self.percept,
                                  reward=eaten - cost[:, None, None], terminal=self.terminal,
                                  discount=float(task.discount))


@dataclass(frozen=True)
class CartTask:
    """The agent's desires and candidate priors.

    :param rewards: (3,) float64, the reward of eating at cart A, B, C.
    :param cost: the cost of every action.
    :param discount: γ.
    :param priors: (K, W) float64, the candidate priors the planner solves for (all groups of
        :class:`CartScene` at once).
    """

    rewards: torch.Tensor
    cost: float
    discount: float
    priors: torch.Tensor


@dataclass(frozen=True)
class CartScenario:
    """One watched path.

    :param id: the stimuli file's scenario id (0 for a path of one's own).
    :param label: the authors' label of the path.
    :param kind: the stimuli file's kind ("train", ..., or "custom").
    :param phase: "train" (scenarios 1-3: every cart open, training priors) or "test".
    :param states: the internal states the actions were taken in (starting in limbo).
    :param actions: 0-based actions, one per state.
    :param action_labels: the actions as :data:`ACTION_LABELS`.
    """

    id: int
    label: str
    kind: str
    phase: str
    states: tuple
    actions: tuple
    action_labels: tuple


@dataclass(frozen=True)
class CartScene:
    """Everything the observer needs: the world, the task, which rows of ``task.priors`` are
    which candidate set, and the scenarios.

    ``prior_groups`` maps "test" (the 22 BToM priors), "train" (the 10 training priors),
    "true-test" and "true-train" (TrueBelief: uniform over one arrangement's 4 worlds, or a
    point mass on its all-open world) to (first row, number of rows).

    :param world: the body.
    :param task: rewards, cost, discount and all candidate priors.
    :param prior_groups: group name -> (first row, number of rows) of ``task.priors``.
    :param scenarios: the 19 stimulus paths, in file order.
    :param arrangement_ids: the 6 rated arrangements' ids ("w1".."w6").
    :param arrangement_labels: what stands at the left, middle, right spot ("CAB", ...).
    """

    world: CartWorld
    task: CartTask
    prior_groups: dict
    scenarios: tuple
    arrangement_ids: tuple
    arrangement_labels: tuple

    @staticmethod
    def from_data(data: Exp2Data) -> "CartScene":
        """The scene of Experiment 2's stimuli (:func:`.data.files.load_exp2`).

        :raises ValueError: if a stimulus path does not follow the world's moves.
        """
        return _build_scene(data.stimuli)

    def cache_key(self):
        return (self.world, self.task, sorted(self.prior_groups.items()))

    def prior_rows(self, group: str) -> torch.Tensor:
        """(n,) the rows of ``task.priors`` that make up ``group``."""
        first, n = self.prior_groups[group]
        return torch.arange(first, first + n)

    def world_prior(self, phase: str) -> torch.Tensor:
        """The observer's prior over worlds: uniform over all 24 (test) or the 6 all-open (train)."""
        p = self.world.all_open.double() if phase == "train" else torch.ones(len(self.world.all_open),
                                                                             dtype=torch.float64)
        return p / p.sum()

    def scenario(self, scenario_id: int) -> CartScenario:
        """The stimulus path with this id.

        :raises ValueError: (one line) for an unknown id.
        """
        for s in self.scenarios:
            if s.id == scenario_id:
                return s
        known = [s.id for s in self.scenarios]
        raise ValueError(f"unknown Experiment 2 scenario id {scenario_id!r}; known ids are "
                         f"{min(known)}..{max(known)}")

    def select(self, scenario_ids=None) -> list:
        """The stimulus paths with these ids, in the order given.

        :param scenario_ids: ids (ints, or strings of ints), one id, or None for all 19.
        :raises ValueError: (one line) for an unknown id.
        """
        if scenario_ids is None:
            return list(self.scenarios)
        if isinstance(scenario_ids, (int, str)):
            scenario_ids = [scenario_ids]
        chosen = []
        for sid in scenario_ids:
            try:
                sid_int = int(sid)
            except (TypeError, ValueError):
                raise ValueError(f"unknown Experiment 2 scenario id {sid!r}; known ids are "
                                 f"{self.scenarios[0].id}..{self.scenarios[-1].id}") from None
            chosen.append(self.scenario(sid_int))
        return chosen


def _build_scene(d: dict) -> CartScene:
    """The scene of the parsed ``exp2_stimuli.json``."""
    free = [c["idx"] for c in d["grid"]["free_cells"]]
    state_ids = free + [LIMBO_ID, CASH_ID, FINISHED_ID]
    index = {sid: i for i, sid in enumerate(state_ids)}
    world = _cart_world(d, state_ids, index)
    task, prior_groups = _cart_task(d)
    rated = d["rated_arrangements"]
    scenarios = []
    for sc in d["scenarios"]:
        states = tuple(index[sid] for sid in sc["path_states"][:-1])
        scenarios.append(CartScenario(
            id=int(sc["id"]), label=sc["model_label"], kind=sc["kind"],
            phase="train" if sc["kind"] == "train" else "test", states=states,
            actions=tuple(a - 1 for a in sc["actions"]), action_labels=tuple(sc["action_labels"])))
    _check_paths(world, scenarios)
    return CartScene(world=world, task=task, prior_groups=prior_groups, scenarios=tuple(scenarios),
                     arrangement_ids=tuple(r["id"] for r in rated),
                     arrangement_labels=tuple(r["arrangement"] for r in rated))


def _next_state(d: dict, sid: int, a: int, world: dict, s: int, index: dict, xy: dict) -> tuple[int, int]:
    """(the state index after action ``a`` in state ``sid`` of ``world``, the cart eaten or -1)."""
    if sid == LIMBO_ID:
        return (index[d["entry"]["first_cell"]["idx"]] if a == ENTER else s), -1
    if sid == CASH_ID or sid == FINISHED_ID:
        return index[FINISHED_ID], -1
    if a == EAT:
        spot = {c["idx"]: str(c["idx"]) for c in d["cart_spots"]}.get(sid)
        if spot is not None:
            cart = world["cart_at_spot"][spot]
            if world["open"][cart]:
                return index[CASH_ID], CARTS.index(cart)
        return s, -1
    if a != ENTER:
        dx, dy = d["actions"][a]["dxdy"]
        x, y = xy[sid][0] + dx, xy[sid][1] + dy
        target = x + d["grid"]["width"] * (y - 1)
        on_grid = 1 <= x <= d["grid"]["width"] and 1 <= y <= d["grid"]["height"]
        if on_grid and target in index and target in xy:
            return index[target], -1
    return s, -1


def _cart_world(d: dict, state_ids: list, index: dict) -> CartWorld:
    """The moves, percepts and arrangements of the parsed stimuli as :class:`CartWorld` tables."""
    xy = {c["idx"]: (c["x"], c["y"]) for c in d["grid"]["free_cells"]}
    S, A, worlds = len(state_ids), len(d["actions"]), d["worlds"]
    W = len(worlds)
    visible = {c["idx"]: c["visible_spot"] for c in d["visibility"]["per_cell"]}
    next_state = torch.empty(S, A, W, dtype=torch.long)
    cart_eaten = torch.full((S, A, W), -1, dtype=torch.long)
    percept = torch.full((S, W), NOTHING, dtype=torch.long)
    for s, sid in enumerate(state_ids):
        for a in range(A):
            for w, world in enumerate(worlds):
                next_state[s, a, w], cart_eaten[s, a, w] = _next_state(d, sid, a, world, s, index, xy)
        if sid in visible and visible[sid] is not None:
            for w, world in enumerate(worlds):
                cart = world["cart_at_spot"][str(visible[sid])]
                closed = cart != "C" and not world["open"][cart]
                percept[s, w] = {"A": 0, "B": 2, "C": 4}[cart] + int(closed)
    arrangement = torch.empty(W, dtype=torch.long)
    for j, r in enumerate(d["rated_arrangements"]):
        arrangement[torch.tensor(r["worlds"]) - 1] = j
    all_open = torch.tensor([all(wd["open"].values()) for wd in worlds])
    terminal = torch.tensor([sid == FINISHED_ID for sid in state_ids])
    return CartWorld(state_ids=torch.tensor(state_ids), next_state=next_state, percept=percept,
                     cart_eaten=cart_eaten, terminal=terminal, arrangement=arrangement, all_open=all_open)


def _cart_task(d: dict) -> tuple[CartTask, dict]:
    """The rewards, cost, discount and the agent's candidate priors (one table, its groups'
    (start, count) rows in ``prior_groups``)."""
    rated = d["rated_arrangements"]
    tb_by_arrangement = {r["arrangement"]: r for r in d["true_belief_model_priors"]["priors"]}
    groups = {
        "test": [p["dist"] for p in d["agent_priors"]["priors"]],
        "train": [p["dist"] for p in d["agent_priors_train"]["priors"]],
        "true-test": [tb_by_arrangement[r["arrangement"]]["dist_test"] for r in rated],
        "true-train": [tb_by_arrangement[r["arrangement"]]["dist_train"] for r in rated],
    }
    rows, prior_groups = [], {}
    for name, dists in groups.items():
        prior_groups[name] = (len(rows), len(dists))
        rows.extend(dists)
    priors = torch.tensor(rows, dtype=torch.float64)
    priors = priors / priors.sum(-1, keepdim=True)
    task = CartTask(rewards=torch.tensor([d["rewards"][c] for c in CARTS], dtype=torch.float64),
                    cost=float(d["action_cost"]["BToM"]), discount=float(d["discount"]), priors=priors)
    return task, prior_groups


def _check_paths(world: CartWorld, scenarios) -> None:
    """Raise ``ValueError`` unless every scenario's actions lead along its states."""
    for sc in scenarios:
        for t in range(len(sc.states) - 1):
            if int(world.next_state[sc.states[t], sc.actions[t], 0]) != sc.states[t + 1]:
                raise ValueError(f"scenario {sc.id}: action {sc.action_labels[t]} in state "
                                 f"{int(world.state_ids[sc.states[t]])} does not lead where the path goes")


def make_scenario(scene: CartScene, cells, phase: str = "test", scenario_id: int = 0,
                  label: str = "custom path") -> CartScenario:
    """A watched path of your own. The observer scores the entering action and every move.

    :param cells: the file's cell ids the agent walks through after entering (the first must be
        the entry cell 4; each next cell adjacent and free).
    :param phase: "test" (the 22 BToM priors, all 24 worlds) or "train".
    :raises ValueError: (one line) for a path that does not start at the entry or makes a
        move that is not one step.
    """
    if phase not in ("test", "train"):
        raise ValueError(f"phase must be 'test' or 'train', got {phase!r}")
    cells = [int(c) for c in cells]
    world = scene.world
    limbo = world.state_index(LIMBO_ID)
    if not cells or int(world.next_state[limbo, ENTER, 0]) != world.state_index(cells[0]):
        entry = int(world.state_ids[world.next_state[limbo, ENTER, 0]])
        raise ValueError(f"a path must start at the entry cell {entry}")
    states, actions = [limbo], [ENTER]
    for a_cell, b_cell in zip(cells[:-1], cells[1:]):
        s, s_next = world.state_index(a_cell), world.state_index(b_cell)
        moves = [a for a in range(4) if int(world.next_state[s, a, 0]) == s_next and s_next != s]
        if not moves:
            raise ValueError(f"cell {b_cell} is not one step from cell {a_cell} (walls and edges block)")
        states.append(s)
        actions.append(moves[0])
    return CartScenario(id=scenario_id, label=label, kind="custom", phase=phase, states=tuple(states),
                        actions=tuple(actions), action_labels=tuple(ACTION_LABELS[a] for a in actions))
