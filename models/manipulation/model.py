"""The manipulation model: hand skills, their tracking sensor, demonstrations and the observer.

The dexterous-manipulation thrust follows Kumar, Todorov & Levine (2016, "Optimal control
with learned local models: application to dexterous manipulation", Fig. 7): hand skills,
holding a pose and twirling an object, learned from tens of trials. The hand is
:class:`ppl_ige.physics.hand.ManipulationBody`; this module holds what the model adds to it.

Two skills, each a quadratic cost on ``z = [x; u]`` (:class:`ppl_ige.planning.tasks.QuadraticTask`):

* :func:`twirl_task`: turn the cylinder clockwise (``direction = -1``) or counter-clockwise
  (``+1``) to a target angle and keep it there;
* :func:`hold_task`: bring the fingers to a target pose and hold it.

:func:`goal_tasks` gives a skill's candidate goals and their tasks, :func:`tracking_sensor`
observes the fingertips and the cylinder's rim, :func:`demonstrate` runs a learned skill on
the real physics and observes it, and :class:`SkillGoals` is the observer's goal scene:
with :func:`ppl_ige.goals.goal_model` (the one goal-inference program) it reads the goal
back from the observed frames (the EKF likelihood over each candidate's learned closed
loop); :func:`infer_goal` enumerates it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

import ppl_ige as ige
from ppl_ige.distributions import MotionNoise, Sensor
from ppl_ige.goals import DiscreteGoals, goal_model
from ppl_ige.physics.hand import ManipulationBody
from ppl_ige.planning.plans import stack_plans
from ppl_ige.planning.tasks import QuadraticTask

__all__ = [
    "twirl_task",
    "hold_task",
    "twirl_candidates",
    "hold_candidates",
    "HOLD_POSES",
    "goal_tasks",
    "tracking_sensor",
    "DEFAULT_MOTION_NOISE",
    "demonstrate",
    "SkillGoals",
    "infer_goal",
]


def _check_horizon(horizon):
    """``horizon`` as an int; raises ``ValueError`` unless it is an integer >= 2."""
    if int(horizon) != horizon or horizon < 2:
        raise ValueError(f"horizon must be an integer >= 2, got {horizon}")
    return int(horizon)


def twirl_task(
    body: ManipulationBody,
    direction: int,
    angle: float,
    horizon: int = 60,
    angle_weight: float = 1.0,
    velocity_weight: float = 0.002,
    control_weight: float = 0.02,
    final_weight: float = 10.0,
) -> QuadraticTask:
    """Twirl the cylinder to ``direction * angle`` radians and hold it there.

    Cost per step: ``angle_weight/2 (theta - theta*)^2 + velocity_weight/2 |qvel|^2 +
    control_weight/2 |u - u_rest|^2``; at the end ``final_weight`` times the angle and
    velocity terms.

    :param body: the hand.
    :param direction: +1 counter-clockwise, -1 clockwise (seen from above).
    :param angle: the target angle's magnitude, in (0, pi] rad.
    :param horizon: T, in control steps.
    :param angle_weight: and ``velocity_weight``, ``control_weight``, ``final_weight``: the weights above.
    :returns: the task, with ``goal = (direction, angle)``.
    """
    if direction not in (-1, 1):
        raise ValueError(
            f"twirl_task: direction must be +1 (counter-clockwise) or -1 (clockwise), got {direction}"
        )
    if not np.isfinite(angle) or not 0 < angle <= np.pi:
        raise ValueError(f"twirl_task: angle must be in (0, pi] radians, got {angle}")
    horizon = _check_horizon(horizon)
    nx, nu, nq = body.nx, body.nu, body.nq
    target = np.concatenate([body.start, body.u_rest])
    target[0] = direction * angle
    target[nq:nx] = 0.0
    w = np.zeros(nx + nu)
    w[0] = angle_weight
    w[nq:nx] = velocity_weight
    w[nx:] = control_weight
    wf = np.zeros(nx)
    wf[0] = final_weight * angle_weight
    wf[nq:nx] = final_weight * velocity_weight
    name = "twirl_ccw" if direction > 0 else "twirl_cw"
    return QuadraticTask(name, nx, nu, horizon, target, w, wf, goal=(int(direction), float(angle)))


HOLD_POSES = {
    "spread": (0.9, -0.2),
    "curl": (-0.2, -1.4),
    "hook": (0.9, -1.4),
}
"""Named finger postures (proximal, distal angle in rad) for the hold-pose skill."""


def hold_task(
    body: ManipulationBody,
    pose="spread",
    horizon: int = 60,
    pose_weight: float = 1.0,
    velocity_weight: float = 0.002,
    control_weight: float = 0.02,
    final_weight: float = 10.0,
) -> QuadraticTask:
    """Bring every finger to ``pose`` and hold it: ``pose_weight/2 |q_fingers - q*|^2 +
    velocity_weight/2 |qvel|^2 + control_weight/2 |u - q*|^2`` per step, ``final_weight``
    times the first two at the end.

    :param body: the hand.
    :param pose: a name in :data:`HOLD_POSES` or a (proximal, distal) pair (rad).
    :param horizon: T, in control steps.
    :param pose_weight: and ``velocity_weight``, ``control_weight``, ``final_weight``: the weights above.
    :returns: the task, with ``goal = (name, proximal, distal)``.
    """
    name = pose if isinstance(pose, str) else "custom"
    if isinstance(pose, str):
        if pose not in HOLD_POSES:
            raise ValueError(f"hold_task: unknown pose {pose!r}; choose from {sorted(HOLD_POSES)}")
        pose = HOLD_POSES[pose]
    pose = np.asarray(pose, float)
    if pose.shape != (2,) or not np.all(np.isfinite(pose)):
        raise ValueError("hold_task: pose must be a (proximal, distal) pair of finite angles")
    horizon = _check_horizon(horizon)
    nx, nu, nq = body.nx, body.nu, body.nq
    target = np.concatenate([body.start, body.u_rest])
    target[1:nq] = np.tile(pose, body.scene.n_fingers)
    target[nq:nx] = 0.0
    target[nx:] = np.tile(pose, body.scene.n_fingers)
    w = np.zeros(nx + nu)
    w[1:nq] = pose_weight
    w[nq:nx] = velocity_weight
    w[nx:] = control_weight
    wf = np.zeros(nx)
    wf[1:nq] = final_weight * pose_weight
    wf[nq:nx] = final_weight * velocity_weight
    return QuadraticTask(f"hold_{name}", nx, nu, horizon, target, w, wf, goal=(name, *map(float, pose)))


def twirl_candidates(angles=(0.4, 0.8)) -> list:
    """The discrete goal set of the twirl: (direction, angle) for both directions.

    :param angles: the target angles' magnitudes (rad).
    :returns: ``[(-1, a) for a in angles] + [(1, a) for a in angles]``.
    """
    return [(d, float(a)) for d in (-1, 1) for a in angles]


def hold_candidates() -> list:
    """The discrete goal set of the hold-pose skill: the names of :data:`HOLD_POSES`."""
    return list(HOLD_POSES)


def goal_tasks(body: ManipulationBody, skill: str, horizon: int = 60):
    """The candidate goals of a skill and their tasks.

    :param body: the hand.
    :param skill: ``"twirl"`` ((direction, angle) pairs of :func:`twirl_candidates`) or
        ``"hold"`` (the pose names of :func:`hold_candidates`).
    :param horizon: T, in control steps.
    :returns: ``(candidates, tasks)``, two lists of K.
    """
    if skill == "twirl":
        candidates = twirl_candidates()
        return candidates, [twirl_task(body, d, a, horizon) for d, a in candidates]
    if skill == "hold":
        candidates = hold_candidates()
        return candidates, [hold_task(body, p, horizon) for p in candidates]
    raise ValueError(f"goal_tasks: unknown skill {skill!r}; choose 'twirl' or 'hold'")


def tracking_sensor(body: ManipulationBody, noise_std: float = 0.01) -> Sensor:
    """Tracking of the hand and object: the fingertips and the cylinder's rim mark.

    :param body: the hand.
    :param noise_std: metres of Gaussian noise per coordinate; the default 1 cm is a depth
        camera's, about 0.002 a marker-based motion capture's.
    :returns: the sensor, ``m = 3 (n_fingers + 1)`` coordinates per frame.
    """
    return Sensor(body, sites=body.tracked_sites, noise_std=noise_std)


DEFAULT_MOTION_NOISE = MotionNoise(control_std=0.03, state_std=0.002)
"""The observer's motion noise: servo-target noise (rad) and state noise covering the
local models' misfit of contact dynamics."""


def demonstrate(body: ManipulationBody, plan, sensor: Sensor, seed=None, stochastic: bool = True):
    """A demonstration of a learned skill: run its controller on the real physics and
    observe it through ``sensor``.

    :param body: the hand.
    :param plan: a :class:`~ppl_ige.planning.local_models.LocalModelsPlan` (its ``controller``).
    :param sensor: the observation model; its noise is added to the observed frames.
    :param seed: seed of the exploration and observation noise.
    :param stochastic: run the controller with its exploration noise.
    :returns: ``(states (T+1, nx), observed (T+1, m))``.
    """
    rng = np.random.default_rng(seed)
    ctrl = plan.controller
    T = ctrl.horizon
    noise = (
        np.einsum("tij,tj->ti", ctrl.cholesky(), rng.standard_normal((T, body.nu)))
        if stochastic
        else 0 * ctrl.k
    )
    X, _ = body.closed_loop(
        body.start[None], ctrl.k[None], ctrl.K[None], np.zeros((1, T + 1, body.nx)), noise[None]
    )
    X = X[0]
    y = sensor.observe(torch.as_tensor(X)).numpy()
    y = y + rng.normal(0.0, 1.0, y.shape) * np.sqrt(np.diag(sensor.covariance.numpy()))
    return X, y


@dataclass(eq=False)
class SkillGoals(DiscreteGoals):
    """The observer's goal scene: which of a skill's candidate goals is the hand pursuing?

    ``goal ~ Categorical(prior)``; its plan is the skill ``ige.plan`` learns (or plans) for the
    goal's task (so ``ige.handlers.cache`` memoizes it across runs); each observed frame is
    scored by the EKF over that skill's closed loop (:func:`ppl_ige.goals.goal_model`, one
    site ``frame_t`` per frame).

    :param body: the hand.
    :param tasks: the K candidate goals' tasks (:func:`goal_tasks`).
    :param planner: the planner of every candidate's skill (learned local models, or iLQG).
    :param sensor: the observation model (:func:`tracking_sensor`).
    :param noise: the motion noise the observer's filter assumes.
    :param prior: (K,) goal probabilities, default uniform.
    """

    body: ManipulationBody
    tasks: list
    planner: object
    sensor: Sensor
    noise: MotionNoise = DEFAULT_MOTION_NOISE
    prior: object = None

    observation_name = "frame"
    frames = None

    @property
    def goal_probs(self) -> torch.Tensor:
        K = len(self.tasks)
        if self.prior is None:
            return torch.full((K,), 1.0 / K, dtype=torch.float64)
        return torch.as_tensor(self.prior, dtype=torch.float64)

    @property
    def motion_noise(self) -> MotionNoise:
        return self.noise

    @property
    def control_noise_std(self):
        return self.noise.control_std

    def task(self, goal) -> QuadraticTask:
        """The task of candidate ``goal`` (an index)."""
        return self.tasks[int(goal)]

    def plan(self, goal):
        """The candidates' skills (one ``ige.plan`` each, stacked on a goal axis), indexed by ``goal``."""
        skills = stack_plans([ige.plan(self.body, task, planner=self.planner) for task in self.tasks])
        return skills[torch.as_tensor(goal).long().numpy()]


def infer_goal(body, tasks, planner, sensor, observed, noise: MotionNoise = DEFAULT_MOTION_NOISE, prior=None):
    """The exact posterior over ``tasks`` given ``observed`` frames: enumeration of
    :func:`ppl_ige.goals.goal_model` over :class:`SkillGoals` (the same arguments).

    :param observed: (n, m) observed frames, n <= T+1.
    :returns: a :class:`ppl_ige.inference.Posterior` with ``probs("goal")`` (K,) and
        ``step_probs("goal")`` (n, K).
    """
    from ppl_ige.inference import enumerate_posterior

    scene = SkillGoals(body, tasks, planner, sensor, noise, prior)
    return enumerate_posterior(goal_model, scene, observed, max_plate_nesting=0)
