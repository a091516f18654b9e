"""The coordinated-reaching scene: two arms across a table and two objects, each arm in its own frame.

Arm 1's frame is arm 0's turned half a turn about a vertical axis through the table's centre
``c``: a point ``p`` of the world is ``(2 c_x - p_x, 2 c_y - p_y, p_z)`` in arm 1's frame (the map
is its own inverse), so each arm is the reaching family's body in its own frame. Below both
:mod:`ppl_ige.models.coordination.model` (the decision loop) and
:mod:`ppl_ige.models.coordination.observer` (what one arm infers of the other), which import it.
"""

from __future__ import annotations

import dataclasses
import warnings
from dataclasses import dataclass, field

import numpy as np
import torch

import ppl_ige as ige
from ppl_ige.models.reaching.scene import ReachingScene
from ppl_ige.planning.tasks import ReachTask

__all__ = ["CoordinationScene", "scene_from_dict", "N_OBJECTS"]

N_OBJECTS = 2


@dataclass
class CoordinationScene:
    """Two arms across a table, two objects.

    :param objects: ``(2, 3)`` object positions in the world (= arm 0's) frame, metres.
        The default puts both nearer (cheaper) for both arms at object 0: the conflict.
    :param table_centre: ``(c_x, c_y)``, the axis arm 1's frame is turned about.
    :param replan_every: frames between replanning points.
    :param switch_hazard: ``h``, the probability an observer gives a change of the other's
        target at each replanning point.
    :param conflict_threshold: posterior that the other heads for one's own object above
        which an arm sees a conflict.
    :param tie_tolerance: advantages within this fraction of each other are a tie.
    :param reaching: the arm, start pose, frames, sensor and noise
        (:class:`~ppl_ige.models.reaching.ReachingScene`; default the built-in scene).
    """

    objects: np.ndarray = field(default_factory=lambda: np.array([[0.37, 0.16, 0.78], [0.44, 0.34, 0.78]]))
    table_centre: tuple = (0.36, 0.18)
    replan_every: int = 10
    switch_hazard: float = 0.05
    conflict_threshold: float = 0.7
    tie_tolerance: float = 0.05
    reaching: ReachingScene = field(default_factory=ReachingScene.default)

    def __post_init__(self):
        self.objects = np.asarray(self.objects, dtype=np.float64)
        if self.objects.shape != (N_OBJECTS, 3) or not np.isfinite(self.objects).all():
            raise ValueError(f"coordination scene: objects must be 2 finite [x, y, z] rows, "
                             f"got shape {self.objects.shape}")
        self.table_centre = tuple(float(v) for v in self.table_centre)
        if len(self.table_centre) != 2:
            raise ValueError("coordination scene: table_centre must be (x, y)")
        if int(self.replan_every) != self.replan_every or self.replan_every < 1:
            raise ValueError(f"coordination scene: replan_every must be an integer >= 1, "
                             f"got {self.replan_every}")
        self.replan_every = int(self.replan_every)
        if not 0 <= self.switch_hazard < 1:
            raise ValueError("coordination scene: switch_hazard must be in [0, 1)")
        if not 0.5 <= self.conflict_threshold < 1:
            raise ValueError("coordination scene: conflict_threshold must be in [0.5, 1)")
        if not self.tie_tolerance >= 0:
            raise ValueError("coordination scene: tie_tolerance must be >= 0")

    # --- frames ---------------------------------------------------------------------------

    def to_arm(self, arm: int, p) -> np.ndarray:
        """World points ``(..., 3)`` in arm ``arm``'s frame (arm 1: half a turn about the table's centre)."""
        p = np.array(p, dtype=np.float64)
        if arm == 1:
            p[..., :2] = 2 * np.asarray(self.table_centre) - p[..., :2]
        return p

    to_world = to_arm
    """Arm-frame points in the world: the half turn is its own inverse."""

    # --- the reaching ingredients, per arm ----------------------------------------------

    @property
    def body(self):
        return self.reaching.body

    @property
    def sensor(self):
        return self.reaching.sensor

    @property
    def motion_noise(self):
        return self.reaching.motion_noise

    @property
    def frames(self) -> int:
        return self.reaching.frames

    @property
    def start(self) -> np.ndarray:
        return self.reaching.start

    def reach_task(self, arm: int, goal) -> ReachTask:
        """Arm ``arm`` reaching object(s) ``goal`` (index tensor of any shape), in the arm's frame."""
        goal = torch.as_tensor(goal).long()
        if ((goal < 0) | (goal >= N_OBJECTS)).any():
            raise ValueError("reach_task: objects are 0 and 1")
        return ReachTask(self.reaching.sites[0], self.to_arm(arm, self.objects)[goal.numpy()])

    def plan_both(self, arm: int, start, horizon: int):
        """Plans of arm ``arm`` to both objects from ``start`` over ``horizon`` steps (batch (2,)).

        Late in a reach the object not intended may be out of reach in the frames left, so
        iLQG's non-convergence warning is silenced here: its cost still ranks the objects.
        """
        task = self.reach_task(arm, torch.arange(N_OBJECTS))
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message="iLQG did not converge", category=RuntimeWarning)
            return ige.plan(self.body, task, start=start, horizon=horizon)


def scene_from_dict(d: dict) -> CoordinationScene:
    """A :class:`CoordinationScene` from plain data (the reaching part as ReachingScene's dict)."""
    d = dict(d)
    known = {f.name for f in dataclasses.fields(CoordinationScene)}
    unknown = sorted(set(d) - known)
    if unknown:
        raise ValueError(f"coordination scene: unknown keys {unknown}")
    if "reaching" in d:
        d["reaching"] = ReachingScene.from_dict(d["reaching"])
    return CoordinationScene(**d)
