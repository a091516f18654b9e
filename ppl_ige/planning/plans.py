"""Plans of several goals made separately and stacked on a leading goal axis.

A planner that plans one goal at a time (e.g. :class:`ppl_ige.planning.local_models.LearnedLocalModels`,
which learns each skill from its own rollouts) gives K plans; :func:`stack_plans` stacks
their arrays so the EKF likelihood (``ppl_ige.distributions.TrajectoryLikelihood``) scores
all K goals at once, and :meth:`StackedPlan.__getitem__` picks goals by index as
:meth:`ppl_ige.planning.ilqg.Plan.__getitem__` does for a batched plan.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

__all__ = ["StackedPlan", "stack_plans"]


@dataclass
class StackedPlan:
    """Plans of K goals stacked on a leading axis (``*b`` is the batch shape, ``(K,)`` as stacked).

    The policy of each goal is ``u_t = controls_t + gains_t (x_t - states_t)``.

    :param states: (*b, T+1, nx) the nominal states.
    :param controls: (*b, T, nu) the nominal controls.
    :param gains: (*b, T, nu, nx) the feedback gains.
    :param A: (*b, T, nx, nx) the dynamics' state Jacobians along the nominal.
    :param B: (*b, T, nx, nu) the dynamics' control Jacobians.
    """

    states: np.ndarray
    controls: np.ndarray
    gains: np.ndarray
    A: np.ndarray
    B: np.ndarray

    _ARRAYS = ("states", "controls", "gains", "A", "B")

    @property
    def batch_shape(self) -> tuple:
        """The goal axes: ``(K,)`` as stacked, the index's shape after indexing."""
        return self.controls.shape[:-2]

    @property
    def horizon(self) -> int:
        """T, the number of control steps."""
        return self.controls.shape[-2]

    def __getitem__(self, index) -> "StackedPlan":
        """The plans of the goals ``index`` picks (numpy indexing over the batch axes).

        :param index: an int, slice, array or integer tensor of goal indices, e.g. the
            enumerated goal of a Pyro model (a tensor of any shape).
        :returns: a :class:`StackedPlan` whose batch shape is the index's; for an int, the
            arrays of that one goal (batch shape ``()``).
        :raises IndexError: if there are more indices than batch axes.
        """
        if not self.batch_shape:
            raise IndexError("this plan has no batch dimensions to index")
        index = index if isinstance(index, tuple) else (index,)
        if len(index) > len(self.batch_shape):
            raise IndexError(f"too many indices for a plan with batch shape {self.batch_shape}")
        index = tuple(np.asarray(i) if hasattr(i, "numpy") else i for i in index)
        return dataclasses.replace(self, **{k: getattr(self, k)[index] for k in self._ARRAYS})


def stack_plans(plans) -> StackedPlan:
    """Stack plans with equal horizons into a :class:`StackedPlan`.

    :param plans: K plans, any objects with ``states, controls, gains, A, B`` arrays.
    :returns: the stacked plan, batch shape ``(K,)``.
    """
    return StackedPlan(*(np.stack([np.asarray(getattr(p, k)) for p in plans]) for k in StackedPlan._ARRAYS))
