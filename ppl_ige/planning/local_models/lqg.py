"""KL-bounded LQG on learned linear-Gaussian dynamics (Levine & Abbeel 2014).

The controller ``p(u_t | x_t) = N(K_t x_t + k_t, Σ_t)`` is improved under a trust region
``KL(p_new || p_old) <= ε`` on the trajectory distribution: the Lagrangian
``E[Σ_t l_t] + η (KL - ε)`` is minimised by the maximum-entropy LQR solution for the cost
``l_t / η - log p_old(u_t | x_t)`` (:func:`lqg_backward`), with the dual variable η found
by a bracketing search in log space (:func:`kl_constrained_update`). The step ``ε`` adapts
from the improvement the old model predicted against the one the new model measures
(:func:`step_multiplier`, :func:`adapted_step_multiplier`).

Costs are quadratics in ``z = [x; u]`` given as ``(C, c, c0)``: ``C`` (T+1, nz, nz),
``c`` (T+1, nz), ``c0`` (T+1,), ``l_t(z) = 1/2 z'C_t z + c_t'z + c0_t``, the last row a
function of x only.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..backward import augmented_costs, augmented_dynamics, cholesky_inverse, riccati_sweep
from ._linalg import symmetrized
from .dynamics import LinearGaussianDynamics

__all__ = [
    "LinearGaussianController",
    "trajectory_distribution",
    "expected_cost",
    "trajectory_kl",
    "NotPositiveDefinite",
    "lqg_backward",
    "kl_constrained_update",
    "step_multiplier",
    "adapted_step_multiplier",
]


@dataclass
class LinearGaussianController:
    """``u_t ~ N(K_t x_t + k_t, cov_t)``.

    :param K: (T, nu, nx) the feedback gains.
    :param k: (T, nu) the offsets.
    :param cov: (T, nu, nu) the control covariances (positive definite).
    """

    K: np.ndarray
    k: np.ndarray
    cov: np.ndarray

    @property
    def horizon(self) -> int:
        """T, the number of steps."""
        return self.K.shape[0]

    def cholesky(self) -> np.ndarray:
        """(T, nu, nu) lower Cholesky factors of ``cov``."""
        return np.linalg.cholesky(self.cov)

    def precision(self) -> np.ndarray:
        """(T, nu, nu) the inverses of ``cov``."""
        return np.linalg.inv(self.cov)

    @classmethod
    def constant(cls, u, std, nx: int, T: int) -> "LinearGaussianController":
        """The open-loop controller ``u_t ~ N(u, diag(std)^2)`` at every step.

        :param u: (nu,) the mean control.
        :param std: scalar or (nu,) the exploration standard deviation.
        :param nx: the state dimension (the gains are zero).
        :param T: the number of steps.
        """
        u = np.asarray(u, float)
        nu = u.shape[-1]
        std = np.broadcast_to(np.asarray(std, float), (nu,))
        return cls(np.zeros((T, nu, nx)), np.tile(u, (T, 1)), np.tile(np.diag(std**2), (T, 1, 1)))


def trajectory_distribution(dyn: LinearGaussianDynamics, ctrl: LinearGaussianController):
    """Gaussian marginals of ``z_t = [x_t; u_t]`` under ``ctrl`` and ``dyn``:
    ``μ_{x,t+1} = F_t μ_{z,t} + f_t``, ``Σ_{x,t+1} = F_t Σ_{z,t} F_t' + S_t``.

    :returns: ``mu`` (T+1, nz) and ``sigma`` (T+1, nz, nz); row T holds ``x_T`` (controls zero).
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
        Sx = symmetrized(dyn.F[t] @ sigma[t] @ dyn.F[t].T + dyn.S[t])
    return mu, sigma


def expected_cost(C, c, c0, mu, sigma) -> float:
    """``E[Σ_t l_t(z_t)] = Σ_t l_t(μ_t) + 1/2 tr(C_t Σ_t)`` under Gaussian marginals ``N(μ_t, Σ_t)``.

    :param C: (T+1, nz, nz), ``c`` (T+1, nz), ``c0`` (T+1,): the quadratic cost.
    :param mu: (T+1, nz) and ``sigma`` (T+1, nz, nz): the marginals (:func:`trajectory_distribution`).
    :returns: the expected total cost.
    """
    quad = 0.5 * np.einsum("ti,tij,tj->t", mu, C, mu) + np.einsum("ti,ti->t", c, mu) + c0
    return float(np.sum(quad + 0.5 * np.einsum("tij,tji->t", C, sigma)))


def trajectory_kl(new: LinearGaussianController, old: LinearGaussianController, mu, sigma) -> float:
    """``KL(p_new || p_old)`` of trajectory distributions that share their dynamics:
    ``Σ_t E_{x_t ~ N(μ_t, Σ_t)} KL(p_new(u|x_t) || p_old(u|x_t))``.

    For one step, with ``ΔK = K - K̄``, ``Δk = k - k̄``, ``P̄ = Σ̄^-1``:
    ``1/2 [tr(P̄ Σ) - nu + log|Σ̄| - log|Σ| + (ΔK μ + Δk)' P̄ (ΔK μ + Δk) + tr(ΔK' P̄ ΔK Σ_x)]``.

    :param mu: (T+1, nz) and ``sigma`` (T+1, nz, nz): the new controller's marginals
        (:func:`trajectory_distribution`; rows t < T are used).
    :returns: the KL divergence (nats).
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

    The engine's Riccati recursion (:func:`~ppl_ige.planning.backward.riccati_sweep`, in its
    ``"blocks"`` order of operations, this pass's own before the two were one) in absolute
    coordinates (``z = [x; u]``, dynamics ``x' = F z + f``, the affine term in the augmented
    dynamics): ``Q_zz = C_t/η + M'P̄M + F'V_xx F``, ``q_z = c_t/η - M'P̄k̄ + F'(V_xx f + v_x)``
    with ``M = [-K̄, I]``; the new controller is ``K = -Q_uu^-1 Q_ux``, ``k = -Q_uu^-1 q_u``,
    ``cov = Q_uu^-1`` (Levine & Abbeel 2014, Eq. 2-3).

    :param C: (T+1, nz, nz) and ``c`` (T+1, nz): the cost's quadratic and linear terms.
    :param old: the controller ``p_old`` of the trust region.
    :param eta: the dual variable η > 0.
    :returns: the new :class:`LinearGaussianController`.
    :raises NotPositiveDefinite: if some ``Q_uu`` is not positive definite.
    """
    T, nx, nu = dyn.horizon, dyn.nx, dyn.nu
    Pold = np.linalg.inv(old.cov)
    Czz, cz = np.empty((T, nx + nu, nx + nu)), np.empty((T, nx + nu))  # l_t/η - log p_old(u|x)
    M = np.zeros((nu, nx + nu))
    M[:, nx:] = np.eye(nu)
    for t in range(T):  # 2-D products: the stacked ones give the same numbers 3x slower (T=30, nx=60, nu=24)
        M[:, :nx] = -old.K[t]
        MP = M.T @ Pold[t]
        Czz[t] = C[t] / eta + MP @ M
        cz[t] = c[t] / eta - MP @ old.k[t]
    lH = augmented_costs(Czz[:, :nx, :nx], Czz[:, nx:, :nx], Czz[:, nx:, nx:], cz[:, :nx], cz[:, nx:])
    lH[:, :nx, nx + 1:] = Czz[:, :nx, nx:]  # as computed: "blocks" symmetrizes Q_zz after the sum
    V = augmented_costs(C[T, :nx, :nx] / eta, None, None, c[T, :nx] / eta, None)
    F = augmented_dynamics(dyn.F[:, :, :nx], dyn.F[:, :, nx:], dyn.f)
    Kk, Qu_uu, ok = riccati_sweep(F[None], lH[None], V[None], stop=True, order="blocks")
    if not ok[0]:
        raise NotPositiveDefinite(f"Q_uu not positive definite at eta={eta:.3g}")
    K, k = Kk[0, ..., :nx], Kk[0, ..., nx]
    cov = symmetrized(cholesky_inverse(Qu_uu[0, ..., 1:])[0])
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
    returned.

    :param C: (T+1, nz, nz) and ``c`` (T+1, nz): the cost's quadratic and linear terms.
    :param old: the controller ``p_old``.
    :param epsilon: the KL bound ε > 0 (nats, over the whole trajectory).
    :param eta: the search's starting η (the previous iteration's, a warm start).
    :param eta_min: and ``eta_max``: the range searched.
    :param tol: the relative tolerance on ``|KL - ε|``.
    :param max_iter: backward passes at most.
    :returns: ``(controller, eta, kl)``; the controller always satisfies ``KL <= (1 + tol) ε``
        (the most-improving one found within the bound; ``old`` if none was).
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


def step_multiplier(
    predicted: float, actual: float, multiplier: float, min_mult: float = 0.01, max_mult: float = 10.0
) -> float:
    """The KL step's new multiplier (GPS ``_stepadjust``; Levine & Abbeel 2014, §3.1).

    Modelling the cost along the step as a quadratic fitted to both improvements, its
    minimum lies at ``predicted / (2 (predicted - actual))`` of the step taken; that factor
    (clipped to 0.1..5) scales ``multiplier``.

    :param predicted: the improvement the old model promised.
    :param actual: the improvement the model fitted to the new rollouts measures.
    :param multiplier: the current multiplier.
    :param min_mult: and ``max_mult``: the range the new multiplier is kept in.
    :returns: the new multiplier.
    """
    factor = predicted / (2.0 * max(1e-4, predicted - actual))
    factor = float(np.clip(factor, 0.1, 5.0))
    return float(np.clip(multiplier * factor, min_mult, max_mult))


def adapted_step_multiplier(
    old_dynamics: LinearGaussianDynamics,
    old_controller: LinearGaussianController,
    old_expansion,
    controller: LinearGaussianController,
    dynamics: LinearGaussianDynamics,
    expansion,
    multiplier: float,
) -> float:
    """:func:`step_multiplier` after a step from ``old_controller`` to ``controller``.

    Predicted improvement ``E_old[l | p_old] - E_old[l | p_new]``, actual
    ``E_old[l | p_old] - E_new[l | p_new]``, each expectation under its own model and cost
    expansion (``old_*`` fitted before the step, the others to the new controller's rollouts).

    :param old_expansion: and ``expansion``: ``(C, c, c0)`` of the cost before and after.
    :param multiplier: the current multiplier.
    :returns: the new multiplier.
    """
    prev_cost = expected_cost(*old_expansion, *trajectory_distribution(old_dynamics, old_controller))
    predicted_cost = expected_cost(*old_expansion, *trajectory_distribution(old_dynamics, controller))
    actual_cost = expected_cost(*expansion, *trajectory_distribution(dynamics, controller))
    return step_multiplier(prev_cost - predicted_cost, prev_cost - actual_cost, multiplier)
