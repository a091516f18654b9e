"""The food-truck agent and its observer (Baker, Jara-Ettinger, Saxe & Tenenbaum 2017, Experiment 1).

The agent updates its belief about the hidden spot by Bayes' rule and plans in belief space
(a POMDP, value iteration on a simplex grid). The observer watches the agent's moves and
inverts the whole process,

    P(B, D, O, S | A) ∝ P(A | B, D) P(B | O, B0) P(O | S) P(B0, D, S)

(the paper's Fig. 6): :func:`observer` is that generative program, with the agent's belief
as its Markov state and the percept the observer never sees summed inside the belief
transition (docs/architecture.md). The observer knows the true world S (the scenario's).

Settings follow the authors' implementation (the authors' BeliefDesireInference release):
moves stay/W/E/S/N/EAT with cost 0/1/1/1/1/1, EAT at a truck ends the episode with the
truck's utility, utilities {-20, 0, ..., 100} per truck (343 desires, uniform), 28
candidate initial beliefs (the belief grid's points pulled 7.5% toward uniform, uniform),
discount 0.99, 50 iterations, action likelihood softmax(β (Q_b - max Q_b)). The lesions
(:mod:`.lesions`) are handlers over the same program: TrueBelief replaces ``update_belief``
by :func:`true_belief_update`, NoCost replaces ``plan`` by :func:`no_cost_planner`.

:func:`forward_filter` contracts the same program's primitives with a hand-written
forward algorithm over (desire, belief at the start, current belief) for speed; tests hold
it equal to :func:`ppl_ige.inference.enumerate` on :func:`observer`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import pyro
import pyro.distributions as dist
import torch

import ppl_ige as ige
from ppl_ige.agents import BeliefPlan, BeliefSupport, GridBeliefAgent
from ppl_ige.planning.belief_grid import BeliefGrid
from ppl_ige.planning.pomdp import GridPOMDP, belief_grid_value_iteration, belief_rewards, belief_transitions

from ..data.files import Exp1Data
from .world import ACTIONS, EAT, WORLDS, Scenario, TruckWorlds

__all__ = [
    "TruckTask", "FoodTruckScene", "truck_rewards", "plan_food_trucks", "no_cost_planner",
    "true_belief_update", "observer", "forward_filter", "FilterResult",
]


@dataclass(frozen=True)
class TruckTask:
    """What the agent wants and how it plans.

    :param levels: the utility each level 1..7 of a truck stands for.
    :param move_cost: cost of each action but stay (EAT included).
    :param discount: value iteration's discount γ.
    :param iterations: value iteration's number of sweeps.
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
    """The reward of each action: -cost, plus the truck's utility for EAT at a truck.

    :returns: (L, D, C, W, A) float64 (layouts, desires, cells, worlds, actions).
    """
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
    """Belief-space value iteration for every layout and all 343 desires at once (one batched
    solve, :func:`~ppl_ige.planning.pomdp.belief_grid_value_iteration`); the planner that
    ``ige.plan`` runs in :func:`observer`.

    :returns: a :class:`~ppl_ige.agents.BeliefPlan` with Q of shape (L, D, G, C, A).
    """
    grid = BeliefGrid(len(WORLDS), task.resolution)
    pomdp = GridPOMDP(next_cell=body.next_cell(), percepts=body.percepts())
    transitions = belief_transitions(pomdp, grid)
    rewards = belief_rewards(truck_rewards(body, task), grid)
    q = belief_grid_value_iteration(transitions, rewards, discount=task.discount, iterations=task.iterations,
                                    dtype=getattr(torch, task.dtype))
    return BeliefPlan(q=q, grid=grid, next_cell=pomdp.next_cell, percepts=pomdp.percepts)


def no_cost_planner(body: TruckWorlds, task: TruckTask, **options) -> BeliefPlan:
    """The NoCost lesion's ``plan``: moves are free and nothing is discounted (Baker et al. 2017).

    :param options: what ``ige.plan`` passes on (the replaced planner among them), ignored.
    """
    return plan_food_trucks(body, dataclasses.replace(task, move_cost=0.0, discount=1.0))


def true_belief_update(agent: GridBeliefAgent, belief, state, world) -> dist.Categorical:
    """The TrueBelief lesion's ``update_belief``: the agent is certain of the true world.

    :param world: the true world (an int: the observer knows it in Experiment 1).
    :returns: a point mass on the support's certain belief in ``world``, batch shape =
        broadcast(belief, state, world).
    """
    shape = torch.broadcast_shapes(torch.as_tensor(belief).shape, torch.as_tensor(state).shape,
                                   torch.as_tensor(world).shape)
    probs = torch.zeros(len(agent.support), dtype=torch.float64)
    probs[agent.support.index_of_world(int(world))] = 1.0
    return dist.Categorical(logits=probs.log().expand(shape + probs.shape))



@dataclass
class FoodTruckScene:
    """Body, task and the observer's priors over desires and initial beliefs.

    :param body: the grid and its wall layouts.
    :param task: desires and planner settings.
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
        """D = 7^3 = 343 utility vectors."""
        return len(self.task.levels) ** 3

    @property
    def desire_prior(self) -> torch.Tensor:
        """(D,) uniform."""
        return torch.full((self.n_desires,), 1.0 / self.n_desires, dtype=torch.float64)

    @property
    def belief0_prior(self) -> torch.Tensor:
        """(N0,) uniform over the candidate initial beliefs."""
        n = self.support.n_initial
        return torch.full((n,), 1.0 / n, dtype=torch.float64)

    @staticmethod
    def from_data(data: Exp1Data) -> "FoodTruckScene":
        """The scene of Experiment 1's stimuli, with the authors' task settings."""
        return FoodTruckScene(TruckWorlds.from_stimuli(data.stimuli))



def observer(scene: FoodTruckScene, scenario: Scenario, beta: float):
    """The observer's generative program (the paper's Fig. 6a), one observed site per move.

    Latents: ``desire`` (index into the 343 utility vectors), ``belief_0`` (one of the 28
    candidate initial beliefs) and ``belief_t`` (t = 1..T, the agent's belief after its
    percept in cell t-1, a support index) as a ``pyro.markov`` chain; observed: ``action_t``.

    :param beta: the softmax inverse temperature of the action model (> 0).
    :returns: the desire index.
    """
    plan = ige.plan(scene.body, scene.task, planner=plan_food_trucks)
    desire = pyro.sample("desire", dist.Categorical(logits=scene.desire_prior.log()))
    agent = GridBeliefAgent(plan, scenario.layout, desire, scene.support, beta)
    belief = pyro.sample("belief_0", dist.Categorical(logits=scene.belief0_prior.log()))
    for t in pyro.markov(range(len(scenario.actions))):
        cell = scenario.cells[t]
        belief = pyro.sample(f"belief_{t + 1}", ige.update_belief(agent, belief, cell, scenario.world))
        pyro.sample(f"action_{t}", ige.act(agent, belief, cell, scenario.world),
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

    :param scene: the scene.
    :param scenario: the observed path.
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
        act = ige.act(agent, needed[:, None], cells[:, None, None], scenario.world).probs      # (K,T,N,D,A)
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
    """Support indices any belief_t (t >= 1) can take.

    :param trans: (T, B, B) belief transitions along the path.
    :param n_initial: the first ``n_initial`` support points are the candidate initial beliefs.
    """
    reach = torch.zeros(trans.shape[-1], dtype=torch.bool)
    current = torch.zeros_like(reach)
    current[:n_initial] = True
    for t in range(trans.shape[0]):
        current = (trans[t][current] > 0).any(0)
        reach |= current
    return reach.nonzero()[:, 0]

