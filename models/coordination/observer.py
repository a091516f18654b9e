"""What one arm knows of the other in coordinated reaching: its object and its state, from its hand.

The observer's half of :mod:`ppl_ige.models.coordination.model` (steps 2 and 3 of its
docstring): :class:`OtherArm` is the goal scene of :func:`ppl_ige.goals.goal_model` whose goals
are the two objects, planned from the observer's *estimate* of the other's state at the last
replanning point; :func:`infer_other` enumerates it over the other's hand frame by frame;
:func:`estimate_other` mixes the EKF's filtered states under each object's plan by that
posterior (mean ``Σ_g P(g | y) x̂_g``, covariance ``Σ_g P(g | y) (P_g + (x̂_g - x̂)(x̂_g - x̂)ᵀ)``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import torch

from ppl_ige.distributions import TrajectoryLikelihood
from ppl_ige.distributions.filtered import filtered_states
from ppl_ige.goals import DiscreteGoals, enumerated_posterior
from ppl_ige.planning.tasks import ReachTask

from .scene import CoordinationScene

__all__ = ["OtherArm", "infer_other", "plan_other", "estimate_other", "observe_other"]


# --- the observer's model of the other arm ------------------------------------------------------


@dataclass
class OtherArm(DiscreteGoals):
    """What one arm's observer knows of the other from a replanning point: a goal scene of
    :func:`ppl_ige.goals.goal_model` whose goals are the two objects.

    ``goal ~ prior``; its plan from ``start`` over ``horizon`` steps; the EKF score of each
    observed hand frame (in the other arm's frame, frame 0 at ``start``).

    :param scene: the two arms and objects.
    :param arm: which arm is observed (0 or 1).
    :param start: (nx,) the observer's estimate of its state at the replanning point.
    :param horizon: the steps left.
    :param prior: (2,) the prior over its object.
    :param start_std: the std of that estimate, a scalar or (ndx,) (0: the start is known),
        the filter's ``MotionNoise.initial_std``.
    """

    scene: CoordinationScene
    arm: int
    start: np.ndarray
    horizon: int
    prior: np.ndarray
    start_std: float | tuple = 0.0

    observation_name = "hand"
    frames = None

    @property
    def goal_probs(self) -> torch.Tensor:
        return torch.as_tensor(self.prior, dtype=torch.float64)

    @property
    def plan_options(self) -> dict:
        return {"start": self.start, "horizon": self.horizon}

    def task(self, goal) -> ReachTask:
        return self.scene.reach_task(self.arm, goal)

    @property
    def body(self):
        return self.scene.body

    @property
    def sensor(self):
        return self.scene.sensor

    @property
    def motion_noise(self):
        return dataclasses.replace(self.scene.motion_noise, initial_std=_std_tuple(self.start_std))

    @property
    def control_noise_std(self) -> float:
        return self.scene.reaching.control_noise


def _std_tuple(std):
    """A std as ``MotionNoise`` takes it: a float, or a tuple of floats (hashable, fingerprintable)."""
    std = np.asarray(std, dtype=np.float64)
    return float(std) if std.ndim == 0 else tuple(float(v) for v in std)


def infer_other(scene, arm: int, start, horizon: int, prior, observed,
                start_std=0.0) -> np.ndarray:
    """P(other's object | its hand so far since ``start``) after every observed frame.

    :param scene: the two arms and objects.
    :param arm: the observed arm.
    :param start: (nx,) the observer's estimate of its state at the replanning point.
    :param horizon: the steps left.
    :param prior: (2,) the prior over its object.
    :param observed: (n, 3) its hand (its own frame) from the replanning point on (NaN: lost).
    :param start_std: scalar or (ndx,) std of ``start``.
    :returns: (n, 2).
    """
    return enumerated_posterior(OtherArm(scene, arm, start, horizon, prior, start_std), observed).numpy()


def plan_other(scene, arm: int, start, horizon: int):
    """The observer's plans of the other arm to both objects from its *estimated* state
    (:meth:`ppl_ige.models.coordination.scene.CoordinationScene.plan_both`; the same plans
    ``OtherArm`` makes, so a cache shares them).

    :param start: (nx,) the estimate.
    :returns: a plan with batch shape (2,).
    """
    return scene.plan_both(arm, start, horizon)


def estimate_other(scene, arm: int, start, horizon: int, probs, observed,
                   start_std=0.0) -> tuple[np.ndarray, np.ndarray]:
    """The observer's estimate of the other's state after every observed frame: the EKF's
    filtered states under each goal's plan, mixed by the posterior over goals.

    :param scene: the two arms and objects.
    :param arm: the observed arm.
    :param start: (nx,) the estimate at the replanning point (frame 0).
    :param horizon: the steps left.
    :param probs: (n, 2) the posterior over its object after every frame (:func:`infer_other`).
    :param observed: (n, 3) its hand from the replanning point on (NaN: lost).
    :param start_std: scalar or (ndx,) std of ``start``.
    :returns: the mean (n, nx) and the std (n, ndx) of the mixture after every frame.
    """
    noise = dataclasses.replace(scene.motion_noise, initial_std=_std_tuple(start_std))
    track = TrajectoryLikelihood(plan_other(scene, arm, start, horizon), scene.sensor, noise)
    means, P = (a.numpy() for a in filtered_states(track, observed))       # (n, 2, nx), (n, 2, ndx, ndx)
    w = np.asarray(probs, dtype=np.float64)[..., None]
    mean = (w * means).sum(1)
    dev = means - mean[:, None]
    cov = (w[..., None] * (P + dev[..., :, None] * dev[..., None, :])).sum(1)
    return mean, np.sqrt(np.maximum(np.diagonal(cov, axis1=-2, axis2=-1), 0.0))


def _segment_observations(observed) -> np.ndarray:
    """A segment's hand frames as the observer filters them: frame 0 (the replanning point,
    already in the estimate) counts as lost, so it is not used twice.

    :param observed: (n, 3).
    :returns: (n, 3), row 0 NaN.
    """
    y = np.array(observed, dtype=np.float64)
    y[0] = np.nan
    return y


def observe_other(scene, i, H, prior, observed, est, est_std):
    """Arm ``i``'s view of the other over one segment: its posterior over the other's object
    and its estimate of the other's state after every frame, from the hand seen only.

    :param scene: the two arms and objects.
    :param i: the observing arm (it sees arm ``1 - i``).
    :param H: the steps left from the replanning point ``t0``; the segment is frames ``t0 .. t0 + n``.
    :param prior: (2,) arm i's prior over the other's object.
    :param observed: (n + 1, 3) the other's hand, frames ``t0 .. t0 + n``.
    :param est: (nx,) the estimate of the other's state at ``t0``; ``est_std`` its std (ndx,).
    :returns: probs (n + 1, 2), estimate means (n + 1, nx), stds (n + 1, ndx).
    """
    j, y = 1 - i, _segment_observations(observed)
    probs = infer_other(scene, j, est, H, prior, y, est_std)
    means, stds = estimate_other(scene, j, est, H, probs, y, est_std)
    return probs, means, stds
