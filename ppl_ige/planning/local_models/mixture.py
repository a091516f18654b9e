"""The Gaussian mixture behind the dynamics prior, fitted by EM from a k-means++ start.

Guided policy search (Levine & Abbeel 2014, §3.3; its ``DynamicsPriorGMM``) fits one
full-covariance mixture to all pooled transitions ``z = [x_t; u_t; x_{t+1}]`` of recent
rollouts; :func:`ppl_ige.planning.local_models.fit_dynamics` moment-matches it, under each
step's responsibilities, into a normal-inverse-Wishart prior.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.special import logsumexp

from ._linalg import check_finite, symmetrized

__all__ = ["GaussianMixture", "fit_gaussian_mixture", "kmeans_pp"]


@dataclass
class GaussianMixture:
    """A Gaussian mixture ``p(z) = Σ_k w_k N(z; μ_k, Σ_k)``.

    :param weights: (K,) the mixing weights ``w_k`` (summing to 1).
    :param means: (K, D) the component means ``μ_k``.
    :param covariances: (K, D, D) the component covariances ``Σ_k`` (positive definite).
    """

    weights: np.ndarray
    means: np.ndarray
    covariances: np.ndarray

    def log_responsibilities(self, points) -> np.ndarray:
        """``log p(k | z_i)`` of each component for each point.

        :param points: (n, D) points ``z_i``.
        :returns: (n, K) log responsibilities.
        """
        logp = self.log_joint(np.atleast_2d(points))
        return logp - logsumexp(logp, axis=1, keepdims=True)

    def log_density(self, points) -> np.ndarray:
        """``log p(z_i)`` of each point.

        :param points: (n, D) points.
        :returns: (n,) log densities.
        """
        return logsumexp(self.log_joint(np.atleast_2d(points)), axis=1)

    def log_joint(self, z: np.ndarray) -> np.ndarray:
        """``log w_k + log N(z_i; μ_k, Σ_k)`` by one Cholesky factor per component.

        :param z: (n, D) points.
        :returns: (n, K) the joint log densities of point and component.
        """
        K, D = self.means.shape
        L = np.linalg.cholesky(self.covariances)
        Linv = np.linalg.inv(L)
        W = np.transpose(Linv, (2, 0, 1)).reshape(D, K * D)
        sol = (z @ W).reshape(len(z), K, D) - np.einsum("kij,kj->ki", Linv, self.means)
        maha = np.sum(sol**2, axis=2).T
        logdet = 2 * np.log(np.diagonal(L, axis1=1, axis2=2)).sum(1)
        return (np.log(self.weights)[:, None] - 0.5 * (maha + logdet[:, None] + D * np.log(2 * np.pi))).T

    def moment_match(self, weights) -> tuple[np.ndarray, np.ndarray]:
        """The single Gaussian with the moments of the mixture reweighted by ``weights``:
        ``μ = Σ_k w_k μ_k``, ``Σ = Σ_k w_k (Σ_k + (μ_k - μ)(μ_k - μ)')`` (w normalized).

        :param weights: (K,) nonnegative component weights.
        :returns: the mean (D,) and covariance (D, D).
        """
        w = np.asarray(weights, float) / np.sum(weights)
        mu = w @ self.means
        d = self.means - mu
        sigma = np.einsum("k,kij->ij", w, self.covariances) + np.einsum("k,ki,kj->ij", w, d, d)
        return mu, symmetrized(sigma)


def kmeans_pp(z: np.ndarray, K: int, rng: np.random.Generator) -> np.ndarray:
    """k-means++ seeding (Arthur & Vassilvitskii 2007): the first centre uniformly, each next
    one with probability proportional to its squared distance from the nearest centre so far.

    :param z: (n, D) points.
    :param K: the number of centres (<= n).
    :param rng: the random generator.
    :returns: (K, D) centres, rows of ``z``.
    """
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
    """Fit a full-covariance Gaussian mixture by EM.

    The data are standardized per coordinate first (coordinates of any scale, e.g. joint
    angles and velocities, get comparable weight), each component's covariance is
    regularized by ``min_variance`` (in standardized units) so it stays positive definite
    with fewer points than dimensions, and the result is mapped back to the data's units.

    :param points: (n, D) points, n >= 2.
    :param n_components: K, at most n (more are cut to n).
    :param max_iter: EM iterations at most.
    :param tol: stop when the mean log-likelihood rises by less than this.
    :param min_variance: added to every component's covariance diagonal (standardized units).
    :param rng: seed or generator of the k-means++ initialization.
    :param init: a previous fit with K components (a warm start), else k-means++ centres.
    :returns: the fitted :class:`GaussianMixture`.
    """
    z = check_finite("fit_gaussian_mixture points", points)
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
        gmm = GaussianMixture(np.asarray(init.weights, float), means, symmetrized(covs))
        resp = np.exp(gmm.log_responsibilities(zs))
    else:
        centres = kmeans_pp(zs, K, rng)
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
        gmm = GaussianMixture(weights, means, symmetrized(covs))
        logp = gmm.log_joint(zs)
        ll = logsumexp(logp, axis=1)
        resp = np.exp(logp - ll[:, None])
        total = ll.mean()
        if total - prev < tol:
            break
        prev = total
    return GaussianMixture(gmm.weights, gmm.means * scale + centre, gmm.covariances * np.outer(scale, scale))
