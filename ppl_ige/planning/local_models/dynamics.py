"""Time-varying linear-Gaussian dynamics fitted to rollouts under a mixture prior.

At every step t, ``x_{t+1} ~ N(F_t [x_t; u_t] + f_t, S_t)`` by regression on the step's N
samples, with a normal-inverse-Wishart prior taken from a Gaussian mixture over all pooled
transitions (Levine & Abbeel 2014, §3.3, as in Kumar, Todorov & Levine 2016): the prior
carries the fit when N is far below the dimension of ``[x_t; u_t; x_{t+1}]``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._linalg import check_finite, symmetrized
from .mixture import GaussianMixture

__all__ = ["LinearGaussianDynamics", "niw_posterior", "fit_dynamics"]


@dataclass
class LinearGaussianDynamics:
    """``x_{t+1} ~ N(F_t [x_t; u_t] + f_t, S_t)`` for t < T, and ``x_0 ~ N(x0_mean, x0_cov)``.

    :param F: (T, nx, nx + nu) the step matrices ``F_t = [A_t, B_t]``.
    :param f: (T, nx) the offsets.
    :param S: (T, nx, nx) the noise covariances.
    :param x0_mean: (nx,) the start state's mean.
    :param x0_cov: (nx, nx) the start state's covariance.
    """

    F: np.ndarray
    f: np.ndarray
    S: np.ndarray
    x0_mean: np.ndarray
    x0_cov: np.ndarray

    @property
    def nx(self) -> int:
        """The state dimension."""
        return self.F.shape[1]

    @property
    def nu(self) -> int:
        """The control dimension."""
        return self.F.shape[2] - self.F.shape[1]

    @property
    def horizon(self) -> int:
        """T, the number of steps."""
        return self.F.shape[0]


def niw_posterior(points, prior_mean, prior_cov, strength: float = 1.0):
    """The Gaussian fitted to ``points`` under a normal-inverse-Wishart prior centred on
    ``prior_mean, prior_cov``.

    With ``m = n0 = strength`` pseudo-observations and ``Φ = strength * prior_cov`` (GPS's
    ``DynamicsPriorGMM`` with ``strength`` 1), the sample mean ``x̄`` and scatter ``N S``:
    ``μ = (N x̄ + m μ0) / (N + m)``,
    ``Σ = (N S + Φ + N m / (N + m) (x̄ - μ0)(x̄ - μ0)') / (N + n0)``.
    ``Σ`` is positive definite whenever ``prior_cov`` is, whatever N (even N = 1).

    :param points: (N, D) samples.
    :param prior_mean: (D,) ``μ0``.
    :param prior_cov: (D, D) the prior's covariance.
    :param strength: the prior's weight in pseudo-observations.
    :returns: the posterior mean (D,) and covariance (D, D).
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
    return mu, symmetrized(sigma)


def fit_dynamics(
    states,
    controls,
    prior: GaussianMixture | None = None,
    strength: float = 1.0,
    regularization: float = 1e-8,
    x0_regularization: float = 1e-8,
) -> LinearGaussianDynamics:
    """Per-step linear-Gaussian dynamics from N rollouts.

    At each t the joint Gaussian of ``z = [x_t, u_t, x_{t+1}]`` is the normal-inverse-Wishart
    posterior (:func:`niw_posterior`) whose prior is the mixture ``prior`` moment-matched
    under the mean responsibilities of the step's N points (Levine & Abbeel 2014, §3.3;
    without a prior, the plain sample moments). Conditioning gives
    ``F = Σ_yz Σ_zz^-1``, ``f = μ_y - F μ_z``, ``S = Σ_yy - F Σ_zy`` (a Schur complement,
    positive definite with the prior's help).

    :param states: (N, T+1, nx) rollout states.
    :param controls: (N, T, nu) the controls applied.
    :param prior: the mixture over pooled ``[x_t, u_t, x_{t+1}]``; required when N = 1.
    :param strength: the prior's pseudo-observations (:func:`niw_posterior`).
    :param regularization: added to the ``[x, u]`` block's diagonal.
    :param x0_regularization: added to the start state's covariance diagonal.
    :returns: the fitted :class:`LinearGaussianDynamics` (T steps).
    """
    X = check_finite("fit_dynamics states", states)
    U = check_finite("fit_dynamics controls", controls)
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
    points = np.concatenate([X[:, :-1], U, X[:, 1:]], axis=2)  # (N, T, nx + nu + nx)
    if prior is not None:
        # every step's responsibilities in one pass: one Cholesky factor per component, not T
        step_weights = np.exp(prior.log_responsibilities(points.reshape(N * T, -1))).reshape(N, T, -1).mean(0)
    for t in range(T):
        pts = points[:, t]
        if prior is None:
            mu = pts.mean(0)
            d = pts - mu
            sigma = d.T @ d / N
        else:
            mu0, sigma0 = prior.moment_match(step_weights[t])
            mu, sigma = niw_posterior(pts, mu0, sigma0, strength)
        sigma[:nz, :nz] += regularization * np.eye(nz)
        Szz, Szy, Syy = sigma[:nz, :nz], sigma[:nz, nz:], sigma[nz:, nz:]
        Ft = np.linalg.solve(Szz, Szy).T
        F[t] = Ft
        f[t] = mu[nz:] - Ft @ mu[:nz]
        S[t] = symmetrized(Syy - Ft @ Szy)
    x0 = X[:, 0]
    x0_cov = np.cov(x0.T, bias=True).reshape(nx, nx) if N > 1 else np.zeros((nx, nx))
    return LinearGaussianDynamics(F, f, S, x0.mean(0), symmetrized(x0_cov) + x0_regularization * np.eye(nx))
