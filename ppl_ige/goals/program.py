"""The goal-inference program: a goal, its plan, the EKF score of every observed frame.

With ``x_{t+1} = f(x_t, u_t) + n_t``, ``u_t`` the plan's closed-loop control plus Gaussian
noise, and ``y_t = h(x_t) + m_t`` (:mod:`ppl_ige.distributions`), the extended Kalman filter
factorizes the likelihood into one predictive term per frame (the prediction-error
decomposition), so the program observes one site per frame and every inference handler
reads the posterior after each frame off the same trace (docs/architecture.md, "Sequential
models").
"""

from __future__ import annotations

import pyro
from pyro import poutine

from ppl_ige.distributions import TrajectoryLikelihood
from ppl_ige.protocols import GoalScene, require

__all__ = ["goal_model", "observe_trajectory"]


def observe_trajectory(plan, sensor, noise, observed, name: str, frames: int | None = None):
    """Observe frames of a plan, one site ``f"{name}_{t}"`` per frame, scored by the EKF.

    A lost frame (a NaN row) is masked: it scores 0 and skips the filter's update.

    :param plan: a plan of any batch shape (the goals' enumeration dimensions, particles).
    :param sensor: the observation model (``observe``, ``jacobian``, ``covariance``, ``dim``).
    :param noise: the :class:`~ppl_ige.distributions.MotionNoise` the observer assumes.
    :param observed: (n, m) observed frames so far, n <= ``frames``.
    :param name: the sites' prefix.
    :param frames: the frames a plan spans (default the plan's T+1 states).
    :returns: the :class:`~ppl_ige.distributions.TrajectoryLikelihood` that scored them.
    """
    track = TrajectoryLikelihood(plan, sensor, noise, frames=frames)
    for t, frame in enumerate(track.steps(observed)):
        with poutine.mask(mask=frame.seen):
            pyro.sample(f"{name}_{t}", frame.predictive, obs=frame.y)
    return track


def goal_model(scene, observed):
    """The report's Eq. 1 as a Pyro model, over any :class:`~ppl_ige.protocols.GoalScene`.

    ``goal ~ scene.goal_distribution()``; its plan ``scene.plan(goal)`` (``ige.plan``, so
    ``ige.handlers.cache`` memoizes it); each observed frame scored by the EKF over the plan's
    closed loop (:func:`observe_trajectory`).

    :param observed: (n, m) observed frames (n <= ``scene.frames``; NaN rows: lost).
    :returns: the goal (an index, or the enumerated goals under enumeration).
    """
    require(scene, GoalScene, "goal_model")
    goal = pyro.sample(scene.goal_name, scene.goal_distribution())
    observe_trajectory(scene.plan(goal), scene.sensor, scene.motion_noise, observed,
                       name=scene.observation_name, frames=scene.frames)
    return goal
