"""Agents for grid POMDPs: the objects behind ``act``, ``perceive`` and ``update_belief``.

A :class:`GridBeliefAgent` is an agent in one layout of a :class:`~ppl_ige.planning.pomdp.GridPOMDP`
with a desire (an index into the plan's reward functions) and a Boltzmann action model (Baker,
Jara-Ettinger, Saxe & Tenenbaum 2017, Experiment 1). Its belief is a Markov state: an index
into a finite set of belief points, the ``support``, made of the candidate initial beliefs
followed by the planner's grid points. Its state is its cell. Each step the agent perceives,
updates by Bayes' rule, and acts:

* ``percept_distribution(state, world)``: P(o | cell, world);
* ``belief_transition(belief, state, world)``: the distribution of the next belief index,
  Σ_o P(o | cell, world) · [Bayes(b, o) as a support point], where a posterior that is a
  support point (Baker et al.'s food trucks: "not seen" keeps the belief, "seen" makes it
  certain) goes there exactly, and any other is spread over its Freudenthal grid vertices
  with barycentric weights;
* ``policy(belief, state, world)``: softmax(β (Q_b - max Q_b)) with Q_b the plan's Q
  interpolated barycentrically at the belief, folded into what an observer sees: an action
  that leaves the agent where it was (a move into a wall, eating where there is no truck) looks
  like staying.

All three broadcast over leading batch dimensions of ``desire`` (fixed at construction) and
``belief`` (the batching rule of docs/architecture.md).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import pyro.distributions as dist
import torch
from torch.distributions.utils import lazy_property

from .planning.belief_grid import BeliefGrid

__all__ = ["BeliefPlan", "BeliefSupport", "GridBeliefAgent"]


@dataclass(frozen=True)
class BeliefPlan:
    """What belief-space value iteration returns for L layouts and D desires.

    :param q: (L, D, G, C, A) Q values on the grid points.
    :param grid: the belief grid (G points).
    :param next_cell: (L, W, C, A) deterministic moves.
    :param percepts: (L, C, W, O) percept model.
    :param stay_action: index of the action that never moves.

    ``q_by_cell[l]`` is ``q[l]`` laid out as (C, G, A, D), so that one cell's values are
    contiguous for the agent's interpolation; it is made with the plan.
    """

    q: torch.Tensor
    grid: BeliefGrid
    next_cell: torch.Tensor
    percepts: torch.Tensor
    stay_action: int = 0
    q_by_cell: tuple = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        by_cell = tuple(self.q[layout].permute(2, 1, 3, 0).contiguous() for layout in range(self.q.shape[0]))
        object.__setattr__(self, "q_by_cell", by_cell)

    def cache_key(self):
        return ("BeliefPlan", self.q, self.grid, self.next_cell, self.percepts, self.stay_action)


class BeliefSupport:
    """The finite set of beliefs an agent's Markov state ranges over.

    Points are the ``initial`` beliefs (indices 0..n_initial-1) followed by the grid's points;
    each point carries its Freudenthal vertices and weights on the grid.

    :param grid: the planner's belief grid.
    :param initial: (N0, W) candidate initial beliefs.
    """

    def __init__(self, grid: BeliefGrid, initial: torch.Tensor):
        self.grid = grid
        self.initial = torch.as_tensor(initial, dtype=torch.float64)
        self.points = torch.cat([self.initial, grid.points])
        self.n_initial = self.initial.shape[0]
        self.vertex, self.weight = grid.barycentric(self.points)
        self.interpolation = grid.interpolation_matrix(self.points)          # (B, G)

        self._transition_cache = {}

    def __len__(self):
        return self.points.shape[0]

    def transitions(self, percepts: torch.Tensor) -> torch.Tensor:
        """Belief transitions under a percept model, memoized in this support on the tensor's
        identity and contents (see :func:`_support_transitions`).

        :param percepts: (C, W, O) P(o | cell, world).
        :returns: (C, W, B, B) P(next belief index | belief index, cell, world).
        """
        key = (percepts.data_ptr(), tuple(percepts.shape), float(percepts.double().sum()))
        if key not in self._transition_cache:
            self._transition_cache[key] = _support_transitions(percepts, self)
        return self._transition_cache[key]

    def index_of_world(self, world: int) -> int:
        """Support index of the certain belief in ``world`` (a grid corner).

        :param world: an int.
        """
        target = torch.nn.functional.one_hot(torch.tensor(world), self.grid.num_worlds).double()
        hits = ((self.points - target).abs().amax(-1) < 1e-12).nonzero()
        return int(hits[-1])

    def locate(self, beliefs: torch.Tensor, tol: float = 1e-9) -> torch.Tensor:
        """A distribution over support points for each belief: a point of the support gets all
        the mass, any other belief is spread over its grid vertices.

        :param beliefs: (..., W).
        :param tol: how close a belief must be to a support point to be it.
        :returns: (..., len(self)).
        """
        b = beliefs.double()
        diff = (b[..., None, :] - self.points).abs().amax(-1)
        exact = diff < tol
        first = torch.where(exact.any(-1), exact.double().argmax(-1), -1)
        vertex, weight = self.grid.barycentric(b)
        spread = torch.zeros(b.shape[:-1] + (len(self),), dtype=torch.float64)
        spread.scatter_add_(-1, vertex + self.n_initial, weight)
        onehot = torch.nn.functional.one_hot(first.clamp(min=0), len(self)).double()
        return torch.where((first >= 0)[..., None], onehot, spread)


class GridBeliefAgent:
    """An agent in layout ``layout`` of a planned grid POMDP (module docstring): an
    :class:`~ppl_ige.protocols.Agent`, as the food carts' agent is.

    :param plan: the :class:`BeliefPlan`.
    :param layout: which of its L layouts.
    :param desire: long tensor of desire indices (any batch shape).
    :param support: the :class:`BeliefSupport` its belief ranges over.
    :param beta: softmax inverse temperature of the action model (> 0): a number, or a 1-D
        tensor of K values, which puts a leading batch dimension K on ``policy`` (a sweep over
        betas sharing one interpolation of Q).
    """

    def __init__(self, plan: BeliefPlan, layout: int, desire, support: BeliefSupport, beta):
        beta = torch.as_tensor(beta, dtype=torch.float64)
        if beta.dim() > 1 or not bool((beta > 0).all()):
            raise ValueError(f"beta must be > 0 (a number or a 1-D tensor), got {beta.tolist()}")
        self.plan = plan
        self.layout = int(layout)
        self.desire = torch.as_tensor(desire, dtype=torch.long)
        self.support = support
        self.beta = beta
        self._transitions = support.transitions(plan.percepts[self.layout])
        self._observed_action = _observed_action_table(plan.next_cell[self.layout], plan.stay_action)

    def _q_table(self, belief, state, world):
        """Q at the distinct (cell, world) pairs and beliefs asked for, interpolated on the grid,
        Q_b = Σ_g λ_g(b) Q(g), in one matrix product.

        :returns: (cells (U,), worlds (U,), pair_at, belief_at, table (U, N, A, D)).
        """
        belief = torch.as_tensor(belief, dtype=torch.long)
        cell, world = torch.as_tensor(state, dtype=torch.long), torch.as_tensor(world, dtype=torch.long)
        W = self.support.grid.num_worlds
        pairs, pair_at = torch.unique(cell * W + world, return_inverse=True)
        beliefs, belief_at = torch.unique(belief, return_inverse=True)
        q = self.plan.q_by_cell[self.layout].index_select(0, pairs // W)                # (U, G, A, D)
        weights = self.support.interpolation[beliefs].to(q.dtype)                      # (N, G)
        table = weights @ q.reshape(len(pairs), q.shape[1], -1)
        table = table.reshape(len(pairs), len(beliefs), *q.shape[2:])
        return pairs // W, pairs % W, pair_at, belief_at, table

    def q_values(self, belief, state) -> torch.Tensor:
        """Q at support beliefs in cell ``state``, interpolated on the grid.

        :returns: (batch, A), the action axis last.
        """
        _, _, pair_at, belief_at, table = self._q_table(belief, state, 0)
        return table[pair_at, belief_at, :, self.desire]

    def policy(self, belief, state, world) -> dist.Categorical:
        """Observed-action distribution (labels 0..A-1, no-effect actions read as the stay label).

        The softmax and the folding run on the (cell, belief, action, desire) table before the
        lookup, in the plan's precision; the probabilities come back in float64.

        :param belief: support indices (any batch shape).
        :param state: the cell, an int or a tensor broadcasting with the batch.
        :param world: the true world (what an action looks like depends on it: eating where no
            truck stands looks like staying), an int or a tensor broadcasting with the batch.
        :returns: batch shape = the broadcast batch (with a leading K for K betas), event = A labels.
        """
        cells, worlds, pair_at, belief_at, table = self._q_table(belief, state, world)
        beta = self.beta.reshape(-1, 1, 1, 1, 1).to(table.dtype)
        p = torch.softmax(beta * (table - table.amax(2, keepdim=True)), -2)       # (K, U, N, A, D)
        p = torch.einsum("kunad,uab->kundb", p, self._observed_action[worlds, cells].to(p.dtype))
        p = p[:, pair_at, belief_at, self.desire]                                  # (K, batch, A)
        return _categorical((p[0] if self.beta.dim() == 0 else p).double())

    def percept_distribution(self, state, world) -> dist.Categorical:
        """P(o | cell ``state``, ``world``), batch shape = broadcast(state, world)."""
        return _categorical(self.plan.percepts[self.layout][torch.as_tensor(state),
                                                            torch.as_tensor(world)].double())

    def belief_transition(self, belief, state, world) -> dist.Categorical:
        """The next belief index after perceiving in cell ``state`` in ``world``, the percept summed
        out (module docstring); batch shape = broadcast(belief, state, world)."""
        belief = torch.as_tensor(belief, dtype=torch.long)
        cell, world = torch.as_tensor(state), torch.as_tensor(world)
        return _categorical(self._transitions[cell, world, belief])


class ExactCategorical(dist.Categorical):
    """A categorical made from probabilities whose log-probabilities keep exact zeros exact:
    ``logits = log(probs)`` (log 0 = -inf), where ``Categorical(probs=...)`` would clamp them to
    log(eps). The probabilities are stored as given (normalized over the last axis), so a caller
    that reads ``.probs`` pays for no logarithm or softmax over the whole table."""

    @lazy_property
    def logits(self) -> torch.Tensor:
        return self.probs.log()


def _categorical(probs: torch.Tensor) -> dist.Categorical:
    """An :class:`ExactCategorical` over the last axis of ``probs``."""
    return ExactCategorical(probs=probs)


def _support_transitions(percepts: torch.Tensor, support: BeliefSupport) -> torch.Tensor:
    """P(next belief index | belief index, cell, true world), the percept summed out: (C, W, B, B).

    A percept the agent deems impossible (its belief gives it probability 0) leaves the
    belief unchanged; such beliefs never occur with positive probability.
    """
    p = percepts.double()                                    # (C, W, O)
    b = support.points                                       # (B, W)
    unnorm = b[None, None, :, :] * p.permute(0, 2, 1)[:, :, None, :]   # (C, O, B, W)
    z = unnorm.sum(-1, keepdim=True)
    post = torch.where(z > 0, unnorm / z.clamp(min=1e-300), b)
    where = support.locate(post)                             # (C, O, B, B')
    return torch.einsum("cwo,cobk->cwbk", p, where)


def _observed_action_table(next_cell: torch.Tensor, stay: int) -> torch.Tensor:
    """What each action looks like: one-hot (W, C, A, A), action a from cell c in world w is
    observed as label a, or as ``stay`` when it leaves the agent where it was."""
    W, C, A = next_cell.shape
    label = torch.arange(A).expand(W, C, A).clone()
    label[next_cell == torch.arange(C)[None, :, None]] = stay
    return torch.nn.functional.one_hot(label, A).double()
