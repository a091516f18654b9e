"""What a scene of discrete goals provides beyond its data: the prior as a distribution, and plans.

A scene satisfies :class:`ppl_ige.protocols.GoalScene`. Most scenes have finitely many
goals with prior probabilities; :class:`DiscreteGoals` turns those into the prior
distribution and plans a goal (or an enumerated batch of goals) with ``ige.plan``.
"""

from __future__ import annotations

import pyro.distributions as dist
import torch

import ppl_ige as ige

__all__ = ["DiscreteGoals"]


class DiscreteGoals:
    """Mixin for a scene with K goals: ``goal_distribution``, ``n_goals`` and ``plan``.

    The class provides ``goal_probs`` (K,) (float64, summing to 1), ``body`` and
    ``task(goal)``; it may override ``plan_options`` (extra keywords of ``ige.plan``, e.g. a
    warm start or a start state) and the site names ``goal_name`` and ``observation_name``.
    """

    goal_name = "goal"
    """The name of the goal's sample site."""
    observation_name = "y"
    """The prefix of the observed sites: frame t is ``f"{observation_name}_{t}"``."""

    @property
    def plan_options(self) -> dict:
        """Keywords passed to ``ige.plan`` with the body and the task (default none)."""
        return {}

    @property
    def n_goals(self) -> int:
        """K, the number of goals."""
        return int(self.goal_probs.shape[-1])

    def goal_distribution(self) -> dist.Categorical:
        """The prior over goals, ``Categorical(logits=log p)``: a zero prior stays exactly zero
        (``probs=`` would clamp it to about e^-36, which strong evidence can overturn)."""
        return dist.Categorical(logits=torch.as_tensor(self.goal_probs, dtype=torch.float64).log())

    def plan(self, goal):
        """``ige.plan`` of the task for ``goal`` (an index tensor of any shape): a plan with that
        batch shape."""
        return ige.plan(self.body, self.task(goal), **self.plan_options)
