"""A point mass in a room with two doors, heading for one of them: a new model from the primitives.

Tutorial 00 writes this model the way a user would: a body built with ``mujoco.MjSpec``
(a puck on two slide joints pushed by two force motors, no gravity: the room seen from
above), the engine's iLQG planner and EKF likelihood, and a three-line goal prior. Any of
``enumerate``, ``importance`` and ``smc`` then infers the door from the path so far.
"""

from __future__ import annotations

import numpy as np
import pyro
import pyro.distributions as dist
import torch
from pyro import poutine

import ppl_ige as ige
from ppl_ige.distributions import MotionNoise, Sensor, TrajectoryLikelihood
from ppl_ige.physics.room import room_body
from ppl_ige.physics.world import Body
from ppl_ige.planning.tasks import ReachTask

__all__ = ["DOORS", "room_body", "door_task", "door_model", "walk_to"]

DOORS = np.array([[-1.0, 2.0, 0.0], [1.0, 2.0, 0.0]])
"""Where the two doors are (metres): in the far wall of a 4 m x 2 m room, left and right."""


def door_task(door) -> ReachTask:
    """Walk the puck to door(s) ``door`` (an index tensor of any shape) and stop there."""
    return ReachTask("puck", DOORS[np.asarray(door)], control_weight=0.01)


def door_model(body: Body, observed, noise: float = 0.05, control_noise: float = 0.3):
    """Which door: a prior, a plan per door, the EKF score of each observed frame (one site per frame).

    :param observed: (n, 3) puck positions seen so far (NaN rows: lost frames).
    """
    door = pyro.sample("door", dist.Categorical(torch.tensor([0.5, 0.5], dtype=torch.float64)))
    plan = ige.plan(body, door_task(door))
    track = TrajectoryLikelihood(plan, Sensor(body, ("puck",), noise), MotionNoise(control_std=control_noise))
    for t, frame in enumerate(track.steps(observed)):
        with poutine.mask(mask=frame.seen):
            pyro.sample(f"puck_{t}", frame.predictive, obs=frame.y)


def walk_to(body: Body, door: int, seed: int, noise: float = 0.05, control_noise: float = 0.3) -> np.ndarray:
    """A synthetic walk to ``door``: its plan rolled out with noisy controls, seen with noise, (T+1, 3)."""
    rng = np.random.default_rng(seed)
    plan = ige.plan(body, door_task([door]))[0]
    X = np.asarray(ige.simulate(body, plan, control_noise=control_noise, seed=int(rng.integers(2**31))))
    X = X.reshape(-1, X.shape[-1])
    seen = Sensor(body, ("puck",), noise).observe(torch.as_tensor(X)).numpy()
    return seen + noise * rng.standard_normal(seen.shape)
