"""Belief-space value iteration on a simplex grid (Lovejoy 1991; Baker et al. 2017).

The POMDPs here have a fully observed cell ``c``, a hidden world ``w`` fixed for the
episode, deterministic moves ``c' = next_cell[w, c, a]`` (the world may matter, e.g. eating
succeeds only where a truck stands) and a percept ``o ~ P(o | c', w)`` on arrival. After action
``a`` the agent observes where it landed and what it perceived, so its belief becomes

    b'(w) ∝ b(w) 1[next_cell[w, c, a] = c'] P(o | c', w),   with probability
    P(c', o | b, c, a) = Σ_w b(w) 1[next_cell[w, c, a] = c'] P(o | c', w).

The value function lives on the grid points g of a :class:`~ppl_ige.planning.belief_grid.BeliefGrid`;
a successor belief off the grid is spread over its Freudenthal vertices with barycentric
weights λ, so the belief MDP over (grid point, cell) has transitions

    T((g', c') | (g, c), a) = Σ_o P(c', o | b_g, c, a) λ_{g'}(b'),

and value iteration from V_0 = 0 (V_n = max_a Q_n: the agent plans deterministically)

    Q_{n+1}(g, c, a) = Σ_w b_g(w) r(c, w, a) + γ Σ_{g', c'} T((g', c') | (g, c), a) V_n(g', c').

Everything is batched: leading dimension L (layouts, each its own POMDP) in the
transitions, and any number of reward functions D (desires) solved at once with one
sparse-dense matrix product per iteration.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import scipy.sparse
import torch

from ..deprecation import renamed
from .belief_grid import BeliefGrid

__all__ = ["GridPOMDP", "BeliefTransitions", "belief_transitions", "belief_rewards",
           "belief_grid_value_iteration"]


@dataclass(frozen=True)
class GridPOMDP:
    """L grid POMDPs with deterministic moves and a static hidden world; each layout is a
    :class:`~ppl_ige.protocols.POMDP` (the interface the food trucks' and the food carts' POMDPs
    both implement: ``num_states``, ``num_actions``, ``num_worlds``, ``num_percepts``,
    ``next_state`` (L, S, A, W), ``percept_probs`` (L, S, W, O); the cells are its states).

    :param next_cell: (L, W, C, A) long, the cell reached by action a from cell c in world w.
    :param percepts: (L, C, W, O) P(percept o | arriving in cell c, world w); rows sum to 1.
    """

    next_cell: torch.Tensor
    percepts: torch.Tensor

    def __post_init__(self):
        L, W, C, A = self.next_cell.shape
        if self.percepts.shape[:3] != (L, C, W):
            raise ValueError(f"percepts must be (L, C, W, O) = ({L}, {C}, {W}, O), "
                             f"got {tuple(self.percepts.shape)}")

    @property
    def shape(self):
        """(L, W, C, A, O)."""
        return tuple(self.next_cell.shape) + (self.percepts.shape[-1],)

    @property
    def num_layouts(self) -> int:
        """L."""
        return self.next_cell.shape[0]

    @property
    def num_states(self) -> int:
        """S = C, the observed states (cells)."""
        return self.next_cell.shape[2]

    @property
    def num_actions(self) -> int:
        return self.next_cell.shape[3]

    @property
    def num_worlds(self) -> int:
        return self.next_cell.shape[1]

    @property
    def num_percepts(self) -> int:
        return self.percepts.shape[-1]

    @property
    def next_state(self) -> torch.Tensor:
        """(L, S, A, W) long: the interface's layout of :attr:`next_cell`."""
        return self.next_cell.permute(0, 2, 3, 1)

    @property
    def percept_probs(self) -> torch.Tensor:
        """(L, S, W, O): P(o | arriving in s, world w), :attr:`percepts`."""
        return self.percepts

    @classmethod
    def from_pomdp(cls, pomdp) -> "GridPOMDP":
        """The one-layout grid POMDP of any :class:`~ppl_ige.protocols.POMDP` (e.g. a
        :class:`~ppl_ige.planning.reachable_beliefs.DeterministicPOMDP`), so that belief-grid
        value iteration solves it too.

        :param pomdp: ``next_state`` (S, A, W), ``percept_probs`` (S, W, O).
        """
        next_state = torch.as_tensor(pomdp.next_state).long()
        if next_state.dim() != 3:
            raise ValueError(f"from_pomdp: next_state must be (S, A, W), got {tuple(next_state.shape)}")
        return cls(next_state.permute(2, 0, 1)[None].contiguous(),
                   torch.as_tensor(pomdp.percept_probs, dtype=torch.float64)[None])


@dataclass(frozen=True)
class BeliefTransitions:
    """The belief MDP's transition matrix over states s = g * C + c of each layout.

    :param matrix: sparse CSR, (L * S * A, L * S): row ((l * S + s) * A + a), column (l * S + s').
    :param num_layouts: L.
    :param num_points: G, the belief grid's points.
    :param num_cells: C (S = G * C).
    :param num_actions: A.

    ``n_layouts``, ``n_points``, ``n_cells``, ``n_actions``, ``n_states``: the old names, deprecated.
    """

    matrix: torch.Tensor
    num_layouts: int
    num_points: int
    num_cells: int
    num_actions: int
    n_layouts = renamed("num_layouts")
    n_points = renamed("num_points")
    n_cells = renamed("num_cells")
    n_actions = renamed("num_actions")
    n_states = renamed("num_states")

    @property
    def num_states(self) -> int:
        """S = G * C, the belief MDP's states (grid point, cell) of each layout."""
        return self.num_points * self.num_cells

    def dense(self) -> torch.Tensor:
        """(L, G, C, A, L, G, C) dense transition probabilities (for tests on small problems)."""
        L, G, C, A = self.num_layouts, self.num_points, self.num_cells, self.num_actions
        return self.matrix.to_dense().reshape(L, G, C, A, L, G, C)


def belief_transitions(pomdp: GridPOMDP, grid: BeliefGrid) -> BeliefTransitions:
    """The grid belief MDP's transitions (module docstring), for every layout at once.

    :param pomdp: L POMDPs over W worlds.
    :param grid: a belief grid over the same W worlds.
    :returns: the sparse transitions over (grid point, cell) of every layout.
    """
    next_cell = pomdp.next_cell.long()
    percepts = pomdp.percepts.double()
    L, W, C, A, O = pomdp.shape
    if grid.num_worlds != W:
        raise ValueError(f"grid has {grid.num_worlds} worlds, the POMDP {W}")
    b = grid.points                                                     # (G, W)
    G = b.shape[0]
    landing = next_cell.permute(0, 2, 3, 1)                             # (L, C, A, J): c'_j
    same = landing[..., :, None] == next_cell.permute(0, 2, 3, 1)[..., None, :]   # (L, C, A, J, W)
    first = torch.ones(L, C, A, W, dtype=torch.bool)
    for j in range(1, W):
        first[..., j] = ~same[..., :j, j].any(-1)
    p_obs = percepts[torch.arange(L)[:, None, None, None], landing]     # (L, C, A, J, W, O)
    unnorm = (b[None, :, None, None, None, :, None] * same[:, None, ..., None]
              * p_obs[:, None])                                         # (L, G, C, A, J, W, O)
    unnorm = unnorm * first[:, None, ..., None, None]
    prob = unnorm.sum(-2)                                               # (L, G, C, A, J, O)
    post = unnorm / prob.clamp(min=1e-300)[..., None, :]
    post = post.movedim(-2, -1)                                         # (L, G, C, A, J, O, W)
    live = prob > 0
    S = G * C
    l_idx, g_idx, c_idx, a_idx, j_idx, _ = live.nonzero(as_tuple=True)
    uniq, inverse = torch.unique(post[live], dim=0, return_inverse=True)
    vertex, lam = grid.barycentric(uniq)                                # (U, W) each
    vertex, lam = vertex[inverse], lam[inverse]                         # (N, W)
    rows = ((l_idx * S + g_idx * C + c_idx) * A + a_idx)[:, None].expand(vertex.shape)
    cols = (l_idx * S)[:, None] + vertex * C + landing[l_idx, c_idx, a_idx, j_idx][:, None]
    vals = prob[live][:, None] * lam
    keep = vals > 0
    coo = torch.sparse_coo_tensor(torch.stack([rows[keep], cols[keep]]), vals[keep],
                                  size=(L * S * A, L * S), check_invariants=True).coalesce()
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="Sparse CSR tensor support is in beta")
        csr = coo.to_sparse_csr()
    return BeliefTransitions(csr, L, G, C, A)


def belief_rewards(reward: torch.Tensor, grid: BeliefGrid) -> torch.Tensor:
    """Expected reward at each grid belief: R(l, d, g, c, a) = Σ_w b_g(w) r(l, d, c, w, a).

    :param reward: (L, D, C, W, A).
    :param grid: the belief grid (G points).
    :returns: (L, D, G, C, A).
    """
    return torch.einsum("gw,ldcwa->ldgca", grid.points.to(reward.dtype), reward)


def belief_grid_value_iteration(transitions: BeliefTransitions, rewards: torch.Tensor, *, discount: float,
                                iterations: int, dtype=torch.float32) -> torch.Tensor:
    """Q values of the grid belief MDP after ``iterations`` sweeps from V = 0 (module docstring;
    Lovejoy 1991's fixed-grid approximation, as Baker et al. 2017 solved Experiment 1).

    :param transitions: the belief MDP's transitions (:func:`belief_transitions`).
    :param rewards: (L, D, G, C, A) expected rewards (:func:`belief_rewards`).
    :param discount: γ.
    :param iterations: the number of sweeps n (a fixed number, as the authors ran, not a tolerance).
    :param dtype: the precision of the sweeps (``torch.float32`` or ``torch.float64``).
    :returns: Q, (L, D, G, C, A), the action axis last: Q_n with n = ``iterations``
        (V_{n-1} = max_a Q_{n-1}).
    """
    L, D, G, C, A = rewards.shape
    t = transitions
    expected = (t.num_layouts, t.num_points, t.num_cells, t.num_actions)
    if (L, G, C, A) != expected:
        raise ValueError(f"rewards shape {tuple(rewards.shape)} does not match the transitions' "
                         f"(L, G, C, A) = {expected}")
    if iterations < 1:
        raise ValueError("belief_grid_value_iteration needs at least one iteration")
    P = _scipy_csr(transitions.matrix, dtype)
    R = rewards.to(dtype).permute(0, 2, 3, 4, 1).reshape(L * G * C * A, D).numpy()
    V = np.zeros((L * G * C, D), dtype=R.dtype)
    Q = np.empty_like(R)
    for _ in range(iterations):
        np.multiply(P @ V, discount, out=Q)
        Q += R
        V = Q.reshape(L * G * C, A, D).max(1)
    return torch.from_numpy(Q).view(L, G, C, A, D).permute(0, 4, 1, 2, 3)


def _scipy_csr(matrix: torch.Tensor, dtype):
    """The torch CSR matrix as scipy's (whose sparse-dense product is the faster on CPU)."""
    np_dtype = np.float64 if dtype == torch.float64 else np.float32
    return scipy.sparse.csr_matrix(
        (matrix.values().numpy().astype(np_dtype), matrix.col_indices().numpy(),
         matrix.crow_indices().numpy()),
        shape=tuple(matrix.shape))
