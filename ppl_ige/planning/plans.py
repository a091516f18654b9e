"""Plans of several goals made separately and stacked on a leading goal axis.

A planner that plans one goal at a time (e.g. :class:`ppl_ige.planning.local_models.LearnedLocalModels`,
which learns each skill from its own rollouts) gives K plans; :func:`stack_plans` stacks
their arrays so the EKF likelihood (``ppl_ige.distributions.TrajectoryLikelihood``) scores
all K goals at once, and :meth:`StackedPlan.__getitem__` picks goals by index as
:meth:`ppl_ige.planning.plan.Plan.__getitem__` does for a batched plan.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .plan import Plan

__all__ = ["StackedPlan", "stack_plans"]


@dataclass
class StackedPlan:
    """Plans of K goals stacked on a leading axis (``*b`` is the batch shape, ``(K,)`` as stacked).

    The policy of each goal is ``u_t = controls_t + gains_t (x_t - states_t)``. ``batch_shape``,
    ``horizon`` and indexing are :class:`ppl_ige.planning.plan.Plan`'s: ``stacked[index]``
    (an int, slice, array, or integer tensor such as the enumerated goal of a Pyro model)
    is the :class:`StackedPlan` of the goals ``index`` picks, its batch shape the index's
    (``()`` for an int: the arrays of one goal); an ``IndexError`` for more indices than
    batch axes.

    :param states: ``(*b, T+1, nx)`` the nominal states.
    :param controls: ``(*b, T, nu)`` the nominal controls.
    :param gains: ``(*b, T, nu, ndx)`` the feedback gains (tangent space).
    :param A: ``(*b, T, ndx, ndx)`` the dynamics' state Jacobians along the nominal.
    :param B: ``(*b, T, ndx, nu)`` the dynamics' control Jacobians.
    """

    states: np.ndarray
    controls: np.ndarray
    gains: np.ndarray
    A: np.ndarray
    B: np.ndarray

    _ARRAYS = ("states", "controls", "gains", "A", "B")
    _OPTIONAL = ()

    batch_shape = Plan.batch_shape
    horizon = Plan.horizon
    __getitem__ = Plan.__getitem__


def stack_plans(plans) -> StackedPlan:
    """Stack plans with equal horizons into a :class:`StackedPlan`.

    :param plans: K plans, any objects with ``states, controls, gains, A, B`` arrays.
    :returns: the stacked plan, batch shape ``(K,)``.
    """
    return StackedPlan(*(np.stack([np.asarray(getattr(p, k)) for p in plans]) for k in StackedPlan._ARRAYS))
