"""Optimal control with learned local models (Kumar, Todorov & Levine 2016; Levine & Abbeel 2014).

A planner for bodies whose dynamics the agent does not know: it improves a time-varying
linear-Gaussian controller ``p(u_t | x_t) = N(K_t x_t + k_t, Σ_t)`` from its own trials.
Each iteration

1. runs N rollouts of the current controller on the body (the real MuJoCo physics);
2. fits, at every step t, linear-Gaussian dynamics ``x_{t+1} ~ N(F_t [x_t; u_t] + f_t, S_t)``
   by regression under a normal-inverse-Wishart prior taken from a Gaussian mixture over
   all pooled ``(x_t, u_t, x_{t+1})`` of recent rollouts (guided policy search's
   ``DynamicsPriorGMM``: the prior carries the fit when N is far below the dimension);
3. improves the controller by LQG under a trust region ``KL(p_new || p_old) <= ε`` on the
   trajectory distribution: the Lagrangian ``E[Σ c] + η (KL - ε)`` is minimised by the
   maximum-entropy LQR solution for the cost ``c/η - log p_old(u|x)``, with the dual
   variable η found by a bracketing search in log space until ``|KL - ε| < 0.1 ε``
   (η is raised where ``Q_uu`` is not positive definite);
4. adapts the step ``ε`` from the improvement the old model predicted against the one the
   new model measures (Levine & Abbeel 2014, §3.1; multiplier clipped to 0.01..10).

:class:`LearnedLocalModels` is the planner object behind ``ppl_ige.plan``
(``ige.plan(body, task, planner=LearnedLocalModels(...))``) and returns a
:class:`LocalModelsPlan` with the same ``states / controls / gains / A / B`` fields an iLQG
plan has, so the EKF likelihood (``ppl_ige.distributions.TrajectoryLikelihood``) scores
observed behaviour under a learned skill exactly as under a planned one.

A task is either an exact quadratic with ``horizon`` (T), ``expansion() -> (C (T+1, nz, nz),
c (T+1, nz), c0 (T+1,))`` (the cost ``l_t(z) = 1/2 z'C_t z + c_t'z + c0_t`` in
``z = [x; u]``, the last row a function of x only) and ``total_cost(states, controls)``
(``ppl_ige.models.manipulation.QuadraticTask``), or any task of the iLQG protocol
(:mod:`ppl_ige.planning.tasks`, e.g. ``ReachTask``), expanded to second order about the
latest rollouts' mean at every iteration, with the horizon ``body.horizon``. A body needs ``nx, nu, start`` and
``closed_loop(x0, U, K, X_ref, noise)`` (:class:`ppl_ige.physics.Body`), or
``rollout_policy(x0, policy, T) -> (states, controls)``, or ``step(x, u) -> x'``.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

import numpy as np
from scipy.special import logsumexp

__all__ = [
    "GaussianMixture",
    "fit_gaussian_mixture",
    "LinearGaussianDynamics",
    "LinearGaussianController",
    "fit_dynamics",
    "niw_posterior",
    "trajectory_distribution",
    "expected_cost",
    "trajectory_kl",
    "lqg_backward",
    "kl_constrained_update",
    "step_multiplier",
    "NotPositiveDefinite",
    "LearnedLocalModels",
    "LocalModelsPlan",
    "IterationRecord",
]


def _sym(a):
    return 0.5 * (a + np.swapaxes(a, -1, -2))


def _check_finite(name, a):
    a = np.asarray(a, float)
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: contains NaN or infinite values")
    return a


# --------------------------------------------------------------------------------------------
# Gaussian mixture (EM), the source of the dynamics prior
# --------------------------------------------------------------------------------------------


@dataclass
class GaussianMixture:
    """A Gaussian mixture: ``weights`` (K,), ``means`` (K, D), ``covariances`` (K, D, D)."""

    weights: np.ndarray
    means: np.ndarray
    covariances: np.ndarray

    def log_responsibilities(self, points) -> np.ndarray:
        """``log p(k | z_i)`` (n, K) for points (n, D)."""
        logp = self._log_joint(np.atleast_2d(points))
        return logp - logsumexp(logp, axis=1, keepdims=True)

    def log_density(self, points) -> np.ndarray:
        """``log p(z_i)`` (n,)."""
        return logsumexp(self._log_joint(np.atleast_2d(points)), axis=1)

    def _log_joint(self, z):
        K, D = self.means.shape
        L = np.linalg.cholesky(self.covariances)
        Linv = np.linalg.inv(L)
        W = np.transpose(Linv, (2, 0, 1)).reshape(D, K * D)
        sol = (z @ W).reshape(len(z), K, D) - np.einsum("kij,kj->ki", Linv, self.means)
        maha = np.sum(sol**2, axis=2).T
        logdet = 2 * np.log(np.diagonal(L, axis1=1, axis2=2)).sum(1)
        return (np.log(self.weights)[:, None] - 0.5 * (maha + logdet[:, None] + D * np.log(2 * np.pi))).T

    def moment_match(self, weights) -> tuple[np.ndarray, np.ndarray]:
        """Mean (D,) and covariance (D, D) of the mixture reweighted by ``weights`` (K,)."""
        w = np.asarray(weights, float) / np.sum(weights)
        mu = w @ self.means
        d = self.means - mu
        sigma = np.einsum("k,kij->ij", w, self.covariances) + np.einsum("k,ki,kj->ij", w, d, d)
        return mu, _sym(sigma)


def _kmeans_pp(z, K, rng):
    centres = [z[rng.integers(len(z))]]
    d2 = np.sum((z - centres[0]) ** 2, 1)
    for _ in range(1, K):
        p = d2 / d2.sum() if d2.sum() > 0 else np.full(len(z), 1 / len(z))
        centres.append(z[rng.choice(len(z), p=p)])
        d2 = np.minimum(d2, np.sum((z - centres[-1]) ** 2, 1))
    return np.stack(centres)


def fit_gaussian_mixture(
    points,
    n_components: int,
    max_iter: int = 50,
    tol: float = 1e-4,
    min_variance: float = 1e-4,
    rng=None,
    init: GaussianMixture | None = None,
) -> GaussianMixture:
    """Fit a full-covariance Gaussian mixture to ``points`` (n, D) by EM.

    The data are standardized per coordinate first (coordinates of any scale, e.g. joint
    angles and velocities, get comparable weight), each component's covariance is
    regularized by ``min_variance`` (in standardized units) so it stays positive definite
    with fewer points than dimensions, and the result is mapped back to the data's units.
    Initialization: k-means++ centres, or ``init`` (a previous fit, warm start).
    """
    z = _check_finite("fit_gaussian_mixture points", points)
    if z.ndim != 2 or len(z) < 2:
        raise ValueError(f"fit_gaussian_mixture: points must be (n >= 2, D), got shape {z.shape}")
    K = int(n_components)
    if K < 1:
        raise ValueError(f"fit_gaussian_mixture: n_components must be >= 1, got {n_components}")
    K = min(K, len(z))
    rng = np.random.default_rng(rng)
    n, D = z.shape
    centre = z.mean(0)
    scale = z.std(0)
    scale = np.where(scale > 1e-12, scale, 1.0)
    zs = (z - centre) / scale
    eye = np.eye(D)
    if init is not None and init.means.shape == (K, D):
        means = (init.means - centre) / scale
        covs = init.covariances / np.outer(scale, scale) + min_variance * eye
        gmm = GaussianMixture(np.asarray(init.weights, float), means, _sym(covs))
        resp = np.exp(gmm.log_responsibilities(zs))
    else:
        centres = _kmeans_pp(zs, K, rng)
        d2 = ((zs[:, None, :] - centres[None]) ** 2).sum(-1)
        resp = np.zeros((n, K))
        resp[np.arange(n), d2.argmin(1)] = 1.0
    outer = (zs[:, :, None] * zs[:, None, :]).reshape(n, D * D)
    prev = -np.inf
    for _ in range(max_iter):
        nk = resp.sum(0) + 1e-10
        weights = nk / n
        means = (resp.T @ zs) / nk[:, None]
        second = (resp.T @ outer).reshape(K, D, D) / nk[:, None, None]
        covs = second - means[:, :, None] * means[:, None, :] + min_variance * eye
        gmm = GaussianMixture(weights, means, _sym(covs))
        logp = gmm._log_joint(zs)
        ll = logsumexp(logp, axis=1)
        resp = np.exp(logp - ll[:, None])
        total = ll.mean()
        if total - prev < tol:
            break
        prev = total
    return GaussianMixture(gmm.weights, gmm.means * scale + centre, gmm.covariances * np.outer(scale, scale))


# --------------------------------------------------------------------------------------------
# Linear-Gaussian dynamics and controllers
# --------------------------------------------------------------------------------------------


@dataclass
class LinearGaussianDynamics:
    """``x_{t+1} ~ N(F_t [x_t; u_t] + f_t, S_t)`` for t < T, and ``x_0 ~ N(x0_mean, x0_cov)``.

    ``F`` (T, nx, nx+nu), ``f`` (T, nx), ``S`` (T, nx, nx), ``x0_mean`` (nx,), ``x0_cov`` (nx, nx).
    """

    F: np.ndarray
    f: np.ndarray
    S: np.ndarray
    x0_mean: np.ndarray
    x0_cov: np.ndarray

    @property
    def nx(self) -> int:
        return self.F.shape[1]

    @property
    def nu(self) -> int:
        return self.F.shape[2] - self.F.shape[1]

    @property
    def horizon(self) -> int:
        return self.F.shape[0]


@dataclass
class LinearGaussianController:
    """``u_t ~ N(K_t x_t + k_t, cov_t)``: ``K`` (T, nu, nx), ``k`` (T, nu), ``cov`` (T, nu, nu)."""

    K: np.ndarray
    k: np.ndarray
    cov: np.ndarray

    @property
    def horizon(self) -> int:
        return self.K.shape[0]

    def cholesky(self) -> np.ndarray:
        return np.linalg.cholesky(self.cov)

    def precision(self) -> np.ndarray:
        return np.linalg.inv(self.cov)

    @classmethod
    def constant(cls, u, std, nx: int, T: int) -> "LinearGaussianController":
        """The open-loop controller ``u_t ~ N(u, std^2 I)`` at every step."""
        u = np.asarray(u, float)
        nu = u.shape[-1]
        std = np.broadcast_to(np.asarray(std, float), (nu,))
        return cls(np.zeros((T, nu, nx)), np.tile(u, (T, 1)), np.tile(np.diag(std**2), (T, 1, 1)))


def niw_posterior(points, prior_mean, prior_cov, strength: float = 1.0):
    """Posterior mean (D,) and covariance (D, D) of a Gaussian fitted to ``points`` (N, D)
    under a normal-inverse-Wishart prior centred on ``prior_mean, prior_cov``.

    With ``m = n0 = strength`` pseudo-observations and ``Φ = strength * prior_cov`` (GPS's
    ``DynamicsPriorGMM`` with ``strength`` 1), the sample mean ``x̄`` and scatter
    ``N S``:  ``μ = (N x̄ + m μ0) / (N + m)``,
    ``Σ = (N S + Φ + N m / (N + m) (x̄ - μ0)(x̄ - μ0)') / (N + n0)``.
    ``Σ`` is positive definite whenever ``prior_cov`` is, whatever N (even N = 1).
    """
    z = np.atleast_2d(points)
    N = len(z)
    m = n0 = float(strength)
    xbar = z.mean(0)
    d = z - xbar
    scatter = d.T @ d
    dm = xbar - prior_mean
    mu = (N * xbar + m * prior_mean) / (N + m)
    sigma = (scatter + m * prior_cov + (N * m / (N + m)) * np.outer(dm, dm)) / (N + n0)
    return mu, _sym(sigma)


def fit_dynamics(
    states,
    controls,
    prior: GaussianMixture | None = None,
    strength: float = 1.0,
    regularization: float = 1e-8,
    x0_regularization: float = 1e-8,
) -> LinearGaussianDynamics:
    """Per-step linear-Gaussian dynamics from N rollouts: states (N, T+1, nx), controls (N, T, nu).

    At each t the joint Gaussian of ``z = [x_t, u_t, x_{t+1}]`` is the normal-inverse-Wishart
    posterior (:func:`niw_posterior`) whose prior is the mixture ``prior`` moment-matched
    under the mean responsibilities of the step's N points (GPS, Levine & Abbeel 2014 §3.3;
    without a prior, the plain sample moments). Conditioning gives
    ``F = Σ_yz Σ_zz^-1``, ``f = μ_y - F μ_z``, ``S = Σ_yy - F Σ_zy`` (a Schur complement,
    positive definite with the prior's help). ``regularization`` is added to the ``[x, u]``
    block's diagonal, ``x0_regularization`` to the start state's covariance.
    """
    X = _check_finite("fit_dynamics states", states)
    U = _check_finite("fit_dynamics controls", controls)
    if X.ndim != 3 or U.ndim != 3 or X.shape[0] != U.shape[0] or X.shape[1] != U.shape[1] + 1:
        raise ValueError(
            f"fit_dynamics: expected states (N, T+1, nx) and controls (N, T, nu), got {X.shape} and {U.shape}"
        )
    if prior is None and X.shape[0] < 2:
        raise ValueError("fit_dynamics: one rollout needs a prior (pass a GaussianMixture)")
    N, T1, nx = X.shape
    T, nu = T1 - 1, U.shape[2]
    nz = nx + nu
    F = np.empty((T, nx, nz))
    f = np.empty((T, nx))
    S = np.empty((T, nx, nx))
    for t in range(T):
        pts = np.concatenate([X[:, t], U[:, t], X[:, t + 1]], axis=1)
        if prior is None:
            mu = pts.mean(0)
            d = pts - mu
            sigma = d.T @ d / N
        else:
            w = np.exp(prior.log_responsibilities(pts)).mean(0)
            mu0, sigma0 = prior.moment_match(w)
            mu, sigma = niw_posterior(pts, mu0, sigma0, strength)
        sigma[:nz, :nz] += regularization * np.eye(nz)
        Szz, Szy, Syy = sigma[:nz, :nz], sigma[:nz, nz:], sigma[nz:, nz:]
        Ft = np.linalg.solve(Szz, Szy).T
        F[t] = Ft
        f[t] = mu[nz:] - Ft @ mu[:nz]
        S[t] = _sym(Syy - Ft @ Szy)
    x0 = X[:, 0]
    x0_cov = np.cov(x0.T, bias=True).reshape(nx, nx) if N > 1 else np.zeros((nx, nx))
    return LinearGaussianDynamics(F, f, S, x0.mean(0), _sym(x0_cov) + x0_regularization * np.eye(nx))


def trajectory_distribution(dyn: LinearGaussianDynamics, ctrl: LinearGaussianController):
    """Gaussian marginals of ``z_t = [x_t; u_t]`` under ``ctrl`` and ``dyn``.

    Returns ``mu`` (T+1, nz) and ``sigma`` (T+1, nz, nz); row T holds ``x_T`` (controls zero).
    ``μ_{x,t+1} = F_t μ_{z,t} + f_t``, ``Σ_{x,t+1} = F_t Σ_{z,t} F_t' + S_t``.
    """
    T, nx, nu = dyn.horizon, dyn.nx, dyn.nu
    nz = nx + nu
    mu = np.zeros((T + 1, nz))
    sigma = np.zeros((T + 1, nz, nz))
    mx, Sx = dyn.x0_mean.copy(), dyn.x0_cov.copy()
    for t in range(T + 1):
        mu[t, :nx], sigma[t, :nx, :nx] = mx, Sx
        if t == T:
            break
        K = ctrl.K[t]
        mu[t, nx:] = K @ mx + ctrl.k[t]
        SxK = Sx @ K.T
        sigma[t, :nx, nx:] = SxK
        sigma[t, nx:, :nx] = SxK.T
        sigma[t, nx:, nx:] = K @ SxK + ctrl.cov[t]
        mx = dyn.F[t] @ mu[t] + dyn.f[t]
        Sx = _sym(dyn.F[t] @ sigma[t] @ dyn.F[t].T + dyn.S[t])
    return mu, sigma


def expected_cost(C, c, c0, mu, sigma) -> float:
    """``E[Σ_t l_t(z_t)]`` for quadratic ``l_t(z) = 1/2 z'C_t z + c_t'z + c0_t`` under Gaussian
    marginals ``N(mu_t, sigma_t)``: ``Σ_t l_t(μ_t) + 1/2 tr(C_t Σ_t)``."""
    quad = 0.5 * np.einsum("ti,tij,tj->t", mu, C, mu) + np.einsum("ti,ti->t", c, mu) + c0
    return float(np.sum(quad + 0.5 * np.einsum("tij,tji->t", C, sigma)))


def trajectory_kl(new: LinearGaussianController, old: LinearGaussianController, mu, sigma) -> float:
    """``KL(p_new || p_old)`` of trajectory distributions that share their dynamics:
    ``Σ_t E_{x_t ~ N(μ_t, Σ_t)} KL(p_new(u|x_t) || p_old(u|x_t))`` with the state marginals of
    the new controller (``mu``, ``sigma`` from :func:`trajectory_distribution`, rows t < T).

    For one step, with ``ΔK = K - K̄``, ``Δk = k - k̄``, ``P̄ = Σ̄^-1``:
    ``1/2 [tr(P̄ Σ) - nu + log|Σ̄| - log|Σ| + (ΔK μ + Δk)' P̄ (ΔK μ + Δk) + tr(ΔK' P̄ ΔK Σ_x)]``.
    """
    T, nu, nx = new.K.shape
    mx, Sx = mu[:T, :nx], sigma[:T, :nx, :nx]
    Lold = np.linalg.cholesky(old.cov)
    Pold = np.linalg.inv(old.cov)
    logdet_old = 2 * np.log(np.diagonal(Lold, axis1=1, axis2=2)).sum(1)
    logdet_new = np.linalg.slogdet(new.cov)[1]
    dK = new.K - old.K
    dm = np.einsum("tij,tj->ti", dK, mx) + new.k - old.k
    kl = 0.5 * (
        np.einsum("tij,tji->t", Pold, new.cov)
        - nu
        + logdet_old
        - logdet_new
        + np.einsum("ti,tij,tj->t", dm, Pold, dm)
        + np.einsum("tij,tjk,tki->t", np.swapaxes(dK, 1, 2) @ Pold, dK, Sx)
    )
    return float(np.sum(kl))


class NotPositiveDefinite(np.linalg.LinAlgError):
    """``Q_uu`` of the LQG backward pass is not positive definite at this η."""


def lqg_backward(
    dyn: LinearGaussianDynamics,
    C,
    c,
    old: LinearGaussianController,
    eta: float,
) -> LinearGaussianController:
    """The maximum-entropy LQG controller for the cost ``l_t / η - log p_old(u_t | x_t)``.

    Backward Riccati recursion in absolute coordinates (``z = [x; u]``, dynamics
    ``x' = F z + f``): ``Q_zz = C_t/η + M'P̄M + F'V_xx F``, ``q_z = c_t/η - M'P̄k̄ + F'(V_xx f + v_x)``
    with ``M = [-K̄, I]``; the new controller is ``K = -Q_uu^-1 Q_ux``, ``k = -Q_uu^-1 q_u``,
    ``cov = Q_uu^-1`` (Levine & Abbeel 2014, Eq. 2-3). Raises :class:`NotPositiveDefinite`
    if some ``Q_uu`` is not positive definite.
    """
    T, nx, nu = dyn.horizon, dyn.nx, dyn.nu
    nz = nx + nu
    Pold = np.linalg.inv(old.cov)
    K = np.empty((T, nu, nx))
    k = np.empty((T, nu))
    cov = np.empty((T, nu, nu))
    Vxx = C[T, :nx, :nx] / eta
    vx = c[T, :nx] / eta
    M = np.zeros((nu, nz))
    M[:, nx:] = np.eye(nu)
    for t in range(T - 1, -1, -1):
        M[:, :nx] = -old.K[t]
        MP = M.T @ Pold[t]
        Ft = dyn.F[t]
        FV = Ft.T @ Vxx
        Qzz = _sym(C[t] / eta + MP @ M + FV @ Ft)
        qz = c[t] / eta - MP @ old.k[t] + FV @ dyn.f[t] + Ft.T @ vx
        Quu, Qux, qu = Qzz[nx:, nx:], Qzz[nx:, :nx], qz[nx:]
        try:
            L = np.linalg.cholesky(Quu)
        except np.linalg.LinAlgError as e:
            raise NotPositiveDefinite(f"Q_uu not positive definite at t={t}, eta={eta:.3g}") from e
        Linv = np.linalg.solve(L, np.eye(nu))
        Quu_inv = Linv.T @ Linv
        K[t] = -Quu_inv @ Qux
        k[t] = -Quu_inv @ qu
        cov[t] = _sym(Quu_inv)
        Vxx = _sym(Qzz[:nx, :nx] + Qux.T @ K[t])
        vx = qz[:nx] + Qux.T @ k[t]
    return LinearGaussianController(K, k, cov)


def kl_constrained_update(
    dyn: LinearGaussianDynamics,
    C,
    c,
    old: LinearGaussianController,
    epsilon: float,
    eta: float = 1.0,
    eta_min: float = 1e-8,
    eta_max: float = 1e16,
    tol: float = 0.1,
    max_iter: int = 60,
):
    """LQG step under ``KL(p_new || p_old) <= epsilon``: the dual variable η by bracketing.

    ``KL(η)`` falls as η grows (η → ∞ returns ``p_old``). Starting from ``eta``, the search
    expands by factors of 10 until η brackets ``ε``, then bisects in log space until
    ``|KL - ε| < tol ε``; where ``Q_uu`` is not positive definite η counts as too small.
    If even ``eta_min`` gives ``KL < ε`` the constraint is inactive and that controller is
    returned. Returns ``(controller, eta, kl)``; the controller always satisfies
    ``KL <= (1 + tol) ε`` (the most-improving one found within the bound).
    """
    if not np.isfinite(epsilon) or epsilon <= 0:
        raise ValueError(f"kl_constrained_update: epsilon must be positive, got {epsilon}")
    lo, hi = eta_min, eta_max
    eta = float(np.clip(eta, eta_min, eta_max))
    best = None
    for _ in range(max_iter):
        try:
            new = lqg_backward(dyn, C, c, old, eta)
            mu, sigma = trajectory_distribution(dyn, new)
            kl = trajectory_kl(new, old, mu, sigma)
        except (NotPositiveDefinite, np.linalg.LinAlgError):
            new, kl = None, np.inf
        if new is not None and kl <= (1 + tol) * epsilon and (best is None or eta < best[1]):
            best = (new, eta, kl)
        if new is not None and abs(kl - epsilon) < tol * epsilon:
            break
        if kl > epsilon:
            lo = eta
            if eta >= eta_max:
                break
            eta = eta * 10 if hi >= eta_max else np.sqrt(lo * hi)
        else:
            hi = eta
            if eta <= eta_min:
                break
            eta = eta / 10 if lo <= eta_min else np.sqrt(lo * hi)
        eta = float(np.clip(eta, eta_min, eta_max))
    if best is None:
        return old, eta_max, 0.0
    return best


# --------------------------------------------------------------------------------------------
# The planner
# --------------------------------------------------------------------------------------------


@dataclass
class IterationRecord:
    """One learning iteration: the sample cost of the controller that ran, the KL step taken
    (``epsilon``), the dual variable, the KL reached, and seconds spent rolling out, fitting
    (mixture + dynamics) and in LQG."""

    cost: float
    epsilon: float
    eta: float
    kl: float
    predicted_cost: float
    seconds_rollouts: float
    seconds_fitting: float
    seconds_lqg: float


@dataclass
class LocalModelsPlan:
    """A learned skill: the final controller and the local models fitted to its rollouts.

    ``states`` (T+1, nx) and ``controls`` (T, nu) are the mean trajectory under the final
    controller and model, ``gains`` (T, nu, nx) its feedback ``K_t`` (so ``u = controls_t +
    gains_t (x - states_t)``), ``A`` (T, nx, nx) and ``B`` (T, nx, nu) the learned dynamics'
    ``F_t = [A_t, B_t]``. ``costs`` is the mean sample cost of the initial controller and
    after every iteration (len iterations + 1); ``samples`` the final batch of rollouts.
    """

    states: np.ndarray
    controls: np.ndarray
    gains: np.ndarray
    A: np.ndarray
    B: np.ndarray
    controller: LinearGaussianController = field(repr=False)
    dynamics: LinearGaussianDynamics = field(repr=False)
    costs: list
    history: list = field(repr=False)
    sample_states: np.ndarray = field(repr=False)
    sample_controls: np.ndarray = field(repr=False)

    @property
    def horizon(self) -> int:
        return self.controls.shape[0]

    @property
    def cost(self) -> float:
        return self.costs[-1]


def _rollouts(body, x0, ctrl: LinearGaussianController, n: int, rng):
    """N closed-loop rollouts of ``u = K x + k + chol(cov) ε``.

    Returns states (n, T+1, nx) and the applied (clamped) controls (n, T, nu)."""
    T, nu = ctrl.k.shape
    chol = ctrl.cholesky()
    noise = np.einsum("tij,ntj->nti", chol, rng.standard_normal((n, T, nu)))
    if hasattr(body, "closed_loop"):
        zeros = np.zeros((n, T + 1, len(x0)))
        return body.closed_loop(
            np.tile(x0, (n, 1)), np.tile(ctrl.k, (n, 1, 1)), np.tile(ctrl.K, (n, 1, 1, 1)), zeros, noise
        )
    Xs, Us = [], []
    for i in range(n):
        policy = lambda t, x, i=i: ctrl.K[t] @ x + ctrl.k[t] + noise[i, t]
        if hasattr(body, "rollout_policy"):
            X, U = body.rollout_policy(x0, policy, T)
        else:
            X, U = np.empty((T + 1, len(x0))), np.empty((T, nu))
            X[0] = x0
            for t in range(T):
                U[t] = policy(t, X[t])
                X[t + 1] = body.step(X[t], U[t])
        Xs.append(X)
        Us.append(U)
    return np.stack(Xs), np.stack(Us)


class _TaskCost:
    """The cost interface the learner needs, over either kind of task.

    A task with ``expansion()`` (an exact quadratic, e.g. ``QuadraticTask``) is used as is.
    A task of the iLQG protocol (``cost(body, X, U, idx)``, ``derivatives(...)``, e.g.
    ``ReachTask``) is expanded to second order about the mean of the latest rollouts, as in
    guided policy search; the constants are set so the expansion's total equals the task's
    cost at that mean. The horizon is ``task.horizon`` or else ``body.horizon``.
    """

    def __init__(self, body, task):
        self.body, self.task = body, task
        self.exact = hasattr(task, "expansion")
        horizon = getattr(task, "horizon", None)
        self.horizon = int(horizon if horizon is not None else body.horizon)
        if self.exact:
            C, c, *rest = task.expansion()
            c0 = rest[0] if rest else np.zeros(len(C))
            self._fixed = (np.asarray(C, float), np.asarray(c, float), np.asarray(c0, float))

    def total_cost(self, X, U) -> np.ndarray:
        if hasattr(self.task, "total_cost"):
            return np.asarray(self.task.total_cost(X, U), float)
        return np.asarray(self.task.cost(self.body, X, U, np.zeros(len(X), dtype=int)), float)

    def expansion(self, X, U):
        """``(C, c, c0)`` of the cost about the mean of rollouts X (N, T+1, nx), U (N, T, nu)."""
        if self.exact:
            return self._fixed
        xm, um = X.mean(0, keepdims=True), U.mean(0, keepdims=True)
        lx, lu, lxx, luu, lux = self.task.derivatives(self.body, xm, um, np.zeros(1, dtype=int))
        T, nx, nu = um.shape[1], xm.shape[2], um.shape[2]
        nz = nx + nu
        C = np.zeros((T + 1, nz, nz))
        g = np.zeros((T + 1, nz))
        C[:, :nx, :nx] = lxx[0]
        C[:T, nx:, nx:] = luu[0]
        C[:T, nx:, :nx] = lux[0]
        C[:T, :nx, nx:] = np.swapaxes(lux[0], 1, 2)
        g[:, :nx] = lx[0]
        g[:T, nx:] = lu[0]
        z = np.zeros((T + 1, nz))
        z[:, :nx] = xm[0]
        z[:T, nx:] = um[0]
        c = g - np.einsum("tij,tj->ti", C, z)
        c0 = np.zeros(T + 1)
        c0[-1] = self.total_cost(xm, um)[0] - np.sum(
            0.5 * np.einsum("ti,tij,tj->t", z, C, z) + np.einsum("ti,ti->t", c, z)
        )
        return C, c, c0


@dataclass(frozen=True)
class LearnedLocalModels:
    """The learned-local-models planner: ``planner(body, task) -> LocalModelsPlan``.

    :param iterations: learning iterations (each: rollouts, fit, one KL-bounded LQG step).
    :param samples: rollouts per iteration (N); the data budget is ``samples * (iterations + 1)``.
    :param kl_step: base KL step per time step; ``ε = kl_step * T * multiplier``.
    :param init_std: exploration std of the initial controller (control units).
    :param init_controls: the initial controller's mean control (nu,), default ``body.u_rest``.
    :param prior_strength: pseudo-observations of the mixture prior (GPS: 1).
    :param pooled_rollouts: how many recent rollouts the mixture is fitted to.
    :param samples_per_cluster: cluster count ``= clip(pooled points / this, 2, max_clusters)``.
    :param max_clusters: at most this many mixture components.
    :param seed: seed of the exploration noise and the mixture's initialization.
    :param progress: show a tqdm progress bar on stderr.

    Calling it runs the learning loop (:meth:`learn`) and returns the final plan; pass
    ``callback(i, record)`` to watch each iteration.
    """

    iterations: int = 10
    samples: int = 5
    kl_step: float = 0.2
    init_std: float = 0.2
    init_controls: tuple | None = None
    prior_strength: float = 1.0
    pooled_rollouts: int = 20
    samples_per_cluster: int = 20
    max_clusters: int = 50
    seed: int = 0
    progress: bool = False

    def __post_init__(self):
        if int(self.iterations) != self.iterations or self.iterations < 0:
            raise ValueError(f"LearnedLocalModels: iterations must be an integer >= 0, got {self.iterations}")
        if int(self.samples) != self.samples or self.samples < 1:
            raise ValueError(f"LearnedLocalModels: samples must be an integer >= 1, got {self.samples}")
        for name in ("kl_step", "init_std", "prior_strength"):
            v = getattr(self, name)
            if not np.isfinite(v) or v <= 0:
                raise ValueError(f"LearnedLocalModels: {name} must be positive, got {v}")

    def cache_key(self):
        return (
            "LearnedLocalModels",
            *(getattr(self, f.name) for f in dataclasses.fields(self) if f.name != "progress"),
        )

    def __call__(self, body, task, start=None, callback=None, **_):
        return self.learn(body, task, start=start, callback=callback)

    def initial_controller(self, body, horizon: int) -> LinearGaussianController:
        """``u_t ~ N(u0, init_std^2 I)``: u0 is ``init_controls``, else ``body.u_rest`` (a
        body's resting control), else zero (hold still, for a gravity-compensated body)."""
        if self.init_controls is not None:
            u0 = np.asarray(self.init_controls, float)
        else:
            u0 = np.asarray(getattr(body, "u_rest", np.zeros(body.nu)), float)
        if u0.shape != (body.nu,):
            raise ValueError(
                f"LearnedLocalModels: init_controls must have shape ({body.nu},), got {u0.shape}"
            )
        return LinearGaussianController.constant(u0, self.init_std, body.nx, horizon)

    def learn(self, body, task, start=None, callback=None) -> LocalModelsPlan:
        """Run the learning loop; see the module docstring for the four steps."""
        rng = np.random.default_rng(self.seed)
        cost_fn = _TaskCost(body, task)
        T = cost_fn.horizon
        x0 = np.asarray(body.start if start is None else start, float)
        if x0.shape != (body.nx,):
            raise ValueError(f"LearnedLocalModels: start must have shape ({body.nx},), got {x0.shape}")
        ctrl = self.initial_controller(body, T)
        step_mult, eta = 1.0, 1.0
        pool_X, pool_U = [], []
        gmm = None
        costs, history = [], []
        previous = None
        bar = None
        if self.progress:
            from tqdm.auto import tqdm

            bar = tqdm(
                total=self.iterations + 1, desc=f"learning {getattr(task, 'name', 'task')}", leave=False
            )
        for i in range(self.iterations + 1):
            t0 = time.perf_counter()
            X, U = _rollouts(body, x0, ctrl, self.samples, rng)
            cost = float(np.mean(cost_fn.total_cost(X, U)))
            costs.append(cost)
            t1 = time.perf_counter()
            pool_X = (pool_X + list(X))[-self.pooled_rollouts :]
            pool_U = (pool_U + list(U))[-self.pooled_rollouts :]
            pts = np.concatenate(
                [np.stack(pool_X)[:, :-1], np.stack(pool_U), np.stack(pool_X)[:, 1:]], axis=2
            )
            pts = pts.reshape(-1, pts.shape[-1])
            K = int(np.clip(len(pts) // self.samples_per_cluster, 2, self.max_clusters))
            gmm = fit_gaussian_mixture(
                pts, K, rng=rng, init=gmm if gmm is not None and len(gmm.weights) == K else None
            )
            dyn = fit_dynamics(X, U, prior=gmm, strength=self.prior_strength)
            C, c, c0 = expansion = cost_fn.expansion(X, U)
            t2 = time.perf_counter()
            if previous is not None:
                step_mult = _adapted_step(previous, ctrl, dyn, expansion, step_mult)
            if i == self.iterations:
                history.append(IterationRecord(cost, np.nan, np.nan, np.nan, np.nan, t1 - t0, t2 - t1, 0.0))
                if bar is not None:
                    bar.update()
                break
            epsilon = self.kl_step * T * step_mult
            new, eta, kl = kl_constrained_update(dyn, C, c, ctrl, epsilon, eta=eta)
            mu, sigma = trajectory_distribution(dyn, new)
            predicted = expected_cost(C, c, c0, mu, sigma)
            t3 = time.perf_counter()
            previous = (dyn, ctrl, new, expansion)
            record = IterationRecord(cost, epsilon, eta, kl, predicted, t1 - t0, t2 - t1, t3 - t2)
            history.append(record)
            if callback is not None:
                callback(i, record)
            if bar is not None:
                bar.update()
                bar.set_postfix(cost=f"{cost:.3g}")
            ctrl = new
        if bar is not None:
            bar.close()
        mu, _ = trajectory_distribution(dyn, ctrl)
        nx = body.nx
        return LocalModelsPlan(
            states=mu[:, :nx].copy(),
            controls=mu[:-1, nx:].copy(),
            gains=ctrl.K.copy(),
            A=dyn.F[:, :, :nx].copy(),
            B=dyn.F[:, :, nx:].copy(),
            controller=ctrl,
            dynamics=dyn,
            costs=costs,
            history=history,
            sample_states=X,
            sample_controls=U,
        )


def step_multiplier(
    predicted: float, actual: float, multiplier: float, min_mult: float = 0.01, max_mult: float = 10.0
) -> float:
    """The KL step's new multiplier (GPS ``_stepadjust``; Levine & Abbeel 2014, §3.1).

    ``predicted`` is the improvement the old model promised, ``actual`` the one the model
    fitted to the new rollouts measures. Modelling the cost along the step as a quadratic
    fitted to both, its minimum lies at ``predicted / (2 (predicted - actual))`` of the step
    taken; that factor (clipped to 0.1..5) scales ``multiplier``, kept in ``min_mult..max_mult``.
    """
    factor = predicted / (2.0 * max(1e-4, predicted - actual))
    factor = float(np.clip(factor, 0.1, 5.0))
    return float(np.clip(multiplier * factor, min_mult, max_mult))


def _adapted_step(previous, ctrl, dyn, expansion, multiplier) -> float:
    """:func:`step_multiplier` from ``previous = (old model, old controller, new controller,
    old cost expansion)``: predicted ``E_old[c | p_old] - E_old[c | p_new]``, actual
    ``E_old[c | p_old] - E_new[c | p_new]`` (each expectation under its own model and cost
    expansion)."""
    old_dyn, old_ctrl, new_ctrl, old_expansion = previous
    prev_cost = expected_cost(*old_expansion, *trajectory_distribution(old_dyn, old_ctrl))
    predicted_cost = expected_cost(*old_expansion, *trajectory_distribution(old_dyn, new_ctrl))
    actual_cost = expected_cost(*expansion, *trajectory_distribution(dyn, ctrl))
    return step_multiplier(prev_cost - predicted_cost, prev_cost - actual_cost, multiplier)
