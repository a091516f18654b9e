"""Optimal control with learned local models (Kumar, Todorov & Levine 2016; Levine & Abbeel 2014).

A planner for bodies whose dynamics the agent does not know, in four parts:

* :mod:`.mixture`: the Gaussian mixture (EM from k-means++ centres) over pooled
  transitions that supplies the dynamics prior;
* :mod:`.dynamics`: per-step linear-Gaussian dynamics ``x_{t+1} ~ N(F_t [x_t; u_t] + f_t, S_t)``
  fitted under the mixture's normal-inverse-Wishart prior;
* :mod:`.lqg`: the linear-Gaussian controller, its trajectory distribution, and the
  KL-bounded LQG step with its adaptive step size;
* :mod:`.learner`: the learning loop, :class:`LearnedLocalModels` (the planner object behind
  ``ppl_ige.plan``) and the :class:`LocalModelsPlan` it returns.
"""

from .dynamics import LinearGaussianDynamics, fit_dynamics, niw_posterior
from .learner import IterationRecord, LearnedLocalModels, LocalModelsPlan, rollouts
from .lqg import (
    LinearGaussianController,
    NotPositiveDefinite,
    adapted_step_multiplier,
    expected_cost,
    kl_constrained_update,
    lqg_backward,
    step_multiplier,
    trajectory_distribution,
    trajectory_kl,
)
from .mixture import GaussianMixture, fit_gaussian_mixture, kmeans_pp

__all__ = [
    "GaussianMixture",
    "fit_gaussian_mixture",
    "kmeans_pp",
    "LinearGaussianDynamics",
    "niw_posterior",
    "fit_dynamics",
    "LinearGaussianController",
    "trajectory_distribution",
    "expected_cost",
    "trajectory_kl",
    "NotPositiveDefinite",
    "lqg_backward",
    "kl_constrained_update",
    "step_multiplier",
    "adapted_step_multiplier",
    "IterationRecord",
    "LocalModelsPlan",
    "rollouts",
    "LearnedLocalModels",
]
