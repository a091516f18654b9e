"""Goal inference with unknown timing: the program, its fixed-timing lesion, and the fast path.

The report's Eq. 1 with two more latents (:mod:`.grid`)::

    goal     ~ P(goal)
    duration ~ P(D | goal)            (log-normal around Fitts' law, on the grid)
    onset    ~ Uniform(onsets)
    y_t      ~ p(y_t | y_{0:t-1}, goal, D, onset)    for every observed frame (the EKF, :mod:`.likelihood`)

Enumeration is exact over the grid (Pyro's parallel enumeration gives every latent its own
tensor dimension). The lesion :func:`fixed_timing` is the same program with the onset set
to 0 and the duration to the scene's horizon, not inferred: today's model, whose plans
last the scene's frames. :func:`timed_posterior` computes the same posteriors (and the log
evidence after every frame) from the scores directly.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pyro
import pyro.distributions as dist
import torch
from pyro import poutine
from pyro.poutine.messenger import Messenger

from ppl_ige.distributions import as_observations

from .likelihood import timed_scores

__all__ = [
    "timed_goal_model",
    "fixed_timing",
    "FixedTimingMessenger",
    "timed_posterior",
    "TimedPosterior",
    "timing_summary",
    "DURATION",
    "ONSET",
]

DURATION = "duration"
"""The duration's sample site (an index into the grid's durations)."""
ONSET = "onset"
"""The onset's sample site (an index into the grid's onsets)."""


def timed_goal_model(scene, observed, timed):
    """Goal, duration and onset, then every observed frame (module docstring).

    :param scene: a :class:`~ppl_ige.protocols.GoalScene` (its goal prior, sensor, motion noise,
        site names).
    :param observed: (n, m) observed frames, NaN rows lost; n may exceed the scene's frames.
    :param timed: the scene's :class:`~.plans.TimedPlans`.
    :returns: ``(goal, duration index, onset index)``.
    """
    grid = timed.grid
    goal = pyro.sample(scene.goal_name, scene.goal_distribution())
    duration = pyro.sample(DURATION, dist.Categorical(logits=grid.duration_log_probs()[goal]))
    onset = pyro.sample(ONSET, dist.Categorical(logits=grid.onset_log_probs()))
    y, seen = as_observations(observed, scene.sensor.dim)
    scores = timed_scores(timed, scene.sensor, scene.motion_noise, observed, predictive=True)
    loc = scores.means[goal, duration, onset]
    tril = scores.scale_trils[goal, duration, onset]
    for t in range(y.shape[0]):
        with poutine.mask(mask=seen[t]):
            pyro.sample(
                f"{scene.observation_name}_{t}",
                dist.MultivariateNormal(loc[..., t, :], scale_tril=tril[..., t, :, :], validate_args=False),
                obs=y[t],
            )
    return goal, duration, onset


class FixedTimingMessenger(Messenger):
    """Set the duration and onset sites to fixed grid indices without scoring them (a lesion:
    the model no longer has these latents, so their prior does not weigh the goals)."""

    def __init__(self, duration: int, onset: int):
        super().__init__()
        self.values = {DURATION: torch.tensor(int(duration)), ONSET: torch.tensor(int(onset))}

    def _pyro_sample(self, msg):
        if msg["name"] in self.values:
            value = self.values[msg["name"]]
            msg["fn"] = dist.Delta(value.double()).mask(False)
            msg["value"] = value
            msg["is_observed"] = True
            msg["infer"] = {"_deterministic": True}  # a fixed value, as pyro.deterministic records one


def fixed_timing(grid, model=None):
    """The fixed-timing lesion: onset 0 and the scene's own duration (``grid.fixed_duration``)."""
    if 0 not in grid.onsets:
        raise ValueError("fixed_timing: the grid has no onset 0")
    msngr = FixedTimingMessenger(grid.fixed_index, grid.onsets.index(0))
    return msngr(model) if model is not None else msngr


class TimedPosterior(NamedTuple):
    """Posteriors after every frame of a timed goal model.

    :param goal: (n, K) ``P(goal | y_{0:t})``.
    :param duration: (n, J) ``P(duration | y_{0:t})`` (grid indices; one-hot at the fixed one
        for the lesion).
    :param onset: (n, O) ``P(onset | y_{0:t})``.
    :param log_evidence: (n,) ``log p(y_{0:t})``.
    :param joint: (K, J, O) the final joint posterior.
    """

    goal: torch.Tensor
    duration: torch.Tensor
    onset: torch.Tensor
    log_evidence: torch.Tensor
    joint: torch.Tensor


def timed_posterior(scene, observed, timed, fixed: bool = False) -> TimedPosterior:
    """The posteriors of :func:`timed_goal_model` (or, with ``fixed``, of its
    :func:`fixed_timing` lesion) after every frame, from the scores in one pass.

    ``log p(goal, D, o, y_{0:t}) = log P(goal) + log P(D | goal) + log P(o) + Σ_{s<=t} log p(y_s | ...)``,
    normalized over the grid after each frame.
    """
    grid = timed.grid
    ll = timed_scores(timed, scene.sensor, scene.motion_noise, observed).log_likelihoods
    K, J, O, n = ll.shape
    prior = scene.goal_distribution().logits.reshape(K, 1, 1)
    if fixed:
        jf, of = grid.fixed_index, grid.onsets.index(0)
        keep = torch.full((J, O), -torch.inf, dtype=torch.float64)
        keep[jf, of] = 0.0
        prior = prior + keep
    else:
        prior = prior + grid.duration_log_probs()[:, :, None] + grid.onset_log_probs()[None, None, :]
    joint = prior[..., None] + ll.cumsum(-1)  # (K, J, O, n)
    evidence = torch.logsumexp(joint.reshape(-1, n), 0)
    post = torch.exp(joint - evidence)
    return TimedPosterior(post.sum((1, 2)).T, post.sum((0, 2)).T, post.sum((0, 1)).T, evidence, post[..., -1])


def timing_summary(duration_probs, onset_probs, grid, level: float = 0.9, model: str = "free") -> dict:
    """A posterior over duration and onset, in seconds: means and central intervals holding at
    least ``level`` of the mass on the grid.

    :param duration_probs: (J,) ``P(duration | frames)``; ``onset_probs``: (O,).
    :param model: ``"free"`` or ``"fixed"`` (recorded in the summary).
    :returns: ``{"model", "duration_s": {"mean", "interval"}, "onset_s": {...},
        "arrival_s": {"mean"}, "level", "grid": {"durations_s", "onsets_s"}}``.
    """
    if not 0 < level < 1:
        raise ValueError(f"timing_summary: level must be in (0, 1), got {level}")
    dur_s, on_s = grid.seconds()

    def summary(p, values):
        p = np.asarray(p, dtype=float)
        cdf = np.cumsum(p) / p.sum()
        lo = values[min(int(np.searchsorted(cdf, (1 - level) / 2)), len(values) - 1)]
        hi = values[min(int(np.searchsorted(cdf, 1 - (1 - level) / 2)), len(values) - 1)]
        return {"mean": float(p @ values / p.sum()), "interval": [float(lo), float(hi)]}

    d, o = summary(duration_probs, dur_s), summary(onset_probs, on_s)
    return {
        "model": model,
        "duration_s": d,
        "onset_s": o,
        "arrival_s": {"mean": d["mean"] + o["mean"]},
        "level": level,
        "grid": {"durations_s": dur_s.tolist(), "onsets_s": on_s.tolist()},
    }
