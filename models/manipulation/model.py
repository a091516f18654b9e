"""A dexterous-manipulation scene: a three-fingered hand that twirls a cylinder.

The report's third thrust (Kumar, Todorov & Levine 2016, "Optimal control with learned
local models: application to dexterous manipulation", Fig. 7) learns hand skills, holding
a pose and twirling an object, from tens of trials. This module builds the scene those
skills run in, with ``mujoco.MjSpec``:

* a cylinder standing on a vertical hinge (its only degree of freedom is its angle about
  its own axis), with a little damping;
* ``n_fingers`` planar two-link fingers (proximal and distal hinges, both about the
  vertical axis), their bases spread evenly on a ring around the cylinder, each driven by
  two position servos (``kp``), their sphere tips touching the cylinder's side at rest.

All joints are hinges, so the state is ``x = [qpos, qvel]`` (``nx = 2 * (1 + 2 n)``), with
the cylinder's angle first, and the control is the fingers' servo targets (``nu = 2 n``).
Rolling a fingertip along the cylinder turns it by (tip travel) / (radius).

Two skills, each a quadratic cost on ``z = [x; u]`` (:class:`QuadraticTask`):

* :func:`twirl_task`: turn the cylinder clockwise (``direction = -1``) or counter-clockwise
  (``+1``) to a target angle and keep it there;
* :func:`hold_task`: bring the fingers to a target pose and hold it.

:class:`ManipulationBody` wraps the compiled model in the body interface of
:mod:`ppl_ige.physics.world` (``nx, nu, dt, start, step, rollout, simulate, linearize,
cache_key``) so the learned-local-model planner, iLQG on the true model and the EKF
likelihood all run on it.
"""

from __future__ import annotations

import numpy as np
import pyro
import pyro.distributions as dist
import torch
from pyro import poutine

import ppl_ige as ige
from ppl_ige.distributions.trajectory import MotionNoise, Sensor, TrajectoryLikelihood
from ppl_ige.physics.hand import HandScene, ManipulationBody, build_hand
from ppl_ige.planning.plans import StackedPlan, stack_plans
from ppl_ige.planning.tasks import QuadraticTask

__all__ = [
    "HandScene",
    "build_hand",
    "ManipulationBody",
    "QuadraticTask",
    "twirl_task",
    "hold_task",
    "twirl_candidates",
    "hold_candidates",
    "HOLD_POSES",
    "goal_tasks",
    "StackedPlan",
    "stack_plans",
    "tracking_sensor",
    "DEFAULT_MOTION_NOISE",
    "demonstrate",
    "manipulation_observer",
    "infer_goal",
]


def _check_horizon(horizon):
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
    """Twirl the cylinder to ``direction * angle`` radians (``direction`` +1 counter-clockwise,
    -1 clockwise, seen from above) and hold it there.

    Cost per step: ``angle_weight/2 (theta - theta*)^2 + velocity_weight/2 |qvel|^2 +
    control_weight/2 |u - u_rest|^2``; at the end ``final_weight`` times the angle and
    velocity terms.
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
    """Bring every finger to ``pose`` (a name in :data:`HOLD_POSES` or a (proximal, distal)
    pair, rad) and hold it: ``pose_weight/2 |q_fingers - q*|^2 + velocity_weight/2 |qvel|^2 +
    control_weight/2 |u - q*|^2`` per step, ``final_weight`` times the first two at the end."""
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
    """The discrete goal set for goal inference: (direction, angle) for both directions."""
    return [(d, float(a)) for d in (-1, 1) for a in angles]


def hold_candidates() -> list:
    """The discrete goal set of the hold-pose skill: the names of :data:`HOLD_POSES`."""
    return list(HOLD_POSES)


def goal_tasks(body: ManipulationBody, skill: str, horizon: int = 60):
    """The candidate goals of a skill and their tasks: ``(candidates, tasks)``.

    ``"twirl"``: (direction, angle) pairs of :func:`twirl_candidates`; ``"hold"``: the pose
    names of :func:`hold_candidates`.
    """
    if skill == "twirl":
        candidates = twirl_candidates()
        return candidates, [twirl_task(body, d, a, horizon) for d, a in candidates]
    if skill == "hold":
        candidates = hold_candidates()
        return candidates, [hold_task(body, p, horizon) for p in candidates]
    raise ValueError(f"goal_tasks: unknown skill {skill!r}; choose 'twirl' or 'hold'")


def tracking_sensor(body: ManipulationBody, noise_std: float = 0.01) -> Sensor:
    """Tracking of the hand and object: the fingertips and the cylinder's rim mark, with
    ``noise_std`` metres of Gaussian noise per coordinate (``m = 3 (n_fingers + 1)``);
    the default 1 cm is a depth camera's, about 0.002 a marker-based motion capture's."""
    return Sensor(body, sites=body.tracked_sites, noise_std=noise_std)


DEFAULT_MOTION_NOISE = MotionNoise(control_std=0.03, state_std=0.002)
"""The observer's motion noise: servo-target noise (rad) and state noise covering the
local models' misfit of contact dynamics."""


def demonstrate(body: ManipulationBody, plan, sensor: Sensor, seed=None, stochastic: bool = True):
    """A demonstration of a learned skill: run its controller on the real physics (with its
    exploration noise when ``stochastic``) and observe it through ``sensor``.

    Returns ``(states (T+1, nx), observed (T+1, m))``.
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


def manipulation_observer(
    body, tasks, planner, sensor, observed, noise: MotionNoise = DEFAULT_MOTION_NOISE, prior=None
):
    """The observer's model: a goal among ``tasks``, the skill ``ige.plan`` learns (or plans)
    for it, and the observed frames scored by the EKF over that skill's closed loop.

    ``goal ~ Categorical(prior)``; for each frame t (DESIGN.md's sequential protocol)
    ``y_t ~ p(y_t | y_{0:t-1}, plan_goal)`` (:class:`TrajectoryLikelihood`, one
    site ``frame_t``). Plans come from the ``plan`` primitive, so ``ige.handlers.cache``
    memoizes them across runs.
    """
    plans = stack_plans([ige.plan(body, task, planner=planner) for task in tasks])
    track = TrajectoryLikelihood(plans, sensor, noise, frames=len(observed))
    K = len(tasks)
    probs = (
        torch.full((K,), 1.0 / K, dtype=torch.float64)
        if prior is None
        else torch.as_tensor(prior, dtype=torch.float64)
    )
    goal = pyro.sample("goal", dist.Categorical(logits=probs.log()))
    for t, frame in enumerate(track.steps(observed)):
        pred = frame.predictive
        with poutine.mask(mask=frame.seen):
            pyro.sample(
                f"frame_{t}",
                dist.MultivariateNormal(pred.loc[goal], scale_tril=pred.scale_tril[goal]),
                obs=frame.y,
            )
    return goal


def infer_goal(body, tasks, planner, observed, sensor, noise: MotionNoise = DEFAULT_MOTION_NOISE, prior=None):
    """The exact posterior over ``tasks`` given ``observed`` frames (enumeration); a
    :class:`ppl_ige.inference.Posterior` with ``probs("goal")`` and ``step_probs("goal")``."""
    from ppl_ige.inference import enumerate as enumerate_posterior

    return enumerate_posterior(manipulation_observer, body, tasks, planner, sensor, observed, noise, prior)
