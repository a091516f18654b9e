"""A point mass in a room with two doors, heading for one of them: a new model in a few lines.

Tutorial 00 builds this model the way a user would: a body (:func:`ppl_ige.physics.room.build_room`,
a puck on two slide joints pushed by two force motors, no gravity: the room seen from above,
built with ``mujoco.MjSpec``), the engine's iLQG planner and EKF likelihood, and a scene that
names the goals, their prior and the sensor. That scene is all the goal-inference program
:func:`ppl_ige.goals.goal_model` needs; any of ``enumerate``, ``importance`` and ``smc`` then
infers the door from the path so far.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import torch

from ppl_ige.distributions import MotionNoise, Sensor
from ppl_ige.goals import DiscreteGoals
from ppl_ige.physics.room import build_room, room_body
from ppl_ige.physics.world import Body
from ppl_ige.planning.tasks import ReachTask

__all__ = ["DOORS", "DoorRoom", "door_task", "build_room", "room_body"]  # room_body: deprecated

DOORS = np.array([[-1.0, 2.0, 0.0], [1.0, 2.0, 0.0]])
"""Where the two doors are (metres): in the far wall of a 4 m x 2 m room, left and right."""


def door_task(door) -> ReachTask:
    """Walk the puck to door(s) ``door`` (an index tensor of any shape) and stop there.

    ``ReachTask``'s body-scaled costs with a hundredth of the default control weight (the
    puck's motors have no range, so a control's scale is the force that moves the puck 1 m
    in half the horizon, :func:`ppl_ige.physics.scales.control_scales`).
    """
    return ReachTask("puck", DOORS[np.asarray(door)], control_weight=0.01)


@dataclass
class DoorRoom(DiscreteGoals):
    """The goal-inference scene of the room: which door is the puck heading for?

    :param body: the room (:func:`~ppl_ige.physics.room.build_room`); a plan spans its whole horizon.
    :param noise: the sensor's std on each coordinate of the puck, metres.
    :param control_noise: the std of the noise on each motor's force, newtons (the walk's and
        the observer's filter's).
    """

    body: Body
    noise: float = 0.05
    control_noise: float = 0.3

    goal_name = "door"
    observation_name = "puck"
    frames = None

    @property
    def goal_probs(self) -> torch.Tensor:
        """Both doors equally likely."""
        return torch.tensor([0.5, 0.5], dtype=torch.float64)

    def task(self, door) -> ReachTask:
        """:func:`door_task`."""
        return door_task(door)

    @cached_property
    def sensor(self) -> Sensor:
        """The puck's position, seen with ``noise``."""
        return Sensor(self.body, ("puck",), self.noise)

    @property
    def motion_noise(self) -> MotionNoise:
        return MotionNoise(control_std=self.control_noise)

    @property
    def control_noise_std(self) -> float:
        return self.control_noise
