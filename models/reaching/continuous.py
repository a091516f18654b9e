"""Reaching with goals that enumeration cannot list, and a continuous nuisance latent.

Two small programs over the goal-inference kit (:mod:`ppl_ige.goals`), inverted by
``ppl_ige.inference.importance`` and ``ppl_ige.inference.smc``:

* :func:`reaching_continuous_model`: the target is any point of the table's rectangle
  (uniform prior), not one of 16. Each particle needs its own plan; a :class:`PlanBank`
  plans every target once, in batches, each new target warm-started from the controls of
  the nearest target already planned (the bank starts with the 16 grid targets).
* :func:`reaching_noise_model`: the 16 targets, plus the observation-noise scale ``s``
  (sensor std = ``s`` x the scene's ``observation_noise``, log-normal prior) inferred jointly.
  The 16 plans are made once; each particle's EKF uses its own sensor covariance
  (:class:`ScaledSensor`).

Both observe one site per frame with :func:`ppl_ige.goals.observe_trajectory`, like
:func:`ppl_ige.goals.goal_model` (docs/architecture.md, "Sequential models").
"""

from __future__ import annotations

import numpy as np
import pyro
import pyro.distributions as dist
import torch

import ppl_ige as ige
from ppl_ige.goals import observe_rollouts, observe_trajectory, plan_all_goals
from ppl_ige.planning.ilqg import Plan
from ppl_ige.planning.plan_bank import PlanBank
from ppl_ige.planning.tasks import ReachTask

from .scene import ReachingScene

__all__ = [
    "table_rectangle",
    "PlanBank",
    "reaching_continuous_model",
    "ScaledSensor",
    "reaching_noise_model",
    "synthetic_reach_to",
    "NOISE_SCALE_PRIOR",
    "atlas_cache_dir",
    "scene_atlas",
]

NOISE_SCALE_PRIOR = (0.0, 0.7)
"""(mu, sigma) of the log-normal prior on the observation-noise scale: a factor of 2 either way at 1 sigma."""


def table_rectangle(scene: ReachingScene):
    """The rectangle of the table the targets may lie on: the 4x4 grid's bounding box grown by
    half a grid spacing on every side. Returns (low (2,), high (2,), height): x, y bounds and the
    targets' z (metres)."""
    xy = scene.targets[:, :2]
    spacing = np.array([np.diff(np.unique(xy[:, k])).min() for k in range(2)])
    lo, hi = xy.min(0) - spacing / 2, xy.max(0) + spacing / 2
    return (torch.as_tensor(lo, dtype=torch.float64), torch.as_tensor(hi, dtype=torch.float64),
            float(scene.targets[:, 2].mean()))


def _points(xy: torch.Tensor, height: float) -> np.ndarray:
    z = torch.full(xy.shape[:-1] + (1,), height, dtype=torch.float64)
    return torch.cat([xy.double(), z], -1).numpy()


def reaching_continuous_model(scene: ReachingScene, observed, bank: PlanBank):
    """A target anywhere on the table, its plan (from ``bank``), the EKF score of each frame.

    ``target`` is the (x, y) point, uniform over :func:`table_rectangle`; the hand reaches
    (x, y, height). :param observed: (n, 3) observed hand positions (NaN rows: lost).
    """
    lo, hi, height = table_rectangle(scene)
    xy = pyro.sample("target", dist.Uniform(lo, hi).to_event(1))
    plan = ige.plan(scene.body, ReachTask(scene.sites[0], _points(xy, height)), planner=bank)
    observe_trajectory(plan, scene.sensor, scene.motion_noise, observed, name=scene.observation_name,
                       frames=scene.frames)


class ScaledSensor:
    """A sensor whose noise std is ``scale`` x the base sensor's, one scale per particle.

    ``covariance`` has the scales' batch shape, ``(*s, m, m)``; ``observe`` and ``jacobian``
    are the base sensor's, computed once per distinct state trajectory (the particles share
    16 plans).
    """

    def __init__(self, base, scale: torch.Tensor):
        self.base = base
        self.dim = base.dim
        scale = torch.as_tensor(scale, dtype=torch.float64)
        self.covariance = scale[..., None, None] ** 2 * torch.as_tensor(base.covariance, dtype=torch.float64)

    def _distinct(self, fn, states):
        states = torch.as_tensor(states, dtype=torch.float64)
        batch = states.shape[:-2]
        flat = states.reshape(-1, *states.shape[-2:])
        distinct, inverse = torch.unique(flat.reshape(flat.shape[0], -1), dim=0, return_inverse=True)
        out = torch.as_tensor(fn(distinct.reshape(-1, *states.shape[-2:])), dtype=torch.float64)[inverse]
        return out.reshape(*batch, *out.shape[1:])

    def cache_key(self):
        """The base sensor's key and the scaled covariance (so the EKF's memo tells scales apart)."""
        return ("ScaledSensor", self.base.cache_key(), self.covariance)

    def observe(self, states):
        return self._distinct(self.base.observe, states)

    def jacobian(self, states):
        return self._distinct(self.base.jacobian, states)


def reaching_noise_model(scene: ReachingScene, observed, plans: Plan | None = None, prior=NOISE_SCALE_PRIOR):
    """One of the 16 targets and the observation-noise scale ``noise_scale``, inferred jointly.

    The sensor's std is ``noise_scale`` x ``scene.observation_noise``, with
    ``noise_scale ~ LogNormal(*prior)``. :param plans: the 16 targets' plans (default:
    ``plan_all_goals(scene)``, memoized under ``ige.handlers.cache()``).
    """
    goal = pyro.sample(scene.goal_name, scene.goal_distribution())
    scale = pyro.sample("noise_scale", dist.LogNormal(torch.tensor(prior[0], dtype=torch.float64), prior[1]))
    plan = (plan_all_goals(scene) if plans is None else plans)[np.asarray(goal)]
    sensor = ScaledSensor(scene.sensor, scale.expand(goal.shape) if scale.shape != goal.shape else scale)
    observe_trajectory(plan, sensor, scene.motion_noise, observed, name=scene.observation_name,
                       frames=scene.frames)


def synthetic_reach_to(scene: ReachingScene, point, seed: int, bank: PlanBank, noise_scale: float = 1.0):
    """A noisy reach to any table point (x, y): the plan rolled out with noisy controls, seen with
    ``noise_scale`` x the scene's observation noise. Returns (frames, 3)."""
    _, _, height = table_rectangle(scene)
    plan = ige.plan(scene.body, ReachTask(scene.sites[0], _points(torch.as_tensor(point)[None], height)),
                    planner=bank)[0]
    return observe_rollouts(scene, plan, seed, noise_scale=noise_scale)


def atlas_cache_dir():
    """Where built plan atlases are kept: ``$PPL_IGE_CACHE_DIR/atlas`` if set, else the user's
    cache folder (platformdirs; e.g. ``~/.cache/ppl_ige/atlas`` on Linux)."""
    import os
    from pathlib import Path

    import platformdirs

    root = os.environ.get("PPL_IGE_CACHE_DIR")
    return (Path(root) if root else platformdirs.user_cache_path("ppl_ige")) / "atlas"


def scene_atlas(scene: ReachingScene, directory=None, progress: bool = False):
    """The :class:`~ppl_ige.planning.plan_atlas.PlanAtlas` of the scene's table rectangle,
    loaded from ``directory`` (default :func:`atlas_cache_dir`) when built before for this
    scene and planner, else built (about 2 s) and saved there."""
    from ppl_ige.planning.plan_atlas import PlanAtlas

    lo, hi, height = table_rectangle(scene)
    return PlanAtlas.cached(atlas_cache_dir() if directory is None else directory, scene.body, lo.numpy(),
                            hi.numpy(), height, scene.sites[0], progress=progress)
