"""The observation-independent part of the trajectory EKF, and its content-keyed memo.

Linearized around the plan's nominal states, the filter's covariances, innovation
covariances and Kalman gains do not depend on the observations
(:mod:`ppl_ige.distributions.trajectory` gives the model): a :class:`Precomputation`
holds them for one (plan, sensor, noise, frames), and :func:`precompute` builds one or
serves it from a store the caller owns, keyed by content (:func:`precomputation_key`), so
two equal plans built separately share one precomputation and a changed plan never
reads another's. Without a store it is built by :data:`ekf_precomputation`, an effectful
operation of type ``"ekf_precomputation"``: under ``ppl_ige.handlers.cache()`` (which
memoizes it by default, keyed by the same content) a model that scores the same plans
again, frame after frame or run after run, computes it once; with no handler it is
computed and nothing is kept.
"""

from __future__ import annotations

import math
from typing import MutableMapping, NamedTuple

import numpy as np
import torch
from pyro.poutine.runtime import effectful

from ..handlers.fingerprint import fingerprint
from .kalman import covariance_step, symmetrized
from .sensors import DTYPE, MotionNoise, diagonal_covariance

__all__ = [
    "Precomputation", "Schedule", "precompute", "precomputation_key", "ekf_precomputation",
    "gaussian_log_density",
]

_MAX_SCHEDULES = 64  # patterns of lost frames one precomputation keeps


def gaussian_log_density(z, logdet, m: int):
    """``log N(e; 0, S)`` from the whitened innovation ``z = L⁻¹ e`` and ``logdet = Σ log diag L``
    (``S = L Lᵀ``): ``-|z|²/2 - logdet - (m/2) log 2π``.

    :param z: (..., m).
    :param logdet: (...).
    :param m: the dimension.
    :returns: (...).
    """
    return -0.5 * (z**2).sum(-1) - logdet - 0.5 * m * math.log(2 * math.pi)


class Schedule(NamedTuple):
    """The observation-independent part of the filter for one pattern of lost frames.

    Arrays are indexed by frame t (leading dim), then the plan's batch dims ``*b``.

    :param L: ``(n, *b, m, m)`` Cholesky factor of the innovation covariance ``S_t``.
    :param Linv: ``(n, *b, m, m)`` its inverse.
    :param logdet: ``(n, *b)`` ``Σ log diag L`` (half the log-determinant of ``S_t``).
    :param G: ``(n, *b, nx, m)`` Kalman gains (0 where the frame is lost).
    :param P: ``(n, *b, nx, nx)`` predicted covariances ``P_{t|t-1}``.
    """

    L: torch.Tensor
    Linv: torch.Tensor
    logdet: torch.Tensor
    G: torch.Tensor
    P: torch.Tensor


class Precomputation:
    """``ȳ_t``, ``H_t`` at the nominal states, ``F_t``, ``Q_t``, and the schedule with every frame seen.

    With the plan's arrays (float64 tensors) ``X`` ``(*b, T+1, nx)``, ``A`` ``(*b, T, nx, nx)``,
    ``B`` ``(*b, T, nx, nu)``, ``K`` ``(*b, T, nu, nx)``: ``F_t = A_t + B_t K_t``,
    ``Q_t = B_t Σu B_tᵀ + Σx``, ``P_0 = Σ0`` for ``t < frames - 1``. Attributes are indexed
    by frame first: ``Xbar`` ``(n, *b, nx)``, ``ybar`` ``(n, *b, m)``, ``H`` ``(n, *b, m, nx)``, ``F``
    and ``Q`` ``(n-1, *b, nx, nx)``, ``Bs`` ``(n-1, *b, nx, nu)``, ``P0`` ``(*b, nx, nx)``, ``R`` (m, m),
    ``full`` the :class:`Schedule` of n seen frames. Its only mutable part is a bounded
    memo of the schedules of other patterns of lost frames (:meth:`schedule`).

    :param X, A, B, K: the plan's arrays as float64 tensors.
    :param sensor: the observation model (``observe``/``jacobian`` or ``observe_and_jacobian``,
        ``covariance``, ``dim``).
    :param noise: the :class:`~ppl_ige.distributions.sensors.MotionNoise`.
    :param frames: n, the number of observed frames (states ``x_0 .. x_{n-1}``).
    """

    def __init__(self, X, A, B, K, sensor, noise: MotionNoise, frames: int):
        nx, nu = A.shape[-1], B.shape[-1]
        self.batch_shape = X.shape[:-2]
        self.frames, self.nx, self.m = frames, nx, sensor.dim
        Xn = X[..., :frames, :]
        self.Xbar = Xn.movedim(-2, 0)
        if hasattr(sensor, "observe_and_jacobian"):
            ybar, H = sensor.observe_and_jacobian(Xn)
        else:
            ybar, H = sensor.observe(Xn), sensor.jacobian(Xn)
        self.ybar = torch.as_tensor(ybar, dtype=DTYPE).movedim(-2, 0)
        self.H = torch.as_tensor(H, dtype=DTYPE).movedim(-3, 0)
        steps = frames - 1
        self.F = (A[..., :steps, :, :] + B[..., :steps, :, :] @ K[..., :steps, :, :]).movedim(-3, 0)
        Su = diagonal_covariance(noise.control_std, nu, "MotionNoise control_std")
        Sx = diagonal_covariance(noise.state_std, nx, "MotionNoise state_std")
        self.Bs = B[..., :steps, :, :].movedim(-3, 0)
        self.Q = symmetrized(self.Bs @ Su @ self.Bs.transpose(-1, -2) + Sx)
        self.P0 = diagonal_covariance(noise.initial_std, nx, "MotionNoise initial_std").expand(
            *self.batch_shape, nx, nx)
        self.R = torch.as_tensor(sensor.covariance, dtype=DTYPE)
        self.su, self.sx = torch.diagonal(Su).sqrt(), torch.diagonal(Sx).sqrt()
        self.s0 = torch.diagonal(self.P0.reshape(-1, nx, nx)[0]).sqrt()
        self._np = dict(H=self.H.numpy(), F=self.F.numpy(), Q=self.Q.numpy(), R=self.R.numpy(),
                        P0=self.P0.numpy().copy())
        self._schedules: dict[bytes, Schedule] = {}
        self._full_np = None
        self.full = None
        self.full = self.schedule(torch.ones(frames, dtype=torch.bool))

    def schedule(self, seen: torch.Tensor) -> Schedule:
        """Covariances and gains for frames ``0..len(seen)-1`` with this pattern of lost frames.

        The covariance recursion of the Kalman filter, :func:`~.kalman.covariance_step` per frame
        (its numpy backend: several times faster than torch on these tiny batched matrices).
        It restarts from the full schedule's covariance at the first lost frame.

        :param seen: (n,) bool, n <= frames.
        :returns: the :class:`Schedule`.
        """
        key = seen.numpy().tobytes()
        if key in self._schedules:
            return self._schedules[key]
        n = len(seen)
        if self.full is not None and bool(seen.all()):
            f = self.full
            return Schedule(f.L[:n], f.Linv[:n], f.logdet[:n], f.G[:n], f.P[:n])
        H, F, Q, R = self._np["H"], self._np["F"], self._np["Q"], self._np["R"]
        b, m, nx = tuple(self.batch_shape), self.m, self.nx
        L = np.empty((n, *b, m, m))
        Linv = np.empty((n, *b, m, m))
        G = np.zeros((n, *b, nx, m))
        Ps = np.empty((n, *b, nx, nx))
        start, P = 0, self._np["P0"]
        if self._full_np is not None:
            lost = np.flatnonzero(~seen.numpy())
            start = int(lost[0]) if len(lost) else n
            f = self._full_np
            L[:start], Linv[:start], G[:start], Ps[:start] = (a[:start] for a in f)
            if start < n:
                P = f[3][start]
        seen_np = seen.numpy()
        for t in range(start, n):
            predict = t + 1 < self.frames
            step = covariance_step(P, H[t], R, F[t] if predict else None, Q[t] if predict else None,
                                   bool(seen_np[t]))
            L[t], Linv[t], Ps[t] = step.L, step.Linv, P
            if seen_np[t]:
                G[t] = step.gain
            P = step.P_next if predict else step.P_filtered
        if self._full_np is None:
            self._full_np = (L, Linv, G, Ps)
        logdet = np.log(np.diagonal(L, axis1=-2, axis2=-1)).sum(-1)
        sched = Schedule(*(torch.from_numpy(a) for a in (L, Linv, logdet, G, Ps)))
        if len(self._schedules) < _MAX_SCHEDULES:
            self._schedules[key] = sched
        return sched

    def innovations(self, y: torch.Tensor, seen: torch.Tensor, sched: Schedule):
        """Predicted observations and innovations along the data.

        ``ŷ_{t|t-1} = ȳ_t + H_t δ̂_{t|t-1}``, ``δ̂_{t|t} = δ̂_{t|t-1} + G_t e_t`` (no update where
        lost), ``δ̂_{t+1|t} = F_t δ̂_{t|t}``.

        :param y: (n, m) observations (lost rows finite placeholders).
        :param seen: (n,) bool.
        :param sched: the :class:`Schedule` of ``seen``.
        :returns: ``ŷ`` ``(n, *b, m)`` and ``e = y - ŷ`` ``(n, *b, m)``.
        """
        n, b = y.shape[0], tuple(self.batch_shape)
        ybar, H, F = self.ybar.numpy(), self._np["H"], self._np["F"]
        G, yv, seen_np = sched.G.numpy(), y.numpy(), seen.numpy()
        delta = np.zeros((*b, self.nx))
        means = np.empty((n, *b, self.m))
        for t in range(n):
            means[t] = ybar[t] + (H[t] @ delta[..., None])[..., 0]
            if seen_np[t]:
                delta = delta + (G[t] @ (yv[t] - means[t])[..., None])[..., 0]
            if t + 1 < n:
                delta = (F[t] @ delta[..., None])[..., 0]
        means = torch.from_numpy(means)
        return means, y.reshape(n, *(1,) * len(b), self.m) - means


def precomputation_key(X, A, B, K, sensor, noise: MotionNoise, frames: int) -> str:
    """The content key of a precomputation.

    A fingerprint (:func:`ppl_ige.handlers.fingerprint`) of the plan's arrays, the sensor's
    ``cache_key()``, the noise and the number of frames: equal plans built separately
    share a key, a plan with one changed entry does not.

    :returns: a hex digest.
    """
    return fingerprint(("TrajectoryLikelihood.precompute", X, A, B, K, sensor, noise, int(frames)))


def precompute(X, A, B, K, sensor, noise: MotionNoise, frames: int,
               store: MutableMapping | None = None) -> Precomputation:
    """A :class:`Precomputation`, memoized in ``store`` by :func:`precomputation_key`.

    :param X, A, B, K: the plan's arrays as float64 tensors (see :class:`Precomputation`).
    :param sensor: the observation model; with a ``store`` it needs a ``cache_key()``.
    :param noise: the motion noise.
    :param frames: the number of observed frames.
    :param store: a mapping the caller owns (a dict, or ``ppl_ige.handlers.cache``'s
        ``.store``), read and written under the content key; None: :data:`ekf_precomputation`
        (memoized by an active ``cache`` handler, else computed and not kept).
    :returns: the precomputation.
    """
    if store is None:
        return ekf_precomputation(X, A, B, K, sensor, noise, frames)
    key = precomputation_key(X, A, B, K, sensor, noise, frames)
    hit = store.get(key)
    if hit is None:
        hit = store[key] = Precomputation(X, A, B, K, sensor, noise, frames)
    return hit


def _build_precomputation(X, A, B, K, sensor, noise: MotionNoise, frames: int) -> Precomputation:
    """Build a :class:`Precomputation` (the default implementation of :data:`ekf_precomputation`)."""
    return Precomputation(X, A, B, K, sensor, noise, frames)


ekf_precomputation = effectful(_build_precomputation, type="ekf_precomputation")
"""The EKF's observation-independent precomputation as an effect (arguments of :class:`Precomputation`):
``ppl_ige.handlers.cache`` memoizes it by the content of its arguments."""
