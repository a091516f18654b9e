"""A locally optimal closed-loop plan, as iLQG returns it and the EKF likelihood reads it."""

from __future__ import annotations

import dataclasses
import warnings
from dataclasses import dataclass, field

import numpy as np

__all__ = ["Plan", "warn_unfinished_goals"]


@dataclass
class Plan:
    """A locally optimal closed-loop plan of horizon T, batched over goals.

    The policy is ``u_t = controls_t + gains_t (x_t - states_t)`` (Todorov & Li 2005).
    Arrays are numpy float64; ``*b`` is the task's batch shape.

    :param states: ``(*b, T+1, nx)`` nominal states x_0 .. x_T.
    :param controls: ``(*b, T, nu)`` nominal controls.
    :param gains: ``(*b, T, nu, ndx)`` feedback gains ``K_t`` on the tangent-space deviation
        ``x_t ⊖ states_t`` (``ndx = 2 nv + na``; ``= nx`` for hinges and slides).
    :param A: ``(*b, T, ndx, ndx)`` ``∂f/∂x`` around the nominal (tangent space).
    :param B: ``(*b, T, ndx, nu)`` ``∂f/∂u`` around the nominal.
    :param cost: ``(*b,)`` the task's cost of the nominal.
    :param iterations: ``(*b,)`` int, iLQG iterations.
    :param converged: ``(*b,)`` bool: the iterations converged and the goal was reached.
    :param final_error: ``(*b,)`` the task's error at x_T (metres).
    :param dt: seconds per control step.
    :param reached: ``(*b,)`` bool: ``final_error`` within the task's tolerance (all True for a
        task without one); None where the planner does not say.
    :param out_of_reach: ``(*b,)`` metres by which the goal lies beyond anything the body can
        reach (0 within reach); None where the planner does not say.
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
    reached: np.ndarray | None = None
    out_of_reach: np.ndarray | None = None
    timing: dict = field(default_factory=dict, compare=False, repr=False)

    _ARRAYS = ("states", "controls", "gains", "A", "B", "cost", "iterations", "converged", "final_error")
    _OPTIONAL = ("reached", "out_of_reach")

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
        parts = {k: getattr(self, k)[index] for k in self._ARRAYS}
        parts.update({k: getattr(self, k)[index] for k in self._OPTIONAL if getattr(self, k) is not None})
        return dataclasses.replace(self, **parts)

    def cache_key(self):
        """:returns: the plan's content (every array and ``dt``), for :func:`ppl_ige.handlers.fingerprint`."""
        key = ("Plan", self.dt) + tuple(np.ascontiguousarray(getattr(self, k)) for k in self._ARRAYS)
        optional = (getattr(self, k) for k in self._OPTIONAL)
        return key + tuple(np.ascontiguousarray(a) for a in optional if a is not None)


def warn_unfinished_goals(N, conv, reached, far, err, tolerance):
    """RuntimeWarnings naming the goals of a batch of N that are out of reach, not reached, or not
    converged (``conv``, ``reached`` (N,) bool; ``far``, ``err`` (N,) metres; ``tolerance`` metres).
    Their stack level points at the caller of the planner."""
    cm = lambda a: [round(float(v) * 100, 2) for v in a[:8]]
    gone = np.flatnonzero(far > 0)
    if len(gone):
        warnings.warn(
            f"{len(gone)} of {N} goals are out of reach (flat indices {gone.tolist()[:8]}): "
            f"{cm(far[gone])} cm beyond anything the site reaches within the joints' limits; "
            f"their plans stop {cm(err[gone])} cm short",
            RuntimeWarning,
            stacklevel=3,
        )
    short = np.flatnonzero(~reached & (far == 0))
    if len(short):
        warnings.warn(
            f"iLQG did not reach {len(short)} of {N} goals within {tolerance * 100:g} cm "
            f"(flat indices {short.tolist()[:8]}): final errors {cm(err[short])} cm",
            RuntimeWarning,
            stacklevel=3,
        )
    slow = np.flatnonzero(~conv & reached)
    if len(slow):
        warnings.warn(
            f"iLQG did not converge for {len(slow)} of {N} goals (flat indices {slow.tolist()[:8]}); "
            f"final errors {cm(err[slow])} cm",
            RuntimeWarning,
            stacklevel=3,
        )
