"""The filter of every timing hypothesis at once: per-frame predictive log-likelihoods.

Hypothesis (goal k, duration index j, onset o) scores frame t by the extended Kalman filter
of :mod:`ppl_ige.distributions.trajectory` over its assembled closed loop
(:meth:`~.plans.TimedPlans.assembled`): the hold at the start until o, the plan, the hold at
its end. Two passes give the same numbers:

* every frame seen: the tables of :mod:`.tables` (covariances shared by all onsets), one
  shared filter over the start hold in absolute time, then one batched product per plan
  step for all (k, j, o) (:func:`timed_scores` picks it);
* some frame lost: the covariance recursion runs per hypothesis (a lost frame falls at a
  different plan step for each onset), batched over goals and onsets.

Both return absolute-time arrays: entry ``[k, j, o, t]`` is ``log p(y_t | y_{0:t-1}, k, j, o)``.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import torch

from ppl_ige.distributions import as_observations
from ppl_ige.distributions.kalman import covariance_step

__all__ = ["TimedScores", "timed_scores"]


class TimedScores(NamedTuple):
    """Per-frame scores of every timing hypothesis, absolute frames last.

    :param log_likelihoods: (K, J, O, n) ``log p(y_t | y_{0:t-1}, hypothesis)``, 0 where lost.
    :param means: (K, J, O, n, m) the predicted observations, or None (not asked for).
    :param scale_trils: (K, J, O, n, m, m) Cholesky factors of the innovation covariances, or None.
    """

    log_likelihoods: torch.Tensor
    means: torch.Tensor | None
    scale_trils: torch.Tensor | None


def timed_scores(timed, sensor, noise, observed, predictive: bool = False) -> TimedScores:
    """Score observed frames under every hypothesis of ``timed`` (module docstring).

    :param timed: the :class:`~.plans.TimedPlans`.
    :param sensor: the observation model; ``noise``: the motion noise the observer assumes.
    :param observed: (n, m) frames, NaN rows lost.
    :param predictive: also return the predictive means and Cholesky factors (for a Pyro model).
    :returns: :class:`TimedScores`.
    """
    y, seen = as_observations(observed, sensor.dim)
    y, seen = y.numpy(), seen.numpy()
    n = y.shape[0]
    if n == 0:
        raise ValueError("timed_scores: no frames")
    tables = timed.tables(sensor, noise, n)
    if seen.all():
        return _all_seen(timed, tables, y, predictive)
    return _with_lost(timed, tables.source, y, seen, predictive)


def _gauss(z, logdet, m):
    return -0.5 * (z**2).sum(-1) - logdet - 0.5 * m * math.log(2 * math.pi)


def kalman_step(delta, P, ybar, H, F, Q, R, y, seen):
    """One frame of the linearized filter, batched over any leading dimensions.

    The covariances by :func:`~ppl_ige.distributions.kalman.covariance_step` (``S = H P Hᵀ + R =
    L Lᵀ``, ``W = L⁻¹ H P``); along the data: the predictive mean ``ŷ = ȳ + H δ̂``, the frame's
    log-likelihood ``log N(y; ŷ, S)`` (0 where not ``seen``), the update ``δ̂ += Wᵀ L⁻¹ (y - ŷ)``
    (where seen) and the prediction ``δ̂ ← F δ̂``.

    :param delta: (..., ndx) ``δ̂_{t|t-1}``; ``P``: (..., ndx, ndx) its covariance.
    :param ybar: (..., m); ``H``: (..., m, ndx); ``F``, ``Q``: (..., ndx, ndx); ``R``: (m, m).
    :param y: (..., m) the frame (finite where seen); ``seen``: bool, broadcastable to (...).
    :returns: ``(ŷ, L, log-likelihood, δ̂_{t+1|t}, P_{t+1|t})``.
    """
    step = covariance_step(P, H, R, F, Q, seen)
    L = step.L
    mean = ybar + (H @ delta[..., None])[..., 0]
    z = (step.Linv @ (y - mean)[..., None])[..., 0]
    seen = np.asarray(seen)
    ll = np.where(seen, _gauss(z, np.log(np.diagonal(L, axis1=-2, axis2=-1)).sum(-1), R.shape[0]), 0.0)
    delta = delta + np.where(seen[..., None], (step.W.swapaxes(-1, -2) @ z[..., None])[..., 0], 0.0)
    delta = (F @ delta[..., None])[..., 0]
    return mean, L, ll, delta, step.P_next


def _absolute(onsets, n, rest, plan):
    """``out[..., o, t] = rest[t]`` for t < onset o, else ``plan[..., o, t - o]``.

    :param rest: (n, *e) the start hold's per-frame values, or None (no frame before an onset
        is read); ``plan``: (K, J, O, steps, *e), steps >= n - min(onsets).
    """
    out = np.empty((*plan.shape[:3], n, *plan.shape[4:]), dtype=plan.dtype)
    o_min = int(np.min(onsets))
    for i, o in enumerate(int(v) for v in onsets):
        first = min(o, n)
        if first:
            out[:, :, i, :first] = 0.0 if rest is None else rest[:first]
        if first < n:
            out[:, :, i, first:] = plan[:, :, i, : n - first] if o >= o_min else 0.0
    return out


def _all_seen(timed, tables, y, predictive):
    onsets = np.asarray(timed.grid.onsets)
    n, (K, J) = y.shape[0], (timed.n_goals, timed.grid.n_durations)
    m, nd = tables.m, tables.ndx
    o_min = int(onsets.min())
    rest_ll = rest_mean = None
    delta_at = np.zeros((n + 1, nd))
    if timed.rest is not None:
        last = min(n, int(onsets.max()))
        rest_ll, rest_mean = np.zeros(n), np.zeros((n, m))
        d = np.zeros(nd)
        v = np.empty(nd + m)
        for t in range(last):
            delta_at[t] = d
            v[:nd], v[nd:] = d, y[t] - tables.rest_y
            out = v @ tables.rest_Mt
            rest_ll[t] = _gauss(out[:m], tables.rest_logdet, m)
            rest_mean[t] = y[t] - tables.rest_L @ out[:m]
            d = out[m:]
        delta_at[last:] = d
    steps = n - o_min
    ypad = np.concatenate([y, np.zeros((int(onsets.max()) + 1, m))])
    O = len(onsets)
    Ys = ypad[onsets[None, :] + np.arange(steps)[:, None]]  # (steps, O, m)
    V = np.empty((steps, K, J, O, nd + m))  # [δ̂_s, y_{o+s} - ȳ_s]
    np.subtract(Ys[:, None, None], tables.ybar_by_step[:steps, :, :, None, :], out=V[..., nd:])
    V[0, ..., :nd] = delta_at[np.minimum(onsets, n)][None, None]
    out = np.empty((steps, K, J, O, m + nd))  # [z_s, δ̂_{s+1}]
    Mt = tables.Mt_by_step
    for s in range(steps):
        np.matmul(V[s], Mt[s], out=out[s])
        if s + 1 < steps:
            V[s + 1, ..., :nd] = out[s, ..., m:]
    z = out[..., :m]
    ll = -0.5 * np.einsum("skjoi,skjoi->kjos", z, z) - tables.logdet[:, :, :steps, None].swapaxes(2, 3)
    z_all = z.transpose(1, 2, 3, 0, 4) if predictive else None
    ll -= tables.log_norm
    ll_abs = _absolute(onsets, n, rest_ll, ll)
    if not predictive:
        return TimedScores(torch.from_numpy(ll_abs), None, None)
    Lp = np.broadcast_to(tables.L[:, :, None, :steps], (K, J, len(onsets), steps, m, m))
    L_abs = _absolute(onsets, n, None if rest_ll is None else np.broadcast_to(tables.rest_L, (n, m, m)), Lp)
    z_abs = _absolute(onsets, n, None if rest_ll is None else np.zeros((n, m)), z_all)
    means = y[None, None, None] - (L_abs @ z_abs[..., None])[..., 0]
    if rest_mean is not None:
        before = (np.arange(n)[None, :] < onsets[:, None])[None, None, :, :, None]
        means = np.where(before, rest_mean[None, None, None], means)
    return TimedScores(
        torch.from_numpy(ll_abs), torch.from_numpy(means), torch.from_numpy(np.ascontiguousarray(L_abs))
    )


def _with_lost(timed, src, y, seen, predictive):
    """The covariance recursion per hypothesis, batched over goals and onsets (a lost frame
    falls at a different plan step for each onset)."""
    onsets = np.asarray(timed.grid.onsets)
    n, (K, J), O = y.shape[0], (timed.n_goals, timed.grid.n_durations), len(onsets)
    m, nd, R = src.m, src.ndx, src.R
    rest_ll = rest_mean = rest_L = None
    delta_at = np.zeros((n + 1, nd))
    P_at = np.broadcast_to(src.P0, (n + 1, nd, nd)).copy()
    if timed.rest is not None:
        rest_ll, rest_mean, rest_L = np.zeros(n), np.zeros((n, m)), np.zeros((n, m, m))
        d, P = np.zeros(nd), src.P0.copy()
        H, F, Q, yb = src.rest_H, src.rest_F, src.rest_Q, src.rest_y
        last = min(n, int(onsets.max()))
        for t in range(last):
            delta_at[t], P_at[t] = d, P
            rest_mean[t], rest_L[t], rest_ll[t], d, P = kalman_step(d, P, yb, H, F, Q, R, y[t], seen[t])
        delta_at[last:], P_at[last:] = d, P
    o_min = int(onsets.min())
    steps = n - o_min
    ypad = np.concatenate([y, np.zeros((int(onsets.max()) + 1, m))])
    seenpad = np.concatenate([seen, np.zeros(int(onsets.max()) + 1, bool)])
    ll = np.zeros((K, J, O, steps))
    means = np.zeros((K, J, O, steps, m)) if predictive else None
    Ls = np.zeros((K, J, O, steps, m, m)) if predictive else None
    first = np.minimum(onsets, n)
    for j in range(J):
        d = np.broadcast_to(delta_at[first][None], (K, O, nd)).copy()
        P = np.broadcast_to(P_at[first][None], (K, O, nd, nd)).copy()
        for s in range(steps):
            yb, H, F, Q = src.step(j, s)
            yb, H, F, Q = yb[:, None], H[:, None], F[:, None], Q[:, None]
            ok = seenpad[onsets + s][None, :]  # (1, O)
            mean, L, ll[:, j, :, s], d, P = kalman_step(d, P, yb, H, F, Q, R, ypad[onsets + s][None], ok)
            if predictive:
                means[:, j, :, s], Ls[:, j, :, s] = mean, L
    ll_abs = _absolute(onsets, n, rest_ll, ll)
    if not predictive:
        return TimedScores(torch.from_numpy(ll_abs), None, None)
    return TimedScores(
        torch.from_numpy(ll_abs),
        torch.from_numpy(_absolute(onsets, n, rest_mean, means)),
        torch.from_numpy(np.ascontiguousarray(_absolute(onsets, n, rest_L, Ls))),
    )
