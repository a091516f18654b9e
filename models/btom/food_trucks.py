"""Beliefs and desires from actions: Baker, Jara-Ettinger, Saxe & Tenenbaum (2017), Experiment 1.

An agent on a 15x5 grid wants lunch. Spot 1 at (1,1) always holds the Korean truck (K);
spot 2 at (15,5), behind a wall, holds the Lebanese (L), the Mexican (M) or no truck. The
agent sees spot 2 along its line of sight, updates its belief by Bayes' rule and plans
in belief space (a POMDP, value iteration on a simplex grid). The observer watches the
agent's moves and inverts the whole process,

    P(B, D, O, S | A) ∝ P(A | B, D) P(B | O, B0) P(O | S) P(B0, D, S)

(the report's Fig. 6): :func:`observer` is that generative program, with the agent's
belief as its Markov state and the percept the observer never sees summed inside the
belief transition (DESIGN.md). The observer knows the true world S (the scenario's).

Settings follow the authors' implementation (data README): moves stay/W/E/S/N/EAT with
cost 0/1/1/1/1/1, EAT at a truck ends the episode with the truck's utility, utilities
{-20, 0, ..., 100} per truck (343 desires, uniform), 28 candidate initial beliefs (the belief
grid's points pulled 7.5% toward uniform, uniform), discount 0.99, 50 iterations, action
likelihood softmax(β (Q_b - max Q_b)). Lesions are handlers over the same program:
TrueBelief replaces ``update_belief`` (the agent knows the world), NoCost replaces
``plan`` (costs 0, discount 1).

:func:`forward_filter` contracts the same program's primitives with a hand-written
forward algorithm over (desire, belief at the start, current belief) for speed; tests hold
it equal to :func:`ppl_ige.inference.enumerate` on :func:`observer`.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import numpy as np
import pyro
import pyro.distributions as dist
import torch

import ppl_ige as ige
from ppl_ige.agents import BeliefPlan, BeliefSupport, GridBeliefAgent
from ppl_ige.perception import percepts_of_hidden_spot, visibility_map
from ppl_ige.planning.belief_grid import BeliefGrid
from ppl_ige.planning.pomdp import GridPOMDP, belief_rewards, belief_transitions, value_iteration

from .data import Exp1Data, load_exp1

__all__ = [
    "ACTIONS", "WORLDS", "TRUCKS", "TruckWorlds", "TruckTask", "FoodTruckScene", "Scenario",
    "plan_food_trucks", "no_cost_planner", "true_belief_update", "observer", "forward_filter",
    "FilterResult", "run_experiment1", "lesion", "MODELS", "scenario_from_path", "parse_path",
    "stimulus_scenario", "correlation_with_reference",
]

ACTIONS = ("stay", "W", "E", "S", "N", "EAT")
MOVES = ((0, 0), (-1, 0), (1, 0), (0, -1), (0, 1), (0, 0))
EAT = 5
WORLDS = ("L", "M", "none")          # what the hidden spot holds
TRUCKS = ("K", "L", "M")
PERCEPTS = ("empty seen", "L seen", "M seen", "not seen")
SPOT_CONTENT = (1, 2, 0)             # percept symbol the hidden spot shows in each world
MODELS = ("btom", "true-belief", "no-cost")
SHARED_PLANS: dict = {}
"""A plan cache store the command line reuses across calls in one process (``cache(store=...)``)."""


@dataclass(frozen=True)
class TruckWorlds:
    """The body: a grid with one wall layout per entry of ``walls``, two truck spots, three worlds.

    Cells are numbered ``(x - 1) + nx (y - 1)`` (1-based x, y; x fastest); cell ``nx * ny`` is
    the absorbing "finished" state entered by eating at a truck.

    :param grid_size: (nx, ny). :param walls: per layout, the wall cells ((x, y), ...).
    :param known_spot: spot 1 (always truck K). :param hidden_spot: spot 2 (L, M or nothing).
    """

    grid_size: tuple = (15, 5)
    walls: tuple = ()
    known_spot: tuple = (1, 1)
    hidden_spot: tuple = (15, 5)

    @staticmethod
    def from_stimuli(stimuli: dict) -> "TruckWorlds":
        layouts = []
        for world_set in stimuli["world_sets"]:
            o = world_set[0]
            (x0, y0), (sx, sy) = o["obst_pose"], o["obst_sz"]
            layouts.append(tuple((x, y) for x in range(x0, x0 + sx) for y in range(y0, y0 + sy)))
            for w in world_set:
                if w["obst_pose"] != o["obst_pose"] or w["obst_sz"] != o["obst_sz"]:
                    raise ValueError("exp1 stimuli: the worlds of a layout must share its walls")
        return TruckWorlds(grid_size=tuple(stimuli["grid_size_xy"]), walls=tuple(layouts))

    @property
    def n_layouts(self) -> int:
        return len(self.walls)

    @property
    def n_cells(self) -> int:
        """Grid cells plus the finished state."""
        return self.grid_size[0] * self.grid_size[1] + 1

    @property
    def finished(self) -> int:
        return self.n_cells - 1

    def cell(self, x: int, y: int) -> int:
        return (x - 1) + self.grid_size[0] * (y - 1)

    def xy(self, cell: int) -> tuple:
        return (cell % self.grid_size[0] + 1, cell // self.grid_size[0] + 1)

    def is_wall(self, layout: int, x: int, y: int) -> bool:
        return (x, y) in self.walls[layout]

    def on_grid(self, x: int, y: int) -> bool:
        return 1 <= x <= self.grid_size[0] and 1 <= y <= self.grid_size[1]

    def truck_at(self, cell: int, world: int):
        """Index into TRUCKS of the truck at ``cell`` in ``world``, or None."""
        if cell == self.cell(*self.known_spot):
            return 0
        if cell == self.cell(*self.hidden_spot) and world in (0, 1):
            return world + 1
        return None

    def next_cell(self) -> torch.Tensor:
        """(L, W, C, A) deterministic moves: walls and edges block; EAT at a truck finishes,
        elsewhere it does nothing; the finished state absorbs."""
        L, W, C, A = self.n_layouts, len(WORLDS), self.n_cells, len(ACTIONS)
        out = torch.empty(L, W, C, A, dtype=torch.long)
        for l in range(L):
            for w in range(W):
                for c in range(C):
                    for a, (dx, dy) in enumerate(MOVES):
                        out[l, w, c, a] = self._move(l, w, c, a, dx, dy)
        return out

    def _move(self, l, w, c, a, dx, dy) -> int:
        if c == self.finished:
            return c
        x, y = self.xy(c)
        if self.is_wall(l, x, y):
            return c
        if a == EAT:
            return self.finished if self.truck_at(c, w) is not None else c
        nx, ny = x + dx, y + dy
        if not self.on_grid(nx, ny) or self.is_wall(l, nx, ny):
            return c
        return self.cell(nx, ny)

    def visibility(self) -> torch.Tensor:
        """(L, C) chance of seeing the hidden spot from each cell (own line of sight; 0 when finished)."""
        rows = [np.append(visibility_map(self.grid_size, walls, self.hidden_spot), 0.0)
                for walls in self.walls]
        return torch.tensor(np.stack(rows))

    def percepts(self) -> torch.Tensor:
        """(L, C, W, O) P(percept | cell, world), percepts in PERCEPTS order."""
        v = self.visibility()
        return torch.stack([torch.from_numpy(percepts_of_hidden_spot(v[l].numpy(), SPOT_CONTENT, 3))
                            for l in range(self.n_layouts)])


@dataclass(frozen=True)
class TruckTask:
    """What the agent wants and how it plans.

    :param levels: the utility each level 1..7 of a truck stands for.
    :param move_cost: cost of each action but stay (EAT included).
    :param discount, iterations: value iteration's discount and number of sweeps.
    :param resolution: belief grid resolution (points per edge - 1).
    :param dtype: precision of value iteration, "float32" (fast) or "float64".
    """

    levels: tuple = (-20.0, 0.0, 20.0, 40.0, 60.0, 80.0, 100.0)
    move_cost: float = 1.0
    discount: float = 0.99
    iterations: int = 50
    resolution: int = 6
    dtype: str = "float32"

    @property
    def desire_levels(self) -> torch.Tensor:
        """(343, 3) levels 1..7 of (K, L, M); index = k + 7 l + 49 m (0-based levels)."""
        n = len(self.levels)
        g = torch.arange(n)
        m, l, k = torch.meshgrid(g, g, g, indexing="ij")
        return torch.stack([k.reshape(-1), l.reshape(-1), m.reshape(-1)], -1) + 1

    @property
    def utilities(self) -> torch.Tensor:
        """(343, 3) utilities of (K, L, M)."""
        return torch.tensor(self.levels, dtype=torch.float64)[self.desire_levels - 1]


def truck_rewards(body: TruckWorlds, task: TruckTask) -> torch.Tensor:
    """(L, D, C, W, A) reward of each action: -cost, plus the truck's utility for EAT at a truck."""
    L, C, W, A = body.n_layouts, body.n_cells, len(WORLDS), len(ACTIONS)
    U = task.utilities
    D = U.shape[0]
    cost = torch.tensor([0.0] + [task.move_cost] * (A - 1), dtype=torch.float64)
    reward = (-cost).expand(L, D, C, W, A).clone()
    for w in range(W):
        for c in (body.cell(*body.known_spot), body.cell(*body.hidden_spot)):
            truck = body.truck_at(c, w)
            if truck is not None:
                reward[:, :, c, w, EAT] += U[:, truck]
    return reward


def plan_food_trucks(body: TruckWorlds, task: TruckTask) -> BeliefPlan:
    """Belief-space value iteration for every layout and all 343 desires at once (one batched solve)."""
    grid = BeliefGrid(len(WORLDS), task.resolution)
    pomdp = GridPOMDP(next_cell=body.next_cell(), percepts=body.percepts())
    transitions = belief_transitions(pomdp, grid)
    reward = belief_rewards(truck_rewards(body, task), grid)
    q = value_iteration(transitions, reward, task.discount, task.iterations, dtype=getattr(torch, task.dtype))
    return BeliefPlan(q=q, grid=grid, next_cell=pomdp.next_cell, percepts=pomdp.percepts)


def no_cost_planner(body: TruckWorlds, task: TruckTask, **options) -> BeliefPlan:
    """The NoCost lesion's planner: moves free and no discounting (Baker et al. 2017)."""
    return plan_food_trucks(body, dataclasses.replace(task, move_cost=0.0, discount=1.0))


def true_belief_update(agent: GridBeliefAgent, belief, cell, world) -> dist.Categorical:
    """The TrueBelief lesion's ``update_belief``: the agent is certain of the true world."""
    shape = torch.broadcast_shapes(torch.as_tensor(belief).shape, torch.as_tensor(cell).shape,
                                   torch.as_tensor(world).shape)
    probs = torch.zeros(len(agent.support), dtype=torch.float64)
    probs[agent.support.index_of_world(int(world))] = 1.0
    return dist.Categorical(logits=probs.log().expand(shape + probs.shape))


class lesion:
    """Context manager running a model as ``"btom"``, ``"true-belief"`` or ``"no-cost"``: the
    lesions are ``ige.handlers.replace`` around the same program. A plan cache goes outside
    it (``with ige.handlers.cache(), lesion("no-cost"):``) so that its keys see the replaced
    planner."""

    def __init__(self, model: str):
        if model not in MODELS:
            raise ValueError(f"unknown model {model!r}; expected one of {MODELS}")
        self.model = model
        self._handler = None

    def __enter__(self):
        if self.model == "true-belief":
            self._handler = ige.handlers.replace("update_belief", true_belief_update)
        elif self.model == "no-cost":
            self._handler = ige.handlers.replace("plan", no_cost_planner)
        if self._handler is not None:
            self._handler.__enter__()
        return self

    def __exit__(self, *exc):
        if self._handler is not None:
            return self._handler.__exit__(*exc)
        return False


@dataclass
class FoodTruckScene:
    """Body, task and the observer's priors over desires and initial beliefs.

    :param shrink: how far the candidate initial beliefs are pulled toward uniform.
    """

    body: TruckWorlds
    task: TruckTask = dataclasses.field(default_factory=TruckTask)
    shrink: float = 0.075

    def __post_init__(self):
        grid = BeliefGrid(len(WORLDS), self.task.resolution)
        initial = grid.points * (1 - self.shrink) + self.shrink / len(WORLDS)
        self.support = BeliefSupport(grid, initial)

    @property
    def n_desires(self) -> int:
        return len(self.task.levels) ** 3

    @property
    def desire_prior(self) -> torch.Tensor:
        return torch.full((self.n_desires,), 1.0 / self.n_desires, dtype=torch.float64)

    @property
    def belief0_prior(self) -> torch.Tensor:
        n = self.support.n_initial
        return torch.full((n,), 1.0 / n, dtype=torch.float64)

    @staticmethod
    def from_data(data: Exp1Data) -> "FoodTruckScene":
        return FoodTruckScene(TruckWorlds.from_stimuli(data.stimuli))


@dataclass(frozen=True)
class Scenario:
    """One observed path: the layout, the true world, the cells visited and the observed actions.

    :param cells: cell indices visited, the first being the start (the finished state may be last).
    :param actions: observed action labels (ACTIONS), one per move: ``len(cells) - 1``.
    """

    id: int
    layout: int
    world: int
    cells: tuple
    actions: tuple


def scenario_from_path(body: TruckWorlds, layout: int, world: int, xy_steps,
                       scenario_id: int = 0) -> Scenario:
    """Validate a path of (x, y) cells (1-based), optionally ending with ``"eat"``, as a Scenario.

    :raises ValueError: (one line) for a cell off the grid or in a wall, a step that is not a
        single move, eating where there is no truck, or anything after eating.
    """
    if not 0 <= layout < body.n_layouts:
        raise ValueError(f"layout must be 1..{body.n_layouts}, got {layout + 1}")
    if not 0 <= world < len(WORLDS):
        raise ValueError(f"world must be one of {WORLDS}")
    steps = list(xy_steps)
    if not steps or isinstance(steps[0], str):
        raise ValueError("a path starts with a cell x,y")
    cells, actions = [], []
    for i, step in enumerate(steps):
        if isinstance(step, str):
            if step.lower() not in ("eat", "finished"):
                raise ValueError(f"step {i + 1}: unknown step {step!r} (expected x,y or eat)")
            if i != len(steps) - 1:
                raise ValueError(f"step {i + 1}: eat must be the last step")
            if body.truck_at(cells[-1], world) is None:
                x, y = body.xy(cells[-1])
                raise ValueError(f"step {i + 1}: eat at ({x},{y}) where there is no truck "
                                 f"in world {WORLDS[world]}")
            cells.append(body.finished)
            actions.append(EAT)
            continue
        x, y = (int(v) for v in step)
        if not body.on_grid(x, y):
            nx, ny = body.grid_size
            raise ValueError(f"step {i + 1}: cell ({x},{y}) is off the {nx}x{ny} grid")
        if body.is_wall(layout, x, y):
            raise ValueError(f"step {i + 1}: cell ({x},{y}) is inside a wall of layout {layout + 1}")
        if cells:
            px, py = body.xy(cells[-1])
            d = (x - px, y - py)
            if d not in MOVES[:5]:
                raise ValueError(f"step {i + 1}: ({px},{py}) -> ({x},{y}) is not a single move")
            actions.append(MOVES.index(d))
        cells.append(body.cell(x, y))
    return Scenario(id=scenario_id, layout=layout, world=world, cells=tuple(cells), actions=tuple(actions))


def parse_path(text: str) -> list:
    """``"2,2 2,3 eat"`` -> [(2, 2), (2, 3), "eat"]; raises ValueError on a malformed step."""
    out = []
    for token in text.replace(";", " ").split():
        if token.lower() == "eat":
            out.append("eat")
            continue
        parts = token.split(",")
        if len(parts) != 2 or not all(p.strip().lstrip("-").isdigit() for p in parts):
            raise ValueError(f"bad path step {token!r}: expected x,y (integers) or eat")
        out.append((int(parts[0]), int(parts[1])))
    if not out:
        raise ValueError("empty path")
    return out


def stimulus_scenario(body: TruckWorlds, s: dict, world: int | None = None) -> Scenario:
    """The Scenario of an exp1_stimuli.json entry (its true world unless ``world`` overrides it)."""
    steps = [tuple(p) if not isinstance(p, str) else "eat" for p in s["path_xy"]]
    w = s["true_world"] - 1 if world is None else world
    return scenario_from_path(body, s["world_set"] - 1, w, steps, scenario_id=s["id"])


def observer(scene: FoodTruckScene, scenario: Scenario, beta: float):
    """The observer's generative program (report Fig. 6a), one observed site per move.

    Latents: ``desire`` (index into the 343 utility vectors), ``belief_0`` (one of the 28
    candidate initial beliefs) and ``belief_t`` (t = 1..T, the agent's belief after its
    percept in cell t-1, a support index) as a ``pyro.markov`` chain; observed: ``action_t``.
    """
    plan = ige.plan(scene.body, scene.task, planner=plan_food_trucks)
    desire = pyro.sample("desire", dist.Categorical(logits=scene.desire_prior.log()))
    agent = GridBeliefAgent(plan, scenario.layout, desire, scene.support, beta)
    belief = pyro.sample("belief_0", dist.Categorical(logits=scene.belief0_prior.log()))
    for t in pyro.markov(range(len(scenario.actions))):
        cell = scenario.cells[t]
        belief = pyro.sample(f"belief_{t + 1}", ige.update_belief(agent, belief, cell, scenario.world))
        pyro.sample(f"action_{t}", ige.act(agent, belief, cell, world=scenario.world),
                    obs=torch.tensor(scenario.actions[t]))
    return desire


@dataclass
class FilterResult:
    """Posterior of one scenario, after every move (row t: moves 0..t seen).

    :param desire: (T, 3) posterior mean level (1..7) of K, L, M.
    :param belief: (T, 3) posterior mean of the agent's belief at the start (L, M, none).
    :param desire_probs: (D,) final posterior over the 343 desires.
    :param start_belief_probs: (B,) final posterior over the support index of belief_1.
    :param log_evidence: (T,) log p(moves 0..t).
    """

    desire: torch.Tensor
    belief: torch.Tensor
    desire_probs: torch.Tensor
    start_belief_probs: torch.Tensor
    log_evidence: torch.Tensor


def forward_filter(scene: FoodTruckScene, scenario: Scenario, beta, plan: BeliefPlan | None = None,
                   desires: torch.Tensor | None = None):
    """Exact posterior of :func:`observer` by a forward algorithm over (desire, belief_1, belief_t).

    Uses the same primitives (``update_belief``, ``act``) as the program, so lesion handlers
    apply. The joint is kept sparse: only (belief_t, belief_1) pairs with positive
    probability are carried, each with a (D,) vector over desires.

    :param beta: a number, or a list / 1-D tensor of betas run together (Q interpolated once;
        memory grows with their number, so a long sweep is faster one beta at a time).
    :param plan: a plan to use (default: ``ige.plan`` as in the program; cache it).
    :param desires: restrict to these desire indices (their prior renormalized).
    :returns: a :class:`FilterResult`, or a list of them (one per beta) for several betas.
    """
    if plan is None:
        plan = ige.plan(scene.body, scene.task, planner=plan_food_trucks)
    betas = torch.as_tensor(beta, dtype=torch.float64)
    several = betas.dim() == 1
    betas = betas.reshape(-1)
    K = len(betas)
    d_idx = torch.arange(scene.n_desires) if desires is None else torch.as_tensor(desires, dtype=torch.long)
    agent = GridBeliefAgent(plan, scenario.layout, d_idx, scene.support, betas)
    B = len(scene.support)
    levels = scene.task.desire_levels[d_idx].double()
    points = scene.support.points
    all_b = torch.arange(B)
    T = len(scenario.actions)
    if T == 0:
        raise ValueError("a scenario needs at least one move")
    cells = torch.tensor(scenario.cells[:T])
    with pyro.validation_enabled(False):
        trans = ige.update_belief(agent, all_b, cells[:, None], scenario.world).probs        # (T, B, B)
        needed = _reachable(trans, scene.support.n_initial)
        act = ige.act(agent, needed[:, None], cells[:, None, None], world=scenario.world).probs  # (K,T,N,D,A)
    observed = torch.tensor(scenario.actions)
    emission = torch.zeros(T, B, K, len(d_idx), dtype=act.dtype)
    emission[:, needed] = act.permute(1, 2, 0, 3, 4)[torch.arange(T), :, :, :, observed]   # (T, N, K, D)
    desire_rows, belief_rows, log_ev = [], [], []
    total = torch.zeros(K, dtype=torch.float64)
    for t in range(T):
        if t == 0:
            p1 = scene.belief0_prior @ trans[0, : scene.support.n_initial]                # (B,)
            state = p1.nonzero()[:, 0]
            start = state.clone()
            values = (p1[state] / len(d_idx))[:, None, None].expand(-1, K, len(d_idx))
        else:
            pair, nxt = trans[t][state].nonzero(as_tuple=True)
            keys = nxt * B + start[pair]
            uniq, inv = torch.unique(keys, return_inverse=True)
            new = torch.zeros((len(uniq),) + values.shape[1:], dtype=values.dtype)
            new.index_add_(0, inv, values[pair] * trans[t, state[pair], nxt][:, None, None])
            state, start, values = uniq // B, uniq % B, new
        values = values * emission[t, state]                                             # (P, K, D)
        z = values.sum((0, 2))
        if not bool((z > 0).all()):
            raise ValueError(f"scenario {scenario.id}: move {t} has probability 0 under the model")
        values = values / z[:, None]
        total = total + z.log()
        log_ev.append(total)
        desire_post = values.sum(0)                                                       # (K, D)
        start_post = torch.zeros(B, K, dtype=values.dtype).index_add_(0, start, values.sum(2))   # (B, K)
        desire_rows.append(desire_post @ levels)
        belief_rows.append(start_post.T @ points)
    desire_all, belief_all = torch.stack(desire_rows, 1), torch.stack(belief_rows, 1)
    log_all = torch.stack(log_ev, 1)
    full_desire = torch.zeros(K, scene.n_desires, dtype=values.dtype)
    full_desire[:, d_idx] = desire_post
    out = [FilterResult(desire=desire_all[k], belief=belief_all[k], desire_probs=full_desire[k],
                        start_belief_probs=start_post[:, k], log_evidence=log_all[k]) for k in range(K)]
    return out if several else out[0]


def _reachable(trans: torch.Tensor, n_initial: int) -> torch.Tensor:
    """Support indices any belief_t (t >= 1) can take, from the (T, B, B) transitions."""
    reach = torch.zeros(trans.shape[-1], dtype=torch.bool)
    current = torch.zeros_like(reach)
    current[:n_initial] = True
    for t in range(trans.shape[0]):
        current = (trans[t][current] > 0).any(0)
        reach |= current
    return reach.nonzero()[:, 0]


def run_experiment1(beta=2.5, model: str = "btom", scenario_ids=None, data_dir=None, world: int | None = None,
                    data: Exp1Data | None = None, progress: bool = False, store: dict | None = None) -> dict:
    """Experiment 1's posteriors for one beta or a list of betas (plans computed once and reused).

    :param store: a plan cache store (``ige.handlers.cache(store=...)``) to reuse across calls.

    :returns: {"betas": [...], "results": {beta: [{"id", "desire", "belief", "online_desire",
        "online_belief"}, ...]}, "timing_s": {"plan": s, "infer": s}, "cpu_s": the same in process
        CPU time (a fairer figure than wall time on a shared machine)}.
    """
    from tqdm import tqdm

    betas = [float(beta)] if np.isscalar(beta) else [float(b) for b in beta]
    if any(not b > 0 for b in betas):
        raise ValueError("beta must be > 0")
    data = data if data is not None else load_exp1(data_dir)
    scene = FoodTruckScene.from_data(data)
    ids = [s["id"] for s in data.scenarios] if scenario_ids is None else list(scenario_ids)
    scenarios = [stimulus_scenario(scene.body, data.scenario(i), world) for i in ids]
    with ige.handlers.cache(store=store), lesion(model):
        t0, c0 = time.perf_counter(), time.process_time()
        plan = ige.plan(scene.body, scene.task, planner=plan_food_trucks)
        t1, c1 = time.perf_counter(), time.process_time()
        results = {b: [] for b in betas}
        work = [(b, s) for b in betas for s in scenarios]
        for b, s in tqdm(work, desc="food trucks", disable=not progress, leave=False):
            r = forward_filter(scene, s, b, plan=plan)
            results[b].append({
                "id": s.id, "desire": r.desire[-1].tolist(), "belief": r.belief[-1].tolist(),
                "online_desire": r.desire.tolist(), "online_belief": r.belief.tolist(),
            })
        t2, c2 = time.perf_counter(), time.process_time()
    return {"betas": betas, "model": model, "results": results,
            "timing_s": {"plan": t1 - t0, "infer": t2 - t1}, "cpu_s": {"plan": c1 - c0, "infer": c2 - c1}}


def correlation_with_reference(data: Exp1Data, results: list, model: str, beta: float) -> dict:
    """Pearson r of desires and beliefs with the authors' predictions over the analysed scenarios."""
    ref = data.reference_predictions(model.replace("-", "_"), beta)
    by_id = {r["id"]: r for r in results}
    ids = [i for i in data.analysed_ids if i in by_id]
    out = {}
    for q in ("desire", "belief"):
        mine = np.array([by_id[i][q] for i in ids]).ravel()
        theirs = np.array([ref[q][i - 1] for i in ids]).ravel()
        varies = mine.std() > 0 and theirs.std() > 0
        out[q] = float(np.corrcoef(mine, theirs)[0, 1]) if varies else float("nan")
        out[q + "_max_abs_diff"] = float(np.abs(mine - theirs).max())
    out["n"] = len(ids)
    return out
