"""A model's predictions as a smooth function of log beta, for samplers that ask for any beta.

:class:`BetaTable` evaluates an exact predictor (:class:`~.trucks_predictions.TruckPredictor`,
:class:`~.carts_predictions.CartPredictor`) and its exact slopes once, at G nodes equally
spaced in x = log β, and interpolates between them by cubic Hermite polynomials (values and
first derivatives matched at the nodes, so the error is O(h^4) in the spacing h; the tests hold
it to the exact predictor between nodes). One evaluation at any K betas is a gather and a few
products, differentiable in x, which is what NUTS and SVI need: thousands of gradients.

Past the end nodes x_0 and x_{G-1} the table continues with a continuous slope (C^1: no kink in
the potential's gradient for a sampler to meet; holding the end values, as an earlier version
did, made the slope jump to 0 at beta 0.1, where one subject's posterior lay):

    x < x_0:      f(x) = f_0 + s_0 (e^{x - x_0} - 1),
    x > x_{G-1}:  f(x) = f_{G-1} + s_{G-1} (1 - e^{-(x - x_{G-1})}),

with f and s = df/dx the end node's values and slopes. Below, this is the predictions' own
form as beta -> 0 (f = f(0) + g β + O(β^2), so s = β g + O(β^2) and f_0 - s_0 = f(0) + O(β_0^2));
on Experiment 1 at β_0 = 0.001 it is within 1e-3 of the exact predictions down to beta 0 (at
β_0 = 0.01 it was 0.06 off). Above 40 the continuation is smooth but not exact (the predictions
still move a little there as near-ties between moves resolve); people's betas lie far below.

:class:`FixedPredictions` is a model without beta (the authors' motion heuristic) in the same
interface.
"""

from __future__ import annotations

import math

import torch

__all__ = ["BetaTable", "FixedPredictions", "BETA_RANGE", "NODES", "reaches_ends"]

BETA_RANGE = (0.001, 40.0)
"""Betas the tables' nodes cover: from nearly random moves (where the predictions are linear
in beta) to nearly a hard max. The lower end was 0.1 until the Experiment 1 NUTS diagnostics
(issue 28) showed a subject's posterior straddling it."""
NODES = 43
"""Nodes of a table over :data:`BETA_RANGE` (spacing 0.252 in log beta, as the earlier 25 nodes
over 0.1..40)."""


def reaches_ends(interval, beta_range) -> tuple[bool, bool]:
    """(low end, high end): whether a beta interval ``(lo, hi)`` reaches the first or the last
    node of a table over ``beta_range`` (those nodes take every beta beyond them)."""
    (lo, hi), (bottom, top) = interval, beta_range
    return lo <= bottom * (1 + 1e-9), hi >= top * (1 - 1e-9)


class BetaTable:
    """Cubic Hermite interpolation of a predictor's outputs in log beta.

    :param predictor: has ``quantities``, ``n_options`` and ``predict_with_slopes(betas)``.
    :param beta_range: (lo, hi) betas of the first and last node.
    :param nodes: G, the number of nodes.
    """

    def __init__(self, predictor, beta_range: tuple = BETA_RANGE, nodes: int = NODES):
        lo, hi = (float(b) for b in beta_range)
        if not (0 < lo < hi and math.isfinite(hi)) or nodes < 2:
            raise ValueError(f"a table needs 0 < lo < hi and at least 2 nodes, got {beta_range}, {nodes}")
        self.quantities = tuple(predictor.quantities)
        self.n_options = dict(predictor.n_options)
        self.n_scenarios = predictor.n_scenarios
        self.x = torch.linspace(math.log(lo), math.log(hi), nodes, dtype=torch.float64)
        self.h = float(self.x[1] - self.x[0])
        values, slopes = predictor.predict_with_slopes(self.x.exp())
        self.values = self.flatten(values)                                  # (G, C)
        self.slopes = self.flatten(slopes) * self.x.exp()[:, None]          # d/dx = β d/dβ
        self.uses_beta = True

    @property
    def range(self) -> tuple[float, float]:
        """(lo, hi): the betas between which the table interpolates."""
        return float(self.x[0].exp()), float(self.x[-1].exp())

    def flatten(self, by_quantity: dict) -> torch.Tensor:
        """quantity -> (K, S, O) as (K, C), columns ordered (quantity, scenario, option)."""
        return torch.cat([by_quantity[q].reshape(by_quantity[q].shape[0], -1) for q in self.quantities], 1)

    @property
    def columns(self) -> list[tuple[str, int, int]]:
        """(quantity, scenario position, option) of each column."""
        return [(q, s, o) for q in self.quantities for s in range(self.n_scenarios)
                for o in range(self.n_options[q])]

    def __call__(self, log_beta: torch.Tensor) -> torch.Tensor:
        """Predictions at ``log_beta`` (any shape (...,)), (..., C); differentiable in log beta,
        with a continuous slope everywhere (past the nodes: the module docstring's continuation)."""
        lo, hi = float(self.x[0]), float(self.x[-1])
        x = log_beta.clamp(lo, hi)
        u = (x - self.x[0]) / self.h
        i = u.detach().floor().clamp(0, len(self.x) - 2).long()
        t = (u - i)[..., None]
        f0, f1 = self.values[i], self.values[i + 1]
        s0, s1 = self.slopes[i] * self.h, self.slopes[i + 1] * self.h
        t2, t3 = t * t, t * t * t
        inside = ((2 * t3 - 3 * t2 + 1) * f0 + (t3 - 2 * t2 + t) * s0 + (3 * t2 - 2 * t3) * f1
                  + (t3 - t2) * s1)
        zero = torch.zeros_like(log_beta)
        below = torch.where(log_beta < lo, log_beta - lo, zero)[..., None]           # <= 0
        above = torch.where(log_beta > hi, log_beta - hi, zero)[..., None]           # >= 0
        return inside + self.slopes[0] * torch.expm1(below) - self.slopes[-1] * torch.expm1(-above)


class FixedPredictions:
    """Predictions that do not depend on beta, in :class:`BetaTable`'s interface.

    :param by_quantity: quantity -> (S, O) predictions.
    """

    def __init__(self, by_quantity: dict):
        self.quantities = tuple(by_quantity)
        self.n_options = {q: int(v.shape[-1]) for q, v in by_quantity.items()}
        self.n_scenarios = int(next(iter(by_quantity.values())).shape[0])
        self.values = torch.cat([torch.as_tensor(by_quantity[q], dtype=torch.float64).reshape(1, -1)
                                 for q in self.quantities], 1)
        self.uses_beta = False

    @property
    def range(self) -> None:
        return None

    def __call__(self, log_beta: torch.Tensor) -> torch.Tensor:
        return self.values[0].expand(log_beta.shape + self.values.shape[1:])
