"""Reading a goal posterior: every goal's plan, the posterior after every frame, and summaries."""

from __future__ import annotations

import numpy as np
import torch

from ppl_ige.distributions import TrajectoryLikelihood
from ppl_ige.inference import enumerate_posterior

from .program import goal_model

__all__ = ["plan_all_goals", "enumerated_posterior", "online_posterior", "settling_frame", "entropy"]


def plan_all_goals(scene):
    """The plans to all K goals of a scene, one batched ``scene.plan`` call (what enumeration asks for)."""
    return scene.plan(torch.arange(scene.n_goals))


def enumerated_posterior(scene, observed) -> torch.Tensor:
    """``P(goal | frames 0..t)`` for every observed frame t, by ``ppl_ige.inference.enumerate_posterior``
    of :func:`~ppl_ige.goals.goal_model`, shape (n, K)."""
    post = enumerate_posterior(goal_model, scene, observed, max_plate_nesting=0)
    return post.step_probs(scene.goal_name)


def online_posterior(scene, observed, plans=None) -> torch.Tensor:
    """The same posterior as :func:`enumerated_posterior` by the fast path, shape (n, K).

    One EKF pass over the K plans gives every frame's predictive log-likelihood
    ``log p(y_t | y_{0:t-1}, g)``; the posterior after frame t is
    ``softmax_g(log P(g) + Σ_{s<=t} log p(y_s | y_{0:s-1}, g))``.

    :param plans: the K plans (default :func:`plan_all_goals`).
    """
    plans = plan_all_goals(scene) if plans is None else plans
    track = TrajectoryLikelihood(plans, scene.sensor, scene.motion_noise, frames=scene.frames)
    ll = track.log_likelihoods(observed)                                         # (K, n)
    log_prior = scene.goal_distribution().logits
    return torch.softmax(log_prior[:, None] + ll.cumsum(-1), 0).T


def settling_frame(probs, true_goal: int) -> int:
    """The first frame from which ``true_goal`` stays the MAP to the end; ``len(probs)`` if it never does.

    :param probs: (n, K) posteriors after each frame.
    """
    probs = np.asarray(probs)
    wrong = np.nonzero(probs.argmax(-1) != true_goal)[0]
    return 0 if len(wrong) == 0 else int(wrong[-1]) + 1


def entropy(probs) -> np.ndarray:
    """Shannon entropy (nats) of each row of ``probs`` (..., K), ``-Σ_k p_k log p_k``."""
    p = np.asarray(probs, dtype=float)
    return np.maximum(-np.sum(np.where(p > 0, p * np.log(np.where(p > 0, p, 1.0)), 0.0), -1), 0.0)
