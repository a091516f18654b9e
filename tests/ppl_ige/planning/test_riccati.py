"""The one Riccati backward pass against a brute-force solution: the whole finite-horizon problem
as one quadratic program in the stacked controls, solved by one linear solve."""

import numpy as np
import pytest

from ppl_ige.linalg import symmetrized
from ppl_ige.planning.backward import augmented_costs, augmented_dynamics, riccati_sweep


def _problem(rng, T=6, nx=3, nu=2):
    A = np.eye(nx) + 0.2 * rng.standard_normal((T, nx, nx))
    B = rng.standard_normal((T, nx, nu))
    f = 0.3 * rng.standard_normal((T, nx))
    G = rng.standard_normal((T + 1, nx + nu, nx + nu))
    C = symmetrized(G @ G.swapaxes(-1, -2)) + np.eye(nx + nu)
    c = rng.standard_normal((T + 1, nx + nu))
    return A, B, f, C, c


def _brute_force_controls(A, B, f, C, c, x0):
    """Minimise Σ_t z_t'C_t z_t / 2 + c_t'z_t (z = [x; u], the last stage x only) over the stacked
    controls: x_t is affine in them, so the cost is one quadratic and its minimiser one solve."""
    T, nx, nu = B.shape
    n = T * nu
    # x_t = a_t + E_t u  (E_t: (nx, n))
    a, E = [x0], [np.zeros((nx, n))]
    for t in range(T):
        Et = A[t] @ E[t]
        Et[:, t * nu:(t + 1) * nu] += B[t]
        a.append(A[t] @ a[t] + f[t])
        E.append(Et)
    Hq, g = np.zeros((n, n)), np.zeros(n)
    for t in range(T + 1):
        Z = np.zeros((nx + nu, n))
        Z[:nx] = E[t]
        if t < T:
            Z[nx:, t * nu:(t + 1) * nu] = np.eye(nu)
        Ct = C[t] if t < T else np.pad(C[t][:nx, :nx], ((0, nu), (0, nu)))
        ct = c[t] if t < T else np.concatenate([c[t][:nx], np.zeros(nu)])
        z0 = np.concatenate([a[t], np.zeros(nu)])
        Hq += Z.T @ Ct @ Z
        g += Z.T @ (Ct @ z0 + ct)
    return np.linalg.solve(Hq, -g).reshape(T, nu)


def test_riccati_sweep_gives_the_optimal_controls_of_the_whole_problem():
    rng = np.random.default_rng(0)
    A, B, f, C, c = _problem(rng)
    T, nx, nu = B.shape
    x0 = rng.standard_normal(nx)
    F = augmented_dynamics(A, B, f)
    lH = augmented_costs(C[:T, :nx, :nx], C[:T, nx:, :nx], C[:T, nx:, nx:], c[:T, :nx], c[:T, nx:])
    V = augmented_costs(C[T, :nx, :nx], None, None, c[T, :nx], None)
    Kk, _, ok = riccati_sweep(F[None], lH[None], V[None])
    assert ok.all()
    x, u = x0, []
    for t in range(T):
        u.append(Kk[0, t, :, :nx] @ x + Kk[0, t, :, nx])
        x = A[t] @ x + B[t] @ u[-1] + f[t]
    np.testing.assert_allclose(np.array(u), _brute_force_controls(A, B, f, C, c, x0), atol=1e-9)


def test_riccati_sweep_flags_a_problem_that_is_not_convex_and_can_stop_there():
    rng = np.random.default_rng(1)
    A, B, f, C, c = _problem(rng)
    T, nx, nu = B.shape
    C[:, nx:, nx:] = -10 * np.eye(nu)
    F = augmented_dynamics(A, B, f)
    lH = augmented_costs(C[:T, :nx, :nx], C[:T, nx:, :nx], C[:T, nx:, nx:], c[:T, :nx], c[:T, nx:])
    V = augmented_costs(C[T, :nx, :nx], None, None, c[T, :nx], None)
    eye = lambda n: np.eye(n)[None].repeat(T, 0)
    good = augmented_costs(eye(nx), np.zeros((T, nu, nx)), eye(nu), np.zeros((T, nx)), np.zeros((T, nu)))
    _, _, ok = riccati_sweep(np.stack([F, F]), np.stack([lH, good]), np.stack([V, V]))
    assert ok.tolist() == [False, True]
    _, _, ok = riccati_sweep(F[None], lH[None], V[None], stop=True)
    assert not ok[0]


@pytest.mark.parametrize("shape", [(3, 3), (2, 4, 4)])
def test_augmented_costs_is_the_quadratic_it_names(shape):
    rng = np.random.default_rng(2)
    nx, nu = shape[-1], 2
    b = shape[:-2]
    G = rng.standard_normal((*b, nx + nu, nx + nu))
    Czz = symmetrized(G @ G.swapaxes(-1, -2))
    cz = rng.standard_normal((*b, nx + nu))
    x, u = slice(None, nx), slice(nx, None)
    H = augmented_costs(Czz[..., x, x], Czz[..., u, x], Czz[..., u, u], cz[..., x], cz[..., u])
    z = rng.standard_normal((*b, nx + nu))
    za = np.concatenate([z[..., :nx], np.ones((*b, 1)), z[..., nx:]], -1)
    quad = 0.5 * np.einsum("...i,...ij,...j->...", za, H, za)
    np.testing.assert_allclose(quad, 0.5 * np.einsum("...i,...ij,...j->...", z, Czz, z) + (cz * z).sum(-1))
