"""The likelihood of an observed trajectory under a plan: an extended Kalman filter.

The report (thrust 1, after Eq. 1) scores an observed reach against a planned one with an
extended Kalman filter over the plan's closed-loop dynamics. With ``x_t = [qpos, qvel]``
and the plan's nominal states ``x̄_t``, controls ``ū_t`` and feedback gains ``K_t``
(deviations ``x_t - x̄_t`` are tangent vectors ``x_t ⊖ x̄_t`` of ``ndx = 2 nv + na``
coordinates where the body has ball or free joints, :mod:`ppl_ige.physics.tangent`):

    u_t     = ū_t + K_t (x_t - x̄_t) + ε_t,         ε_t ~ N(0, Σu)        (noisy controls)
    x_{t+1} = f(x_t, u_t) + n_t,                    n_t ~ N(0, Σx)
    y_t     = h(x_t) + m_t,                         m_t ~ N(0, R)          (tracked sites)

Linearized around the nominal (``A_t = ∂f/∂x``, ``B_t = ∂f/∂u`` from the plan,
``H_t = ∂h/∂x`` from the kinematics' Jacobians), the deviation ``δ_t = x_t - x̄_t`` follows

    δ_{t+1} = F_t δ_t + w_t,   F_t = A_t + B_t K_t,   w_t ~ N(0, Q_t),   Q_t = B_t Σu B_tᵀ + Σx
    y_t     = h(x̄_t) + H_t δ_t + m_t,

and a Kalman filter over it gives the prediction-error decomposition
``log p(y_{0:T}) = Σ_t log N(y_t; ŷ_{t|t-1}, S_t)`` in one O(T) pass. Because the
linearization is around the plan (not the running estimate), the covariances ``P``, ``S``
and Kalman gains do not depend on the observations: they are computed once per plan and
pattern of lost frames, and each new frame costs a few batched matrix-vector products.
A lost frame (a NaN row) skips the measurement update (its covariance path is then
recomputed) and contributes no term. The precomputation (:mod:`.precompute`) is memoized
by content in a store the caller passes (``store=``), e.g. ``ppl_ige.handlers.cache``'s,
so equal plans are prepared once; without one nothing is kept.

``relinearize=True`` gives the textbook EKF instead: ``h`` and ``H`` evaluated at the
predicted state every frame, covariances computed along the data (slower: two kinematics
calls per frame). On the built-in reaching scene the two filters' posteriors over 16
targets differ by about 0.01 in probability and settle on the same frames.

Everything is batched over the plan's batch dimensions (one plan per hypothesised goal),
so under Pyro's parallel enumeration one pass scores every goal.

The filter's tensors are tiny batched matrices: torch's intra-op threads cost more than
they give there, and the library leaves the thread count to the caller, who should run
it under ``ppl_ige.threads.torch_threads(1)``.

Reference: Kalman (1960); the prediction-error decomposition as in Harvey (1989),
*Forecasting, Structural Time Series Models and the Kalman Filter*, §3.4. Modules:
:mod:`.sensors` (noise and observation models), :mod:`.precompute` (the
observation-independent recursion), :mod:`.filter` (the online filter).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import MutableMapping

import numpy as np
import pyro.distributions as dist
import torch
from pyro.distributions import TorchDistribution
from torch.distributions import constraints

from ..protocols import PlanLike, SensorLike, require
from .filter import TrajectoryFilter
from .kalman import covariance_step
from .precompute import gaussian_log_density, precompute
from .sensors import DTYPE, LinearSensor, MotionNoise, Sensor, as_observations

__all__ = [
    "MotionNoise",
    "Sensor",
    "LinearSensor",
    "Frame",
    "TrajectoryLikelihood",
    "TrajectoryFilter",
    "as_observations",
]


class _RealOrLost(constraints.Constraint):
    """Real-valued frames where a NaN row marks a frame the sensor lost."""

    event_dim = 2

    def check(self, value):
        ok = torch.isnan(value) | torch.isfinite(value)
        return ok.flatten(-2).all(-1)


real_or_lost = _RealOrLost()


@dataclass
class Frame:
    """One observed frame, as a Pyro model consumes it (one observed site per frame,
    docs/architecture.md, Sequential models).

    :param t: frame index.
    :param predictive: ``p(y_t | y_{0:t-1}, plan)``, a MultivariateNormal with the plan's
        batch shape and event shape (m,).
    :param y: the observation (m,), or a finite placeholder (zeros) where the frame was lost.
    :param seen: scalar bool tensor: False for a lost frame (mask its site).
    """

    t: int
    predictive: dist.MultivariateNormal
    y: torch.Tensor
    seen: torch.Tensor


def _plan_arrays(plan):
    """The plan's ``states, A, B, gains`` as float64 tensors, checked against each other."""
    t = lambda a: torch.as_tensor(np.asarray(a) if not torch.is_tensor(a) else a, dtype=DTYPE)
    X, A, B, K = t(plan.states), t(plan.A), t(plan.B), t(plan.gains)
    T, ndx, nu = A.shape[-3], A.shape[-1], B.shape[-1]
    if X.shape[-2] != T + 1 or X.shape[-1] < ndx or K.shape[-2:] != (nu, ndx):
        raise ValueError(
            f"TrajectoryLikelihood: inconsistent plan shapes states {tuple(X.shape)}, "
            f"A {tuple(A.shape)}, B {tuple(B.shape)}, gains {tuple(K.shape)}")
    return X, A, B, K


class TrajectoryLikelihood(TorchDistribution):
    """``p(y_{0:n-1} | plan)``: the EKF likelihood of n observed frames under a plan.

    Frame ``t`` observes the plan's state ``x_t`` (``t = 0 .. frames-1``, at most T+1 for a
    plan of horizon T). As a distribution its ``batch_shape`` is the plan's batch shape (one
    entry per goal) and its ``event_shape`` is ``(frames, m)``; ``log_prob`` also accepts a
    prefix of ``k <= frames`` rows (the reach so far) and NaN rows (lost frames).

    The library does not change torch's thread count; callers on tensors this small should
    run it under ``ppl_ige.threads.torch_threads(1)``.

    :param plan: an object with numpy/torch arrays ``states`` ``(*b, T+1, nx)``, ``controls``
        ``(*b, T, nu)``, ``gains`` ``(*b, T, nu, ndx)``, ``A`` ``(*b, T, ndx, ndx)``,
        ``B`` ``(*b, T, ndx, nu)`` (e.g. ``ppl_ige.planning.Plan``).
    :param sensor: the observation model: ``observe(x)``, ``jacobian(x)`` (or both at once from
        ``observe_and_jacobian(x)`` where it has one), ``covariance``
        (:class:`Sensor`, :class:`LinearSensor`).
    :param noise: :class:`MotionNoise` (default: none on the motion, only on the sensor).
    :param frames: the number of observed frames n (default T+1, the plan's states).
    :param relinearize: False (default): linearize the observation around the plan's nominal
        states, so covariances and gains are precomputed and each frame costs a few products.
        True: a textbook EKF measurement update, ``h`` and ``H`` evaluated at the predicted
        state ``x̄_t + δ̂_{t|t-1}`` every frame (two kinematics calls per frame, covariances
        computed along the data); the dynamics stay the plan's closed-loop linearization.
        For a linear sensor the two agree exactly.
    :param store: a mapping the caller owns in which the observation-independent
        precomputation is memoized by content (:func:`~.precompute.precompute`; the sensor
        then needs a ``cache_key()``), e.g. ``cache.store`` of a ``ppl_ige.handlers.cache``;
        None (default): no memo.

    Use in a model, one site per frame::

        track = TrajectoryLikelihood(plan, scene.sensor, scene.motion_noise, store=memo)
        for t, frame in enumerate(track.steps(observed)):
            with poutine.mask(mask=frame.seen):
                pyro.sample(f"hand_{t}", frame.predictive, obs=frame.y)
    """

    arg_constraints = {}
    support = real_or_lost
    has_rsample = False

    def __init__(self, plan: PlanLike, sensor: SensorLike, noise: MotionNoise | None = None,
                 frames: int | None = None, relinearize: bool = False, store: MutableMapping | None = None,
                 validate_args=None):
        noise = MotionNoise() if noise is None else noise
        require(sensor, SensorLike, "TrajectoryLikelihood")
        X, A, B, K = _plan_arrays(plan)
        T = A.shape[-3]
        frames = T + 1 if frames is None else int(frames)
        if not 1 <= frames <= T + 1:
            raise ValueError(f"TrajectoryLikelihood: frames must be in 1..{T + 1} (the plan's states), "
                             f"got {frames}")
        self.plan, self.sensor, self.noise, self.frames = plan, sensor, noise, frames
        self.nx, self.m = A.shape[-1], sensor.dim  # the tangent dimension ndx (= nx for hinges and slides)
        self.relinearize = bool(relinearize)
        self.precomputation = precompute(X, A, B, K, sensor, noise, frames, store)
        super().__init__(batch_shape=X.shape[:-2], event_shape=torch.Size([frames, self.m]),
                         validate_args=validate_args)

    @property
    def plan_batch_shape(self) -> torch.Size:
        """The plan's batch shape ``*b`` (one entry per goal)."""
        return self.precomputation.batch_shape

    # --- the observation-dependent pass ---------------------------------------------------------

    def _check(self, observed) -> tuple[torch.Tensor, torch.Tensor]:
        y, seen = as_observations(observed, self.m)
        if y.shape[0] > self.frames:
            raise ValueError(f"observations: {y.shape[0]} frames, more than the plan's {self.frames}")
        return y, seen

    def log_likelihoods(self, observed) -> torch.Tensor:
        """Per-frame predictive log-likelihoods ``log p(y_t | y_{0:t-1})`` (the prediction-error
        decomposition); their cumulative sum over frames is the log-likelihood of every prefix.

        :param observed: k <= frames rows (k, m) or (k, n_sites, 3); NaN rows are lost frames.
        :returns: ``(*b, k)``, 0 where a frame is lost.
        """
        y, seen = self._check(observed)
        pre = self.precomputation
        if self.relinearize:
            means, L = self._ekf_pass(y, seen)
            e = y.reshape(len(y), *(1,) * len(self.plan_batch_shape), self.m) - means
            z = torch.linalg.solve_triangular(L, e[..., None], upper=False)[..., 0]
            logdet = torch.log(torch.diagonal(L, dim1=-2, dim2=-1)).sum(-1)
        else:
            sched = pre.schedule(seen)
            _, e = pre.innovations(y, seen, sched)
            z = (sched.Linv @ e[..., None])[..., 0]
            logdet = sched.logdet
        ll = gaussian_log_density(z, logdet, self.m)
        ll = torch.where(seen.reshape(-1, *(1,) * len(self.plan_batch_shape)), ll, torch.zeros_like(ll))
        return ll.movedim(0, -1)

    def log_prob(self, value) -> torch.Tensor:
        """``log p(y_{0:k-1} | plan)``.

        :param value: k <= frames observed rows (NaN rows: lost).
        :returns: ``(*b,)``.
        """
        return self.log_likelihoods(value).sum(-1)

    def steps(self, observed) -> list[Frame]:
        """One :class:`Frame` per observed row: its predictive distribution given the earlier frames.

        :param observed: k <= frames rows; NaN rows are lost frames.
        :returns: k frames.
        """
        y, seen = self._check(observed)
        if self.relinearize:
            means, L = self._ekf_pass(y, seen)
        else:
            sched = self.precomputation.schedule(seen)
            (means, _), L = self.precomputation.innovations(y, seen, sched), sched.L
        return [Frame(t, dist.MultivariateNormal(means[t], scale_tril=L[t], validate_args=False),
                      y[t], seen[t]) for t in range(y.shape[0])]

    def ekf_step(self, t: int, delta, P, y_t=None):
        """One relinearized EKF frame: the predictive of ``y_t`` with ``h``, ``H`` at
        ``x̄_t + δ``, then the measurement update (if ``y_t`` is given) and the prediction
        of frame t+1.

        :param t: frame index.
        :param delta: ``(*b, ndx)`` predicted deviation ``δ̂_{t|t-1}`` (tangent space).
        :param P: ``(*b, ndx, ndx)`` its covariance ``P_{t|t-1}``.
        :param y_t: (m,) the observation, or None for a lost frame.
        :returns: ``(h, L, δ̂_{t+1|t}, P_{t+1|t})``: the predictive mean ``(*b, m)``, its Cholesky
            factor ``(*b, m, m)``, the next deviation and covariance.
        """
        pre = self.precomputation
        displaced = getattr(self.sensor, "displaced", None)
        x = pre.Xbar[t] + delta if displaced is None else displaced(pre.Xbar[t], delta)
        h = torch.as_tensor(self.sensor.observe(x), dtype=DTYPE)
        H = torch.as_tensor(self.sensor.jacobian(x), dtype=DTYPE)
        predict = t + 1 < self.frames
        step = covariance_step(P, H, pre.R, pre.F[t] if predict else None, pre.Q[t] if predict else None,
                               y_t is not None)
        if y_t is not None:
            z = torch.linalg.solve_triangular(step.L, (y_t - h)[..., None], upper=False)
            delta = delta + (step.W.transpose(-1, -2) @ z)[..., 0]                # + P Hᵀ S⁻¹ e
        L, P = step.L, step.P_next if predict else step.P_filtered
        if predict:
            delta = (pre.F[t] @ delta[..., None])[..., 0]
        return h, L, delta, P

    def _ekf_pass(self, y: torch.Tensor, seen: torch.Tensor):
        """The relinearized EKF over the observed frames: means ``(n, *b, m)``, Cholesky factors
        ``(n, *b, m, m)``."""
        pre = self.precomputation
        delta = pre.Xbar.new_zeros(*self.plan_batch_shape, self.nx)
        P = pre.P0.clone()
        means, Ls = [], []
        for t in range(y.shape[0]):
            h, L, delta, P = self.ekf_step(t, delta, P, y[t] if bool(seen[t]) else None)
            means.append(h)
            Ls.append(L)
        if not means:
            b = tuple(self.plan_batch_shape)
            return pre.ybar[:0], pre.ybar.new_zeros(0, *b, self.m, self.m)
        return torch.stack(means), torch.stack(Ls)

    def filter(self) -> TrajectoryFilter:
        """:returns: an online filter that takes one frame at a time (:class:`TrajectoryFilter`)."""
        return TrajectoryFilter(self)

    # --- sampling the linearized model ---------------------------------------------------------

    def sample(self, sample_shape=torch.Size()) -> torch.Tensor:
        """Observations drawn from the linearized model.

        :returns: ``(*sample_shape, *b, frames, m)``.
        """
        pre = self.precomputation
        shape = torch.Size(sample_shape) + self.plan_batch_shape
        with torch.no_grad():
            delta = pre.s0 * torch.randn(*shape, self.nx, dtype=DTYPE)
            ys = []
            chol_R = torch.linalg.cholesky(pre.R)
            for t in range(self.frames):
                v = (chol_R @ torch.randn(*shape, self.m, 1, dtype=DTYPE))[..., 0]
                ys.append(pre.ybar[t] + (pre.H[t] @ delta[..., None])[..., 0] + v)
                if t + 1 < self.frames:
                    eps = pre.su * torch.randn(*shape, pre.su.numel(), dtype=DTYPE)
                    w = (pre.Bs[t] @ eps[..., None])[..., 0] + pre.sx * torch.randn(*shape, self.nx,
                                                                                   dtype=DTYPE)
                    delta = (pre.F[t] @ delta[..., None])[..., 0] + w
            return torch.stack(ys, -2)

    def expand(self, batch_shape, _instance=None):
        raise NotImplementedError("TrajectoryLikelihood: plan a batch of goals instead of expanding")
