"""Reading a hand skill's goal from demonstrations the observer did not produce.

The observer knows a skill's K candidate goals and has learned each one's controller from its own
trials (:class:`ppl_ige.planning.local_models.LearnedLocalModels`). The demonstrator is someone
else: iLQG on the true MuJoCo model, run closed loop with its own feedback gains and its own servo
noise (:func:`ilqg_demonstrations`). The observer sees only tracked points (fingertips and the
object's marks, :class:`ppl_ige.distributions.Sensor`), never the state, and reads the goal with the
EKF likelihood of every candidate's learned closed loop and exact enumeration
(:func:`ppl_ige.models.manipulation.model.infer_goal`). :func:`goal_reading` scores many
demonstrations at several observation noise levels: the rate at which the final MAP goal is the
demonstrated one, and the frame from which it stays so.

Nothing the observer uses comes from the demonstrator: its skills are learned, the demonstrator's
plans are planned on the true model; the two meet only through the observed frames.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import torch

import ppl_ige as ige
from ppl_ige.deprecation import renamed_exports
from ppl_ige.distributions import MotionNoise, Sensor
from ppl_ige.goals import settling_frame

from .model import DEFAULT_MOTION_NOISE, infer_goal

__all__ = ["SkillDemonstration", "ilqg_demonstrations", "learned_motion_noise", "GoalReading", "goal_reading"]


@dataclass
class SkillDemonstration:
    """One demonstration of a candidate skill on the hand: the goal shown and the true motion
    (``Demonstration`` before issue 29, a name the reaching family's person recordings share; the
    old name warns).

    :param goal: index of the demonstrated candidate.
    :param states: (T+1, nx) the demonstrator's states on the real physics.
    :param seed: the seed of its servo noise.
    """

    goal: int
    states: np.ndarray = field(repr=False)
    seed: int


def ilqg_demonstrations(body, tasks, per_goal: int, control_std: float = 0.02, seed: int = 0, planner=None):
    """Demonstrations of every candidate goal by iLQG on the true model.

    Each goal's plan comes from ``ige.plan(body, task)`` (the body's iLQG, warm-started at the
    servos' rest targets) and is run closed loop on MuJoCo, ``u_t = ū_t + K_t (x_t - x̄_t) + ε_t``
    with ``ε_t ~ N(0, control_std² I)`` (servo noise), so no two demonstrations are alike.

    :param body: the hand (a :class:`ppl_ige.physics.Body` with ``u_rest``).
    :param tasks: the K candidate tasks.
    :param per_goal: demonstrations of each goal (K * per_goal in all).
    :param control_std: the demonstrator's servo noise (ctrl units: rad of servo target).
    :param seed: base seed; demonstration j of goal k uses ``seed + k * per_goal + j``.
    :param planner: the demonstrator's iLQG, default ``ILQG(derivative_skip=1)`` (derivatives at
        every step: contacts change within a few steps).
    :returns: a list of :class:`SkillDemonstration`, goal-major.
    """
    if int(per_goal) != per_goal or per_goal < 1:
        raise ValueError(f"ilqg_demonstrations: per_goal must be an integer >= 1, got {per_goal}")
    if not np.isfinite(control_std) or control_std < 0:
        raise ValueError(f"ilqg_demonstrations: control_std must be >= 0, got {control_std}")
    if planner is None:
        from ppl_ige.planning.ilqg import ILQG

        planner = ILQG(derivative_skip=1, warn=False)
    demos = []
    for k, task in enumerate(tasks):
        T = task.horizon
        plan = ige.plan(body, task, planner=planner, horizon=T, warm_start=np.tile(body.u_rest, (T, 1)))
        seeds = [seed + k * per_goal + j for j in range(per_goal)]
        noise = np.stack([np.random.default_rng(s).normal(0.0, control_std, (T, body.nu)) for s in seeds])
        n = len(seeds)
        X, _ = body.closed_loop(
            np.tile(body.start, (n, 1)),
            np.tile(plan.controls, (n, 1, 1)),
            np.tile(plan.gains, (n, 1, 1, 1)),
            np.tile(plan.states, (n, 1, 1)),
            noise,
        )
        demos += [SkillDemonstration(k, X[j], s) for j, s in enumerate(seeds)]
    return demos


def learned_motion_noise(body, tasks, planner, control_std: float = DEFAULT_MOTION_NOISE.control_std):
    """The motion noise the observer's own local models measured: per state coordinate, the
    residual std of the fitted dynamics (``sqrt`` of the diagonal of ``S_t``, averaged over steps
    and over the K skills), with ``control_std`` of servo noise.

    A learned skill's local models predict the next state only as well as their residuals say;
    a filter that assumes less (the toy hand's fixed 0.002) treats that misfit as evidence. On the
    ADROIT pen the residuals are 0.2 mrad in joint angles and 0.02-0.03 rad/s in velocities
    (medians; up to 0.14 rad/s for the pen's spin).

    :param body: the hand.
    :param tasks: the K candidate tasks.
    :param planner: the observer's planner (its skills come from ``ige.plan``, so from the cache
        when one is active).
    :param control_std: servo noise (ctrl units).
    :returns: a :class:`ppl_ige.distributions.MotionNoise`.
    """
    plans = [ige.plan(body, task, planner=planner) for task in tasks]
    if not all(hasattr(p, "dynamics") for p in plans):
        raise ValueError(
            "learned_motion_noise: the planner's plans have no fitted dynamics (learned local models)"
        )
    per_skill = [np.sqrt(np.mean(np.diagonal(p.dynamics.S, axis1=1, axis2=2), axis=0)) for p in plans]
    return MotionNoise(control_std=control_std, state_std=tuple(float(v) for v in np.mean(per_skill, axis=0)))


@dataclass
class GoalReading:
    """How well the observer reads the goals of a set of demonstrations at one sensor noise.

    :param noise_std: the sensor's noise, metres per coordinate.
    :param map_right: (n,) bool: the final MAP goal is the demonstrated one.
    :param posterior: (n, K) the final posteriors.
    :param settled: (n,) the frame from which the true goal stays the MAP (T+1 where it never does).
    :param goals: (n,) the demonstrated goals.
    :param step_posteriors: (n, T+1, K) the posterior after each frame.
    """

    noise_std: float
    map_right: np.ndarray
    posterior: np.ndarray
    settled: np.ndarray
    goals: np.ndarray
    step_posteriors: np.ndarray = field(repr=False, default=None)

    @property
    def rate(self) -> float:
        """The fraction of demonstrations whose final MAP goal is right."""
        return float(np.mean(self.map_right))


def goal_reading(
    body,
    tasks,
    planner,
    demonstrations,
    noise_levels,
    sites=None,
    motion_noise: MotionNoise | str = DEFAULT_MOTION_NOISE,
    seed: int = 0,
) -> list[GoalReading]:
    """Read the goal of every demonstration through sensors of every noise level.

    :param body: the hand.
    :param tasks: the K candidate tasks (the observer learns each with ``planner``; run it under
        ``ige.handlers.cache()`` to learn them once for all levels).
    :param planner: the observer's planner (its skills).
    :param demonstrations: :class:`SkillDemonstration`\\ s (their true states are observed with noise).
    :param noise_levels: sensor noise stds (metres).
    :param sites: the tracked sites the observer sees (default all of ``body.tracked_sites``).
    :param motion_noise: the motion noise the observer's filter assumes, or ``"learned"``: the
        residuals of its own local models (:func:`learned_motion_noise`).
    :param seed: seed of the observation noise (demonstration i at level j: ``seed + 1000 j + i``).
    :returns: one :class:`GoalReading` per noise level.
    """
    sites = tuple(body.tracked_sites if sites is None else sites)
    if isinstance(motion_noise, str):
        if motion_noise != "learned":
            raise ValueError(
                f"goal_reading: motion_noise must be a MotionNoise or 'learned', got {motion_noise!r}"
            )
        motion_noise = learned_motion_noise(body, tasks, planner)
    out = []
    for j, level in enumerate(noise_levels):
        sensor = Sensor(body, sites=sites, noise_std=float(level))
        right, posts, settled, steps = [], [], [], []
        for i, demo in enumerate(demonstrations):
            clean = sensor.observe(torch.as_tensor(demo.states)).numpy()
            rng = np.random.default_rng(seed + 1000 * j + i)
            observed = clean + rng.normal(0.0, float(level), clean.shape)
            post = infer_goal(body, tasks, planner, sensor, observed, noise=motion_noise)
            probs = post.probs("goal").numpy()
            right.append(int(probs.argmax()) == demo.goal)
            posts.append(probs)
            step = post.step_probs("goal").numpy()
            steps.append(step)
            settled.append(settling_frame(step, demo.goal))
        goals = np.array([d.goal for d in demonstrations])
        out.append(
            GoalReading(
                float(level), np.array(right), np.array(posts), np.array(settled), goals, np.array(steps)
            )
        )
    return out


__getattr__ = renamed_exports(__name__, {"Demonstration": "SkillDemonstration"}, globals())  # one release
