"""The observation-independent part of the timed filter, in plan time.

For a hypothesis (goal k, duration index j, onset o) the filter of
:mod:`ppl_ige.distributions.trajectory` runs over the hold at the start until frame o, then
over the plan and the hold at its end. With every frame seen and the filter starting at the
start hold's stationary predicted covariance ``P_∞`` (the person has been at rest for a
while: the filter's Riccati fixed point, scipy's DARE solver), the covariance stays ``P_∞``
through the rest, so at the onset every hypothesis of (k, j) enters its plan with the same
covariance whatever o is. Its covariances, innovation covariances and gains are then a
function of the plan time ``s = t - o`` alone: one table per (k, j), shared by every onset.

At plan step s with ``S = H P Hᵀ + R = L Lᵀ`` and gain ``G = P Hᵀ S⁻¹``, the filter's
innovation and next prediction are affine in ``v = [δ̂_{s|s-1}, y - ȳ_s]``:

    z = L⁻¹ (y - ȳ_s - H δ̂)          = [-L⁻¹H,      L⁻¹] v     (whitened innovation)
    δ̂_{s+1|s} = F (δ̂ + G (y - ȳ_s - Hδ̂)) = [F(I - GH),  FG ] v

so the table stores that one (m + ndx) x (ndx + m) matrix per step, and a step of every
onset of every (k, j) is one batched matrix product (:mod:`.likelihood`).
"""

from __future__ import annotations

import math

import numpy as np
import torch
from scipy.linalg import solve_discrete_are

from ppl_ige.distributions.kalman import covariance_step, symmetrized
from ppl_ige.distributions.sensors import diagonal_covariance

__all__ = ["TimedTables", "stationary_covariance"]


def stationary_covariance(F, Q, H, R, tol: float = 1e-12, max_iterations: int = 100000) -> np.ndarray:
    """The Kalman filter's stationary predicted covariance for ``δ' = F δ + w``, ``w ~ N(0, Q)``,
    ``y = H δ + m``, ``m ~ N(0, R)``: ``P = F P Fᵀ - F P Hᵀ (H P Hᵀ + R)⁻¹ H P Fᵀ + Q``.

    scipy's DARE solver, or the Riccati iteration from ``Q`` where it fails.
    """
    try:
        P = solve_discrete_are(F.T, H.T, Q, R)
        if np.all(np.isfinite(P)):
            return symmetrized(P)
    except (np.linalg.LinAlgError, ValueError):
        pass
    P = Q.copy()
    for _ in range(max_iterations):
        P_new = covariance_step(P, H, R, F, Q).P_next
        if np.abs(P_new - P).max() <= tol * max(np.abs(P_new).max(), 1e-300):
            return P_new
        P = P_new
    return P


def _observe(sensor, X):
    X = torch.as_tensor(X, dtype=torch.float64)
    if hasattr(sensor, "observe_and_jacobian"):
        h, H = sensor.observe_and_jacobian(X)
    else:
        h, H = sensor.observe(X), sensor.jacobian(X)
    return np.asarray(h, dtype=float), np.asarray(H, dtype=float)


class StepSource:
    """Per plan step s of duration index j, for the K goals: ``ȳ_s`` (K, m), ``H_s`` (K, m, ndx),
    ``F_s`` (K, ndx, ndx), ``Q_s`` (K, ndx, ndx); steps s >= D are the hold at the plan's end.

    :param timed: the :class:`~.plans.TimedPlans`.
    :param sensor: the observation model.
    :param noise: the :class:`~ppl_ige.distributions.MotionNoise`.
    """

    def __init__(self, timed, sensor, noise):
        self.timed = timed
        plan0 = timed.plans[0]
        self.nu, self.ndx = plan0.B.shape[-1], plan0.A.shape[-1]
        self.Su = diagonal_covariance(noise.control_std, self.nu, "MotionNoise control_std").numpy()
        self.Sx = diagonal_covariance(noise.state_std, self.ndx, "MotionNoise state_std").numpy()
        self.R = np.asarray(sensor.covariance, dtype=float)
        self.m = self.R.shape[0]
        K, J = timed.n_goals, timed.grid.n_durations
        self.plan_obs = [_observe(sensor, p.states[:, : p.controls.shape[-2]]) for p in timed.plans]
        hy, hH = _observe(sensor, timed.holds.states)
        self.hold_y, self.hold_H = hy.reshape(K, J, self.m), hH.reshape(K, J, self.m, self.ndx)
        hF = timed.holds.A + timed.holds.B @ timed.holds.gains
        self.hold_F = hF.reshape(K, J, self.ndx, self.ndx)
        self.hold_Q = self._q(timed.holds.B).reshape(K, J, self.ndx, self.ndx)
        self.plan_F = [p.A + p.B @ p.gains for p in timed.plans]
        self.plan_Q = [self._q(p.B) for p in timed.plans]
        if timed.rest is not None:
            r = timed.rest
            self.rest_y, self.rest_H = (a[0] for a in _observe(sensor, r.states))
            self.rest_F = (r.A + r.B @ r.gains)[0]
            self.rest_Q = self._q(r.B)[0]
            self.P0 = stationary_covariance(self.rest_F, self.rest_Q, self.rest_H, self.R)
        else:
            self.P0 = diagonal_covariance(noise.initial_std, self.ndx, "MotionNoise initial_std").numpy()

    def _q(self, B):
        return symmetrized(B @ self.Su @ B.swapaxes(-1, -2) + self.Sx)

    def step(self, j: int, s: int):
        """``(ȳ, H, F, Q)`` of every goal at plan step s of duration index j."""
        D = self.timed.grid.durations[j]
        if s < D:
            y, H = self.plan_obs[j]
            return y[:, s], H[:, s], self.plan_F[j][:, s], self.plan_Q[j][:, s]
        return self.hold_y[:, j], self.hold_H[:, j], self.hold_F[:, j], self.hold_Q[:, j]


class TimedTables:
    """The fused per-step matrices of every (goal, duration) in plan time (module docstring).

    :param timed: the :class:`~.plans.TimedPlans`.
    :param sensor: the observation model.
    :param noise: the motion noise the observer assumes.
    :param frames: plan steps tabled (the longest recording it serves).

    Attributes (float64 numpy): ``Mt`` (K, J, S, ndx + m, m + ndx) the transposed fused
    matrices (``v @ Mt = [z, δ̂_next]``), ``ybar`` (K, J, S, m), ``L`` (K, J, S, m, m),
    ``logdet`` (K, J, S) ``Σ log diag L``; ``Mt_by_step`` and ``ybar_by_step`` the same with
    the step axis first (contiguous per step, for the filter's loop); for the start hold
    ``rest_Mt``, ``rest_y``, ``rest_L``, ``rest_logdet``; ``source`` the :class:`StepSource`.
    """

    def __init__(self, timed, sensor, noise, frames: int):
        src = self.source = StepSource(timed, sensor, noise)
        K, J, S, m, nd = timed.n_goals, timed.grid.n_durations, int(frames), src.m, src.ndx
        self.frames, self.m, self.ndx = S, m, nd
        self.Mt = np.empty((K, J, S, nd + m, m + nd))
        self.ybar = np.empty((K, J, S, m))
        self.L = np.empty((K, J, S, m, m))
        self.logdet = np.empty((K, J, S))
        P = np.broadcast_to(src.P0, (K, J, nd, nd)).copy()
        for s in range(S):  # every duration at once: the recursions are independent across j
            y, H, F, Q = (np.stack(parts, axis=1) for parts in zip(*(src.step(j, s) for j in range(J))))
            Mt, L, P = self._fused(P, H, F, Q, src.R)
            self.Mt[:, :, s], self.L[:, :, s], self.ybar[:, :, s] = Mt, L, y
        self.logdet = np.log(np.diagonal(self.L, axis1=-2, axis2=-1)).sum(-1)
        self.Mt_by_step = np.ascontiguousarray(self.Mt.transpose(2, 0, 1, 3, 4))
        self.ybar_by_step = np.ascontiguousarray(self.ybar.transpose(2, 0, 1, 3))
        if timed.rest is not None:
            Mt, L, _ = self._fused(src.P0[None], src.rest_H[None], src.rest_F[None], src.rest_Q[None], src.R)
            self.rest_Mt, self.rest_L, self.rest_y = Mt[0], L[0], src.rest_y
            self.rest_logdet = float(np.log(np.diagonal(L[0])).sum())
        self.log_norm = 0.5 * m * math.log(2 * math.pi)

    @staticmethod
    def _fused(P, H, F, Q, R):
        """One step of the covariance recursion (:func:`~ppl_ige.distributions.kalman.covariance_step`,
        batched over the leading axes): the fused matrices (transposed), ``L`` and ``P_{s+1|s}``."""
        step = covariance_step(P, H, R, F, Q)
        Linv, G = step.Linv, step.gain  # G = P Hᵀ S⁻¹
        I = np.eye(P.shape[-1])
        FG = F @ G
        top = np.concatenate([-(Linv @ H), Linv], axis=-1)  # z
        bottom = np.concatenate([F @ (I - G @ H), FG], axis=-1)  # δ̂ next
        Mt = np.concatenate([top, bottom], axis=-2).swapaxes(-1, -2)
        return Mt, step.L, step.P_next
