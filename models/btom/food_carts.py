"""BToM Experiment 2, "what is where" (food carts): inferring what an agent believes is where.

Baker, Jara-Ettinger, Saxe & Tenenbaum (2017), Nature Human Behaviour 1:0064, Experiment 2.
A hungry agent enters a 6x3 world (a corridor, three hallways ending in cart spots 13, 16,
18) holding one of 22 candidate prior beliefs over 24 worlds (which of carts A, B, C stands
at which spot; A and B open or closed). It likes A (reward 300) over B (100) over C (5),
pays 1 per action, discounts by 0.9999, sees a cart from anywhere in that cart's hallway
column, and plans in belief space. An observer, uniform over the agent's priors and the
worlds, watches its moves and infers the arrangement of the carts (6 rated arrangements):

    P(k, w | a_{0:T}) ∝ P(k) P(w) Π_t softmax(β Q(b_t(k, w), s_t))[a_t],

where b_t(k, w) is prior k conditioned on the carts the agent has seen along the path in
world w (deterministic: the observer knows what the agent saw once it fixes w), and Q is the
exact belief-space value (:mod:`ppl_ige.planning.reachable_beliefs`; the authors used a
point-based solver and the same one-step lookahead).

The observer is a Pyro program (:func:`observer`) over two latents, ``agent_prior`` and
``world``, observing one action per step with ``ige.act``; the agent's belief chain goes
through ``ige.update_belief`` and its Q table through ``ige.plan``, so the lesions are
handlers on the same program: TrueBelief replaces ``update_belief`` (:func:`true_belief`),
NoCost replaces ``plan`` (:func:`no_cost`). :func:`exp2_posteriors` runs all scenarios and
is what ``ppl-ige food-trucks --experiment 2`` calls.

State conventions follow the data files: cells are indexed x + 6 (y - 1) (1-based, y = 1
the corridor), 19 is the limbo before entering, 20 "just ate", 21 finished; actions
1..6 = Le, Ri, Up, Do, Ca (eat), St (enter). Internally the 15 live states are numbered
0..14 (the 12 free cells in file order, then 19, 20, 21) and actions 0..5.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from contextlib import ExitStack
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import pyro
import pyro.distributions as dist
import torch

import ppl_ige as ige
from ppl_ige.planning.reachable_beliefs import BeliefSpacePlan, DeterministicPOMDP, reachable_belief_planner

__all__ = [
    "CartWorld", "CartTask", "CartScene", "CartScenario", "CartAgent", "load_scene", "observer",
    "true_belief", "no_cost", "model_handlers", "infer", "make_scenario", "exp2_posteriors", "exp2_online",
    "exp2_reference", "arrangement_probs", "MODELS",
]

MODELS = ("btom", "true-belief", "no-cost")
CARTS = ("A", "B", "C")
PERCEPT_LABELS = ("A open", "A closed", "B open", "B closed", "C", "nothing")
NOTHING = 5
LIMBO_ID, CASH_ID, FINISHED_ID = 19, 20, 21
EAT, ENTER = 4, 5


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
        return reachable_belief_planner

    def state_index(self, state_id: int) -> int:
        """Internal index of a file state id (a free cell 1..18, or 19, 20, 21)."""
        hit = (self.state_ids == int(state_id)).nonzero()
        if hit.numel() == 0:
            raise ValueError(f"state {state_id} is not a free cell of the food-cart world "
                             f"(free: {self.state_ids.tolist()})")
        return int(hit[0, 0])

    def pomdp(self, task: "CartTask") -> DeterministicPOMDP:
        """The POMDP of ``task``: reward = cart reward on eating it, minus the action cost in
        every state but the finished one."""
        rewards = torch.as_tensor(task.rewards, dtype=torch.float64)
        eaten = torch.where(self.cart_eaten >= 0, rewards[self.cart_eaten.clamp(min=0)],
                            torch.zeros((), dtype=torch.float64))
        cost = torch.where(self.terminal, 0.0, float(task.cost)).to(torch.float64)
        return DeterministicPOMDP(next_state=self.next_state, percept=self.percept,
                                  reward=eaten - cost[:, None, None], terminal=self.terminal,
                                  discount=float(task.discount))


@dataclass(frozen=True)
class CartTask:
    """The agent's desires and candidate priors: cart rewards (A, B, C), action cost, discount,
    and the (K, W) priors the planner solves for (all groups of :class:`CartScene` at once)."""

    rewards: torch.Tensor
    cost: float
    discount: float
    priors: torch.Tensor


@dataclass(frozen=True)
class CartScenario:
    """One watched path: ``states`` are the internal states the actions were taken in
    (starting in limbo), ``actions`` 0-based; ``phase`` is "train" (scenarios 1-3: every cart
    open, training priors) or "test"."""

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
    """

    world: CartWorld
    task: CartTask
    prior_groups: dict
    scenarios: tuple
    arrangement_ids: tuple
    arrangement_labels: tuple

    def cache_key(self):
        return (self.world, self.task, sorted(self.prior_groups.items()))

    def prior_rows(self, group: str) -> torch.Tensor:
        first, n = self.prior_groups[group]
        return torch.arange(first, first + n)

    def world_prior(self, phase: str) -> torch.Tensor:
        """The observer's prior over worlds: uniform over all 24 (test) or the 6 all-open (train)."""
        p = self.world.all_open.double() if phase == "train" else torch.ones(len(self.world.all_open),
                                                                             dtype=torch.float64)
        return p / p.sum()

    def scenario(self, scenario_id: int) -> CartScenario:
        for s in self.scenarios:
            if s.id == scenario_id:
                return s
        known = [s.id for s in self.scenarios]
        raise ValueError(f"unknown Experiment 2 scenario id {scenario_id!r}; known ids are "
                         f"{min(known)}..{max(known)}")


class CartAgent:
    """The agent as the observer models it: a plan (Q over reachable belief x state), a
    softmax temperature β, and its belief transitions. Beliefs are indices into
    ``plan.beliefs`` (integer tensors that broadcast over enumeration dimensions)."""

    def __init__(self, scene: CartScene, plan: BeliefSpacePlan, beta: float):
        self.scene, self.plan, self.beta = scene, plan, float(beta)

    def policy(self, belief: torch.Tensor, state: int, world=None) -> dist.Categorical:
        """Boltzmann policy softmax(β Q(b, s, ·)) over the 6 actions, batch shape = belief.shape."""
        return dist.Categorical(logits=self.beta * self.plan.q[belief, state])

    def percept_distribution(self, state: int, world: torch.Tensor) -> dist.Delta:
        """What the agent sees in ``state`` (a point mass on one of :data:`PERCEPT_LABELS`)."""
        return dist.Delta(self.scene.world.percept[state][world])

    def belief_transition(self, belief: torch.Tensor, state: int, world: torch.Tensor) -> dist.Delta:
        """The belief after arriving in ``state`` in ``world``: a point mass (percepts are
        deterministic), batch shape = broadcast(belief, world)."""
        percept = ige.perceive(self, state, world).sample()
        return dist.Delta(self.plan.beliefs.successor[belief, state, percept])

    def true_belief_of(self, belief: torch.Tensor, world: torch.Tensor) -> torch.Tensor:
        """The TrueBelief counterpart of ``belief``: the same percepts, but starting from the
        TrueBelief prior of ``world``'s arrangement (test or training variant, as ``belief``)."""
        table = getattr(self.plan, "_true_belief_table", None)
        if table is None:
            table = _true_belief_table(self.scene, self.plan)
            self.plan._true_belief_table = table          # memoized on the (cached) plan
        return table[belief, world]


def _true_belief_table(scene: CartScene, plan: BeliefSpacePlan) -> torch.Tensor:
    """(B, W) long: belief index of (TrueBelief prior of w's arrangement, same world set)."""
    beliefs = plan.beliefs
    B, W = beliefs.masks.shape
    is_train = torch.zeros(len(beliefs.initial), dtype=torch.bool)
    for group in ("train", "true-train"):
        is_train[scene.prior_rows(group)] = True
    train = is_train[beliefs.prior_index]                                      # (B,)
    arrangement = scene.world.arrangement                                      # (W,)
    true_prior = torch.where(train[:, None], scene.prior_rows("true-train")[arrangement][None, :],
                             scene.prior_rows("true-test")[arrangement][None, :])   # (B, W)
    found = beliefs.find(true_prior, beliefs.codes[:, None].expand(B, W))
    return torch.where(found >= 0, found, beliefs.initial[true_prior])


def _true_belief_transition(agent: CartAgent, belief, state, world, **options) -> dist.Delta:
    """TrueBelief's ``update_belief``: the agent starts from the true arrangement's prior."""
    return agent.belief_transition(agent.true_belief_of(belief, world), state, world)


def _no_cost_planner(body: CartWorld, task: CartTask, planner=None, **options) -> BeliefSpacePlan:
    """NoCost's ``plan``: the same planner with the action cost set to 0."""
    return reachable_belief_planner(body, dataclasses.replace(task, cost=0.0), **options)


def true_belief():
    """Handler: the TrueBelief lesion (the agent knows which cart is where)."""
    return ige.handlers.replace("update_belief", _true_belief_transition)


def no_cost():
    """Handler: the NoCost lesion (actions are free; discount unchanged, as the authors')."""
    return ige.handlers.replace("plan", _no_cost_planner)


def model_handlers(model: str) -> list:
    """The handlers that turn the BToM observer into ``model`` ("btom", "true-belief", "no-cost")."""
    if model not in MODELS:
        raise ValueError(f"unknown model {model!r}; expected one of {', '.join(MODELS)}")
    return {"btom": [], "true-belief": [true_belief()], "no-cost": [no_cost()]}[model]


def observer(scene: CartScene, scenario: CartScenario, beta: float):
    """The observer's generative program for one watched path.

    Latents: ``agent_prior`` (uniform over the scenario's candidate priors) and ``world``
    (uniform over the worlds of its phase); one observed site ``action_t`` per step.
    Returns the agent's belief indices along the path.
    """
    plan = ige.plan(scene.world, scene.task)
    agent = CartAgent(scene, plan, beta)
    rows = scene.prior_rows(scenario.phase)
    k = pyro.sample("agent_prior", dist.Categorical(torch.full((len(rows),), 1.0 / len(rows))))
    w = pyro.sample("world", dist.Categorical(logits=scene.world_prior(scenario.phase).log()))
    belief = plan.beliefs.initial[rows[k]]
    held = []
    for t, (state, action) in enumerate(zip(scenario.states, scenario.actions)):
        belief = ige.update_belief(agent, belief, state, w).sample()
        held.append(belief)
        pyro.sample(f"action_{t}", ige.act(agent, belief, state, w), obs=torch.tensor(action))
    return held


def arrangement_probs(scene: CartScene, world_probs: torch.Tensor) -> torch.Tensor:
    """Sum a posterior over the 24 worlds, (..., W), into the 6 rated arrangements, (..., 6)."""
    onehot = torch.nn.functional.one_hot(scene.world.arrangement, 6).to(world_probs.dtype)
    return world_probs @ onehot


# --------------------------------------------------------------------------- loading the data


def _data_dir(data_dir) -> Path:
    from ppl_ige.models.btom.data import find_data_dir

    return Path(find_data_dir(data_dir))


@lru_cache(maxsize=4)
def _read_json(path: str) -> dict:
    with open(path) as f:
        return json.load(f)


def _data_file(data_dir, name: str) -> Path:
    from ppl_ige.models.btom.data import DataNotFound

    path = _data_dir(data_dir) / name
    if not path.is_file():
        raise DataNotFound(f"{path} is missing (Experiment 2 needs exp2_stimuli.json and "
                           "exp2_reference_predictions.json)")
    return path


@lru_cache(maxsize=4)
def _scene_from(path: str) -> CartScene:
    return _build_scene(_read_json(path))


def load_scene(data_dir=None) -> CartScene:
    """The food-cart scene from ``exp2_stimuli.json`` (located by ``btom_data.find_data_dir``)."""
    return _scene_from(str(_data_file(data_dir, "exp2_stimuli.json")))


def _build_scene(d: dict) -> CartScene:
    free = [c["idx"] for c in d["grid"]["free_cells"]]
    xy = {c["idx"]: (c["x"], c["y"]) for c in d["grid"]["free_cells"]}
    state_ids = free + [LIMBO_ID, CASH_ID, FINISHED_ID]
    index = {sid: i for i, sid in enumerate(state_ids)}
    S, A = len(state_ids), len(d["actions"])
    worlds = d["worlds"]
    W = len(worlds)
    visible = {c["idx"]: c["visible_spot"] for c in d["visibility"]["per_cell"]}
    spot_of_cell = {c["idx"]: str(c["idx"]) for c in d["cart_spots"]}
    entry = index[d["entry"]["first_cell"]["idx"]]

    next_state = torch.empty(S, A, W, dtype=torch.long)
    cart_eaten = torch.full((S, A, W), -1, dtype=torch.long)
    percept = torch.full((S, W), NOTHING, dtype=torch.long)
    for s, sid in enumerate(state_ids):
        for a, act in enumerate(d["actions"]):
            for w, world in enumerate(worlds):
                nxt = s
                if sid == LIMBO_ID:
                    nxt = entry if a == ENTER else s
                elif sid == CASH_ID or sid == FINISHED_ID:
                    nxt = index[FINISHED_ID]
                elif a == EAT:
                    spot = spot_of_cell.get(sid)
                    if spot is not None:
                        cart = world["cart_at_spot"][spot]
                        if world["open"][cart]:
                            nxt = index[CASH_ID]
                            cart_eaten[s, a, w] = CARTS.index(cart)
                elif a != ENTER:
                    dx, dy = act["dxdy"]
                    x, y = xy[sid][0] + dx, xy[sid][1] + dy
                    target = x + d["grid"]["width"] * (y - 1)
                    if 1 <= x <= d["grid"]["width"] and 1 <= y <= d["grid"]["height"] and target in index \
                            and target in xy:
                        nxt = index[target]
                next_state[s, a, w] = nxt
        if sid in visible and visible[sid] is not None:
            for w, world in enumerate(worlds):
                cart = world["cart_at_spot"][str(visible[sid])]
                closed = cart != "C" and not world["open"][cart]
                percept[s, w] = {"A": 0, "B": 2, "C": 4}[cart] + int(closed)

    rated = d["rated_arrangements"]
    arrangement = torch.empty(W, dtype=torch.long)
    for j, r in enumerate(rated):
        arrangement[torch.tensor(r["worlds"]) - 1] = j
    all_open = torch.tensor([all(wd["open"].values()) for wd in worlds])
    terminal = torch.tensor([sid == FINISHED_ID for sid in state_ids])
    world = CartWorld(state_ids=torch.tensor(state_ids), next_state=next_state, percept=percept,
                      cart_eaten=cart_eaten, terminal=terminal, arrangement=arrangement, all_open=all_open)

    tb = d["true_belief_model_priors"]["priors"]
    tb_by_arrangement = {r["arrangement"]: r for r in tb}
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


def _check_paths(world: CartWorld, scenarios) -> None:
    for sc in scenarios:
        for t in range(len(sc.states) - 1):
            if int(world.next_state[sc.states[t], sc.actions[t], 0]) != sc.states[t + 1]:
                raise ValueError(f"scenario {sc.id}: action {sc.action_labels[t]} in state "
                                 f"{int(world.state_ids[sc.states[t]])} does not lead where the path goes")


def exp2_reference(model: str = "btom", beta: float = 1.5, data_dir=None) -> torch.Tensor:
    """The authors' predictions (19, 6) for ``model`` at one of their 20 betas."""
    ref = _read_json(str(_data_file(data_dir, "exp2_reference_predictions.json")))
    key = {"btom": "btom", "true-belief": "true_belief", "no-cost": "no_cost"}[model]
    betas = ref["beta_values"]
    matches = [i for i, b in enumerate(betas) if abs(b - beta) < 1e-9]
    if not matches:
        raise ValueError(f"the reference file has no beta {beta}; it has {betas}")
    return torch.tensor(ref["models"][key][matches[0]], dtype=torch.float64)


# --------------------------------------------------------------------------- experiment runner

_PLAN_STORE: dict = {}


def _check_beta(beta) -> float:
    try:
        b = float(beta)
    except (TypeError, ValueError):
        raise ValueError(f"beta must be a positive number, got {beta!r}") from None
    if not math.isfinite(b) or b <= 0:
        raise ValueError(f"beta must be a positive number, got {beta!r}")
    return b


def _select(scene: CartScene, scenario_ids) -> list:
    if scenario_ids is None:
        return list(scene.scenarios)
    if isinstance(scenario_ids, (int, str)):
        scenario_ids = [scenario_ids]
    chosen = []
    for sid in scenario_ids:
        try:
            sid_int = int(sid)
        except (TypeError, ValueError):
            raise ValueError(f"unknown Experiment 2 scenario id {sid!r}; known ids are "
                             f"{scene.scenarios[0].id}..{scene.scenarios[-1].id}") from None
        chosen.append(scene.scenario(sid_int))
    return chosen


def infer(scene: CartScene, scenario: CartScenario, beta: float, model: str = "btom", steps: bool = True):
    """The observer's exact posterior for one path under ``model``, by
    :func:`ppl_ige.inference.enumerate` of :func:`observer` (plans cached across calls).

    :returns: a :class:`ppl_ige.inference.Posterior` over ``agent_prior`` and ``world``; with
        ``steps``, ``step_probs("world")`` is the posterior after every action.
    """
    posts, _ = _run(scene, [scenario], _check_beta(beta), model, steps)
    return posts[0]


def _run(scene, scenarios, beta, model, steps):
    from ppl_ige.inference import enumerate as enumerate_posterior

    with ExitStack() as stack:
        stack.enter_context(ige.handlers.cache(store=_PLAN_STORE))
        for h in model_handlers(model):
            stack.enter_context(h)
        t0 = time.perf_counter()
        ige.plan(scene.world, scene.task)
        t1 = time.perf_counter()
        posts = [enumerate_posterior(observer, scene, sc, beta, steps=steps) for sc in scenarios]
        t2 = time.perf_counter()
    return posts, {"plan": t1 - t0, "infer": t2 - t1}


def make_scenario(scene: CartScene, cells, phase: str = "test", scenario_id: int = 0,
                  label: str = "custom path") -> CartScenario:
    """A watched path of your own: ``cells`` are the file's cell ids the agent walks through
    after entering (the first must be the entry cell 4; each next cell adjacent and free).
    The observer scores the entering action and every move."""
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
    labels = ("Le", "Ri", "Up", "Do", "Ca", "St")
    return CartScenario(id=scenario_id, label=label, kind="custom", phase=phase, states=tuple(states),
                        actions=tuple(actions), action_labels=tuple(labels[a] for a in actions))


def exp2_posteriors(beta: float, model: str = "btom", scenario_ids=None, data_dir=None) -> dict:
    """Posterior over the 6 rated arrangements (w1..w6, the stimuli file's order) after each
    whole path, by enumeration of :func:`observer` under ``model``'s handlers.

    :param beta: the agent's softmax β (> 0; the authors' fit: 1.5).
    :param model: "btom", "true-belief" or "no-cost".
    :param scenario_ids: stimuli-file ids (default: all 19, in file order).
    :returns: {"scenarios": [{"id", "arrangements": [6 floats]}], "timing_s": {"plan", "infer"}};
        plans are cached across calls, so "plan" is ~0 once a model's plan exists.
    """
    beta = _check_beta(beta)
    model_handlers(model)
    scene = load_scene(data_dir)
    scenarios = _select(scene, scenario_ids)
    posts, timing = _run(scene, scenarios, beta, model, steps=False)
    out = [{"id": sc.id, "arrangements": arrangement_probs(scene, p.probs("world")).tolist()}
           for sc, p in zip(scenarios, posts)]
    return {"scenarios": out, "timing_s": timing}


def exp2_online(beta: float, model: str = "btom", scenario_ids=None, data_dir=None) -> dict:
    """The posterior over arrangements after every move (row t: actions 0..t seen), for plots.

    :returns: {"scenarios": [{"id", "actions": [labels], "arrangements": [[6 floats] per step]}],
        "timing_s": {...}}.
    """
    beta = _check_beta(beta)
    model_handlers(model)
    scene = load_scene(data_dir)
    scenarios = _select(scene, scenario_ids)
    posts, timing = _run(scene, scenarios, beta, model, steps=True)
    out = [{"id": sc.id, "actions": list(sc.action_labels),
            "arrangements": arrangement_probs(scene, p.step_probs("world")).tolist()}
           for sc, p in zip(scenarios, posts)]
    return {"scenarios": out, "timing_s": timing}
