"""A regular grid on the belief simplex with Freudenthal (Kuhn) barycentric interpolation.

The grid of resolution ``k`` over ``n`` worlds holds every belief whose probabilities are
multiples of 1/k: C(k + n - 1, n - 1) points (28 for Baker et al.'s 3 worlds and 7 points
per edge, k = 6). Interpolation follows Lovejoy (1991), "Computationally feasible bounds for
partially observed Markov decision processes": in the coordinates

    x_i = k Σ_{j ≥ i} b_j        (so x_1 = k ≥ x_2 ≥ ... ≥ x_n ≥ 0)

the grid points are the integer vectors, and a belief lies in the Freudenthal simplex with
vertices v_0 = ⌊x⌋, v_i = v_{i-1} + e_{σ(i)}, where σ orders the fractional parts
d = x - ⌊x⌋ decreasingly. Its barycentric weights are

    λ_0 = 1 - d_σ(1),   λ_i = d_σ(i) - d_σ(i+1),   λ_{n-1} = d_σ(n-1),

so a value known at the grid points is interpolated linearly, exactly at grid points, with
at most n non-zero weights.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import torch

from ..deprecation import renamed

__all__ = ["BeliefGrid"]


@dataclass(frozen=True)
class BeliefGrid:
    """The belief grid over ``num_worlds`` worlds with ``resolution + 1`` points per edge
    (``n_worlds``, ``n_points``: the old names, deprecated)."""

    num_worlds: int
    resolution: int
    n_worlds = renamed("num_worlds")
    n_points = renamed("num_points")

    def __post_init__(self):
        if self.num_worlds < 2 or self.resolution < 1:
            raise ValueError(f"BeliefGrid needs num_worlds >= 2 and resolution >= 1, got "
                             f"{self.num_worlds}, {self.resolution}")

    def cache_key(self):
        return ("BeliefGrid", self.num_worlds, self.resolution)

    @property
    def lovejoy_points(self) -> torch.Tensor:
        """(P, n) integer Lovejoy coordinates of the grid points (x_1 = k ≥ x_2 ≥ ... ≥ x_n ≥ 0)."""
        k, n = self.resolution, self.num_worlds
        rows = [(k,) + tail for tail in itertools.product(range(k, -1, -1), repeat=n - 1)
                if all(a >= b for a, b in zip((k,) + tail, tail))]
        return torch.tensor(rows, dtype=torch.long)

    @property
    def points(self) -> torch.Tensor:
        """(P, n) the grid's beliefs, in the order of :attr:`lovejoy_points`."""
        return self._to_belief(self.lovejoy_points.double())

    @property
    def num_points(self) -> int:
        """P, the number of grid points."""
        return self.lovejoy_points.shape[0]

    def _to_belief(self, x: torch.Tensor) -> torch.Tensor:
        nxt = torch.cat([x[..., 1:], torch.zeros_like(x[..., :1])], -1)
        return (x - nxt) / self.resolution

    def _index_table(self) -> torch.Tensor:
        k, n = self.resolution, self.num_worlds
        table = torch.full(((k + 1) ** (n - 1),), -1, dtype=torch.long)
        table[self._radix(self.lovejoy_points)] = torch.arange(self.num_points)
        return table

    def _radix(self, x: torch.Tensor) -> torch.Tensor:
        base = self.resolution + 1
        weights = base ** torch.arange(self.num_worlds - 1, dtype=torch.long)
        return (x[..., 1:] * weights).sum(-1)

    def barycentric(self, beliefs: torch.Tensor, tol: float = 1e-9):
        """Freudenthal vertices and weights of ``beliefs``.

        :param beliefs: (..., n) points of the simplex.
        :returns: ``(index, weight)``, both (..., n): grid-point indices and barycentric
            weights (non-negative, summing to 1; Σ weight · points[index] = belief).
        """
        b = torch.as_tensor(beliefs, dtype=torch.float64)
        if b.shape[-1] != self.num_worlds:
            raise ValueError(f"beliefs must have {self.num_worlds} entries in the last dimension, "
                             f"got shape {tuple(b.shape)}")
        k, n = self.resolution, self.num_worlds
        x = k * b.flip(-1).cumsum(-1).flip(-1)
        x[..., 0] = k
        base = torch.floor(x + tol).clamp(0, k)
        d = (x - base).clamp(min=0.0)
        d[..., 0] = -1.0
        order = torch.sort(-d, dim=-1, stable=True).indices[..., : n - 1]
        d_sorted = torch.gather(d, -1, order)
        vertices = [base]
        for i in range(n - 1):
            step = torch.nn.functional.one_hot(order[..., i], n).to(base.dtype)
            vertices.append(vertices[-1] + step)
        v = torch.stack(vertices, -2).clamp(0, k)
        w = torch.empty(b.shape[:-1] + (n,), dtype=torch.float64)
        w[..., 0] = 1.0 - d_sorted[..., 0]
        for i in range(1, n - 1):
            w[..., i] = d_sorted[..., i - 1] - d_sorted[..., i]
        w[..., n - 1] = d_sorted[..., n - 2]
        w = w.clamp(min=0.0)
        w = w / w.sum(-1, keepdim=True)
        index = self._index_table()[self._radix(v.long())]
        if (index < 0).any():
            if (w[index < 0] > tol).any():
                raise ValueError("barycentric: a belief fell outside the simplex")
            index = index.clamp(min=0)
        return index, w

    def interpolation_matrix(self, beliefs: torch.Tensor) -> torch.Tensor:
        """(N, P) dense weights: row i interpolates a grid function at ``beliefs[i]``."""
        index, w = self.barycentric(torch.as_tensor(beliefs).reshape(-1, self.num_worlds))
        out = torch.zeros(index.shape[0], self.num_points, dtype=torch.float64)
        out.scatter_add_(1, index, w)
        return out
