"""A locally optimal closed-loop plan, as iLQG returns it and the EKF likelihood reads it."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

__all__ = ["Plan"]


@dataclass
class Plan:
    """A locally optimal closed-loop plan of horizon T, batched over goals.

    The policy is ``u_t = controls_t + gains_t (x_t - states_t)`` (Todorov & Li 2005).
    Arrays are numpy float64; ``*b`` is the task's batch shape.

    :param states: (*b, T+1, nx) nominal states x_0 .. x_T.
    :param controls: (*b, T, nu) nominal controls.
    :param gains: (*b, T, nu, nx) feedback gains ``K_t``.
    :param A: (*b, T, nx, nx) ``∂f/∂x`` around the nominal.
    :param B: (*b, T, nx, nu) ``∂f/∂u`` around the nominal.
    :param cost: (*b,) the task's cost of the nominal.
    :param iterations: (*b,) int, iLQG iterations.
    :param converged: (*b,) bool.
    :param final_error: (*b,) the task's error at x_T (metres).
    :param dt: seconds per control step.
    :param timing: seconds spent per phase (not part of the cache key or equality).
    """

    states: np.ndarray
    controls: np.ndarray
    gains: np.ndarray
    A: np.ndarray
    B: np.ndarray
    cost: np.ndarray
    iterations: np.ndarray
    converged: np.ndarray
    final_error: np.ndarray
    dt: float
    timing: dict = field(default_factory=dict, compare=False, repr=False)

    _ARRAYS = ("states", "controls", "gains", "A", "B", "cost", "iterations", "converged", "final_error")

    @property
    def batch_shape(self) -> tuple:
        """The goals' batch shape ``*b``."""
        return self.controls.shape[:-2]

    @property
    def horizon(self) -> int:
        """T, the number of control steps."""
        return self.controls.shape[-2]

    def __getitem__(self, index) -> "Plan":
        """:returns: the plan of a sub-batch of goals (numpy indexing over the batch dims)."""
        if not self.batch_shape:
            raise IndexError("this plan has no batch dimensions to index")
        index = index if isinstance(index, tuple) else (index,)
        if len(index) > len(self.batch_shape):
            raise IndexError(f"too many indices for a plan with batch shape {self.batch_shape}")
        return dataclasses.replace(self, **{k: getattr(self, k)[index] for k in self._ARRAYS})

    def cache_key(self):
        """:returns: the plan's content (every array and ``dt``), for :func:`ppl_ige.handlers.fingerprint`."""
        return ("Plan", self.dt) + tuple(np.ascontiguousarray(getattr(self, k)) for k in self._ARRAYS)
