"""Synthetic movements at a known timing: the assembled hypothesis rolled out with noise."""

from __future__ import annotations

import numpy as np
import torch

import ppl_ige as ige

__all__ = ["timed_observations"]


def timed_observations(
    scene, timed, goal: int, duration_index: int, onset: int, frames: int, seed, return_states: bool = False
):
    """A noisy movement to ``goal`` of the grid's duration ``duration_index`` starting after
    ``onset`` frames at rest, ``frames`` frames long (the hold at its end fills the rest): the
    assembled plan (:meth:`~.plans.TimedPlans.assembled`) rolled out closed-loop with the
    scene's control noise, seen through its sensor with its noise.

    :returns: observations (frames, m); with ``return_states`` also the states (frames, nx).
    """
    if not 0 <= duration_index < timed.grid.n_durations:
        raise ValueError(
            f"timed_observations: duration index {duration_index} is off the grid "
            f"(0..{timed.grid.n_durations - 1})"
        )
    if onset < 0 or frames < 1:
        raise ValueError("timed_observations: needs onset >= 0 and frames >= 1")
    rng = np.random.default_rng(seed)
    plan = timed.assembled(goal, duration_index, onset, frames)
    X = np.asarray(
        ige.simulate(scene.body, plan, control_noise=scene.control_noise_std, seed=int(rng.integers(2**31)))
    )
    seen = scene.sensor.observe(torch.as_tensor(X)).numpy()
    std = np.sqrt(np.diag(np.asarray(scene.sensor.covariance, dtype=float)))
    y = seen + std * rng.standard_normal(seen.shape)
    return (y, X) if return_states else y
