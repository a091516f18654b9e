"""Continuous timing: any duration and onset, for importance sampling and SMC.

The grid model (:mod:`~ppl_ige.goals.timing.program`) enumerates durations and onsets exactly. Here they are
continuous::

    goal     ~ P(goal)
    duration ~ LogNormal(log MT(goal), σ)        seconds (the grid's Fitts-law prior, unbinned)
    onset    ~ Uniform(0, max onset)              seconds
    y_t      ~ p(y_t | y_{0:t-1}, goal, duration, onset)

A particle's plan is made from the grid's by phase: at frame t its phase is
``τ = (t - onset) / duration``; each of the two grid durations around its duration
contributes its plan at step ``round(τ D_j)`` (its hold after the end), and the two are
blended with weight ``log(d / D_lo) / log(D_hi / D_lo)`` (nominal states, observations and
their Jacobians, closed-loop dynamics and noise). Durations outside the grid take the
nearest grid plan re-timed. At a grid duration and a whole-frame onset the particle's
closed loop is the grid hypothesis itself, so the two models agree there exactly. Each
particle then runs its own Kalman filter (covariances included): the cost is linear in the
particles and the frames.
"""

from __future__ import annotations

import numpy as np
import pyro
import pyro.distributions as dist
import torch

from ppl_ige.distributions import as_observations

from .likelihood import kalman_step
from .program import DURATION, ONSET

__all__ = [
    "PhaseTables",
    "continuous_scores",
    "continuous_timed_goal_model",
    "continuous_timing_summary",
    "DURATION_S",
    "ONSET_S",
]

DURATION_S = DURATION + "_s"
"""The continuous model's duration site (seconds)."""
ONSET_S = ONSET + "_s"
"""The continuous model's onset site (seconds)."""


class PhaseTables:
    """Every grid plan padded with its end hold to a common length, by plan step.

    ``y`` (K, J, S, m), ``H`` (K, J, S, m, ndx), ``F`` and ``Q`` (K, J, S, ndx, ndx) at plan
    steps 0 .. S-1 (S = the longest duration + 1; steps past a plan's end are its hold).
    """

    def __init__(self, timed, sensor, noise):
        src = timed.tables(sensor, noise, 1).source
        K, J = timed.n_goals, timed.grid.n_durations
        S = max(timed.grid.durations) + 1
        self.source, self.steps = src, S
        self.durations = np.asarray(timed.grid.durations, dtype=float)
        m, nd = src.m, src.ndx
        self.y, self.H = np.empty((K, J, S, m)), np.empty((K, J, S, m, nd))
        self.F, self.Q = np.empty((K, J, S, nd, nd)), np.empty((K, J, S, nd, nd))
        for j in range(J):
            for s in range(S):
                self.y[:, j, s], self.H[:, j, s], self.F[:, j, s], self.Q[:, j, s] = src.step(j, s)

    def blend(self, goal, duration, onset, t: int):
        """``(ȳ, H, F, Q, at rest)`` of each particle at frame t, (N, ...) each.

        :param goal: (N,) ints; ``duration``, ``onset``: (N,) frames (real).
        """
        tau = (t - onset) / duration
        D = self.durations
        hi = np.clip(np.searchsorted(D, duration), 1, len(D) - 1)
        lo = hi - 1
        w = np.clip(np.log(duration / D[lo]) / np.log(D[hi] / D[lo]), 0.0, 1.0)
        out = []
        for table in (self.y, self.H, self.F, self.Q):
            parts = []
            for j in (lo, hi):
                s = np.clip(np.rint(np.maximum(tau, 0.0) * D[j]).astype(int), 0, self.steps - 1)
                parts.append(table[goal, j, s])
            wb = w.reshape(-1, *(1,) * (parts[0].ndim - 1))
            out.append((1 - wb) * parts[0] + wb * parts[1])
        return (*out, tau < 0)


def continuous_scores(timed, sensor, noise, observed, goal, duration_s, onset_s, phase=None):
    """Per-particle predictive log-likelihoods, means and Cholesky factors of every frame.

    :param goal: (N,) goal indices; ``duration_s``, ``onset_s``: (N,) seconds.
    :param phase: the :class:`PhaseTables` (built if None).
    :returns: ``(ll (N, n), means (N, n, m), L (N, n, m, m))`` as float64 tensors.
    """
    phase = PhaseTables(timed, sensor, noise) if phase is None else phase
    src = phase.source
    y, seen = as_observations(observed, sensor.dim)
    y, seen = y.numpy(), seen.numpy()
    goal = np.asarray(goal, dtype=np.int64).reshape(-1)
    d = np.asarray(duration_s, dtype=float).reshape(-1) / timed.dt
    o = np.asarray(onset_s, dtype=float).reshape(-1) / timed.dt
    N, n, m, nd = goal.shape[0], y.shape[0], src.m, src.ndx
    if not (d.shape[0] == N and o.shape[0] == N):
        raise ValueError(
            f"continuous_scores: goal, duration and onset need one value per particle, got shapes "
            f"{goal.shape}, {d.shape}, {o.shape}"
        )
    if np.any(d <= 0) or np.any(o < 0):
        raise ValueError("continuous_scores: durations must be > 0 and onsets >= 0")
    if np.any(o > 0) and timed.rest is None:
        raise ValueError("continuous_scores: the start is not a rest state, so onsets must be 0")
    ll, means, Ls = np.zeros((N, n)), np.empty((N, n, m)), np.empty((N, n, m, m))
    delta = np.zeros((N, nd))
    P = np.broadcast_to(src.P0, (N, nd, nd)).copy()
    R = src.R
    for t in range(n):
        yb, H, F, Q, rest = phase.blend(goal, d, o, t)
        if timed.rest is not None and rest.any():
            yb[rest], H[rest], F[rest], Q[rest] = src.rest_y, src.rest_H, src.rest_F, src.rest_Q
        means[:, t], Ls[:, t], ll[:, t], delta, P = kalman_step(delta, P, yb, H, F, Q, R, y[t], seen[t])
    return torch.from_numpy(ll), torch.from_numpy(means), torch.from_numpy(Ls)


def continuous_timed_goal_model(scene, observed, timed, phase: PhaseTables | None = None):
    """Goal, a continuous duration and onset (seconds), then every observed frame (module docstring).

    :param timed: the scene's :class:`~.plans.TimedPlans`; its grid gives the Fitts-law medians
        (``grid.mean_times``), ``σ`` and the largest onset.
    :param phase: the :class:`PhaseTables` of ``timed`` (pass one to share it across runs).
    :returns: ``(goal, duration_s, onset_s)``.
    """
    grid = timed.grid
    if grid.mean_times is None:
        raise ValueError(
            "continuous_timed_goal_model: the grid has no prior medians (build it with TimingGrid.build)"
        )
    goal = pyro.sample(scene.goal_name, scene.goal_distribution())
    mu = torch.as_tensor(grid.mean_times, dtype=torch.float64).log()[goal]
    duration = pyro.sample(DURATION_S, dist.LogNormal(mu, grid.log_std))
    max_onset = max(grid.onsets) * grid.dt
    if max_onset > 0:
        onset = pyro.sample(
            ONSET_S,
            dist.Uniform(
                torch.tensor(0.0, dtype=torch.float64), torch.tensor(max_onset, dtype=torch.float64)
            ),
        )
    else:
        onset = torch.zeros_like(duration)
    batch = torch.broadcast_shapes(goal.shape, duration.shape, onset.shape)
    flat = lambda v: v.expand(batch).reshape(-1).numpy()  # noqa: E731
    if phase is None:
        phase = PhaseTables(timed, scene.sensor, scene.motion_noise)
    _, loc, tril = continuous_scores(
        timed, scene.sensor, scene.motion_noise, observed, flat(goal), flat(duration), flat(onset), phase
    )
    y, seen = as_observations(observed, scene.sensor.dim)
    loc, tril = loc.reshape(*batch, *loc.shape[1:]), tril.reshape(*batch, *tril.shape[1:])
    for t in range(y.shape[0]):
        with pyro.poutine.mask(mask=seen[t]):
            pyro.sample(
                f"{scene.observation_name}_{t}",
                dist.MultivariateNormal(loc[..., t, :], scale_tril=tril[..., t, :, :], validate_args=False),
                obs=y[t],
            )
    return goal, duration, onset


def _weighted_quantiles(values, log_weights, qs):
    v = torch.as_tensor(values).double().reshape(-1).numpy()
    lw = torch.as_tensor(log_weights).double().reshape(-1).numpy()
    w = np.exp(lw - lw.max())
    order = np.argsort(v)
    cdf = np.cumsum(w[order]) / w.sum()
    return [float(v[order][min(int(np.searchsorted(cdf, q)), len(v) - 1)]) for q in qs]


def continuous_timing_summary(posterior, grid, level: float = 0.9) -> dict:
    """:func:`~.program.timing_summary` of the continuous model from a sampler's
    :class:`~ppl_ige.inference.Posterior`: weighted means and central ``level`` intervals of the
    particles' duration and onset (seconds); ``grid`` holds only the range the prior came from."""
    if not 0 < level < 1:
        raise ValueError(f"continuous_timing_summary: level must be in (0, 1), got {level}")
    if not posterior.samples or DURATION_S not in posterior.samples:
        raise ValueError(
            "continuous_timing_summary: needs the weighted samples of importance sampling or SMC"
        )
    lw = posterior.log_weights
    tails = ((1 - level) / 2, 1 - (1 - level) / 2)
    out = {"model": "continuous", "level": level}
    for key, site in (("duration_s", DURATION_S), ("onset_s", ONSET_S)):
        if site in posterior.samples:
            out[key] = {
                "mean": float(posterior.mean(site)),
                "interval": _weighted_quantiles(posterior.samples[site], lw, tails),
            }
        else:
            out[key] = {"mean": 0.0, "interval": [0.0, 0.0]}
    out["arrival_s"] = {"mean": out["duration_s"]["mean"] + out["onset_s"]["mean"]}
    dur_s, on_s = grid.seconds()
    out["grid"] = {"durations_s": dur_s.tolist(), "onsets_s": on_s.tolist()}
    return out
