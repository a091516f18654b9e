"""Observations for goal inference: synthetic ones from the generative model, and checks of real ones."""

from __future__ import annotations

import numpy as np
import torch

import ppl_ige as ige
from ppl_ige.distributions import as_observations

__all__ = ["synthetic_observations", "observe_rollouts", "check_observations"]


def synthetic_observations(scene, goal: int, seed: int, n: int | None = None, plans=None,
                           return_states: bool = False):
    """Noisy behaviour as the report makes its synthetic data: the plan to ``goal`` rolled out
    closed-loop with Gaussian noise on the controls (``scene.control_noise_std``), then seen
    through the sensor with Gaussian noise of its covariance.

    :param goal: the goal's index.
    :param seed: the random seed (the rollout's and the sensor's noise).
    :param n: the number of independent repetitions (default one, without the leading axis).
    :param plans: the K plans (default: plan ``goal`` alone).
    :returns: observations (frames, m), or (n, frames, m) with ``n``; with ``return_states``
        also the true states (..., frames, nx).
    """
    plan = scene.plan(torch.tensor(goal)) if plans is None else plans[goal]
    return observe_rollouts(scene, plan, seed, n=n, return_states=return_states)


def observe_rollouts(scene, plan, seed: int, n: int | None = None, noise_scale: float = 1.0,
                     return_states: bool = False):
    """Closed-loop rollouts of one goal's ``plan`` with the scene's control noise, seen through
    its sensor with ``noise_scale`` times the sensor's noise: what :func:`synthetic_observations`
    does once it has the plan (for goals a scene cannot index, e.g. a point of a table).

    :returns: as :func:`synthetic_observations`.
    """
    rng = np.random.default_rng(seed)
    X = ige.simulate(scene.body, plan, control_noise=scene.control_noise_std, n=1 if n is None else n,
                     seed=int(rng.integers(2**31)))
    X = np.asarray(X)
    X = X.reshape(-1, *X.shape[-2:]) if n is None else X.reshape(n, *X.shape[-2:])
    if scene.frames is not None:
        X = X[..., : scene.frames, :]
    seen = scene.sensor.observe(torch.as_tensor(X)).numpy()
    std = noise_scale * np.sqrt(np.diag(np.asarray(scene.sensor.covariance, dtype=float)))
    y = seen + std * rng.standard_normal(seen.shape)
    if n is None:
        y, X = y[0], X[0]
    return (y, X) if return_states else y


def check_observations(scene, observed) -> tuple[torch.Tensor, torch.Tensor]:
    """Observed frames checked against a scene: ``(y (n, m), seen (n,))``.

    :raises ValueError: wrong shape, infinite values, more frames than the scene's, or no
        frame seen at all.
    """
    y, seen = as_observations(observed, scene.sensor.dim)
    if scene.frames is not None and y.shape[0] > scene.frames:
        raise ValueError(f"{y.shape[0]} observed frames, more than the scene's {scene.frames}")
    if not bool(seen.any()):
        raise ValueError("no usable frame: every observed frame is lost")
    return y, seen
