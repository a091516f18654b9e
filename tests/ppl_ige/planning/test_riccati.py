"""The one Riccati backward pass against a brute-force solution: the whole finite-horizon problem
as one quadratic program in the stacked controls, solved by one linear solve; its two orders of
operations against each other and the "blocks" order against the learned local models' old pass."""

import numpy as np
import pytest

from ppl_ige.linalg import symmetrized
from ppl_ige.planning.backward import augmented_costs, augmented_dynamics, cholesky_inverse, riccati_sweep
from ppl_ige.planning.local_models import LinearGaussianController, lqg_backward
from tests.ppl_ige.planning.test_local_models import random_linear_system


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


def _lqg_pass_as_written_before_one_pass(dyn, C, c, old, eta):
    """The learned local models' own LQG pass before issue 29 made the two passes one (the reference
    of the "blocks" order: same operations, same operands' layout)."""
    T, nx, nu = dyn.horizon, dyn.nx, dyn.nu
    Pold = np.linalg.inv(old.cov)
    K, k, cov = np.empty((T, nu, nx)), np.empty((T, nu)), np.empty((T, nu, nu))
    Vxx, vx = C[T, :nx, :nx] / eta, c[T, :nx] / eta
    M = np.zeros((nu, nx + nu))
    M[:, nx:] = np.eye(nu)
    for t in range(T - 1, -1, -1):
        M[:, :nx] = -old.K[t]
        MP = M.T @ Pold[t]
        Ft = dyn.F[t]
        FV = Ft.T @ Vxx
        Qzz = symmetrized(C[t] / eta + MP @ M + FV @ Ft)
        qz = c[t] / eta - MP @ old.k[t] + FV @ dyn.f[t] + Ft.T @ vx
        Quu, Qux, qu = Qzz[nx:, nx:], Qzz[nx:, :nx], qz[nx:]
        Linv = np.linalg.solve(np.linalg.cholesky(Quu), np.eye(nu))
        Quu_inv = Linv.T @ Linv
        K[t], k[t], cov[t] = -Quu_inv @ Qux, -Quu_inv @ qu, symmetrized(Quu_inv)
        Vxx = symmetrized(Qzz[:nx, :nx] + Qux.T @ K[t])
        vx = qz[:nx] + Qux.T @ k[t]
    return K, k, cov


@pytest.mark.parametrize("T, nx, nu", [(5, 3, 2), (30, 12, 5), (12, 40, 24)])
@pytest.mark.parametrize("eta", [1e-4, 1.0, 1e3])
def test_the_blocks_order_is_the_learned_local_models_old_pass_bit_for_bit(T, nx, nu, eta):
    """The learner amplifies round-off (4e-16 in one pass moved the ADROIT benchmark's costs by 0.5),
    so lqg_backward through riccati_sweep(order="blocks") must give the old pass's numbers exactly."""
    rng = np.random.default_rng(nx)
    dyn = random_linear_system(T=T, nx=nx, nu=nu, seed=nx)
    nz = nx + nu
    G = rng.standard_normal((T + 1, nz, nz))
    C, c = G @ G.swapaxes(-1, -2) / nz + 0.1 * np.eye(nz), rng.standard_normal((T + 1, nz))
    Gc = rng.standard_normal((T, nu, nu))
    old = LinearGaussianController(0.1 * rng.standard_normal((T, nu, nx)), rng.standard_normal((T, nu)),
                                   Gc @ Gc.swapaxes(-1, -2) / nu + 0.5 * np.eye(nu))
    new = lqg_backward(dyn, C, c, old, eta)
    K, k, cov = _lqg_pass_as_written_before_one_pass(dyn, C, c, old, eta)
    assert np.array_equal(new.K, K) and np.array_equal(new.k, k) and np.array_equal(new.cov, cov)


def test_the_two_orders_agree_to_round_off():
    rng = np.random.default_rng(5)
    A, B, f, C, c = _problem(rng, T=8, nx=4, nu=3)
    T, nx, nu = B.shape
    F = augmented_dynamics(A, B, f)[None].repeat(2, 0)
    lH = augmented_costs(C[:T, :nx, :nx], C[:T, nx:, :nx], C[:T, nx:, nx:], c[:T, :nx], c[:T, nx:])
    V = augmented_costs(C[T, :nx, :nx], None, None, c[T, :nx], None)
    lH, V = lH[None].repeat(2, 0), V[None].repeat(2, 0)
    joint, blocks = riccati_sweep(F, lH, V), riccati_sweep(F, lH, V, order="blocks")
    for a, b in zip(joint[:2], blocks[:2]):
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-13)
    assert joint[2].all() and blocks[2].all()
    with pytest.raises(ValueError, match="order"):
        riccati_sweep(F, lH, V, order="fast")
    with pytest.raises(ValueError, match="blocks"):
        riccati_sweep(F, lH, V, reg_uu=np.ones((2, T, nu, nu)), order="blocks")


def test_the_blocks_order_flags_and_stops_where_q_uu_has_no_cholesky_factor():
    rng = np.random.default_rng(1)
    A, B, f, C, c = _problem(rng)
    T, nx, nu = B.shape
    bad_C = C.copy()
    bad_C[:, nx:, nx:] = -10 * np.eye(nu)
    F = augmented_dynamics(A, B, f)
    lH = [
        augmented_costs(D[:T, :nx, :nx], D[:T, nx:, :nx], D[:T, nx:, nx:], c[:T, :nx], c[:T, nx:])
        for D in (bad_C, C)
    ]
    V = augmented_costs(C[T, :nx, :nx], None, None, c[T, :nx], None)
    _, _, ok = riccati_sweep(np.stack([F, F]), np.stack(lH), np.stack([V, V]), order="blocks")
    assert ok.tolist() == [False, True]
    Kk, _, ok = riccati_sweep(F[None], lH[0][None], V[None], stop=True, order="blocks")
    assert not ok[0]


def test_cholesky_inverse_is_the_inverse_and_names_the_matrices_without_a_factor():
    rng = np.random.default_rng(4)
    G = rng.standard_normal((3, 5, 5))
    Q = G @ G.swapaxes(-1, -2) + 0.1 * np.eye(5)
    Q[1] = -Q[1]
    inv, bad = cholesky_inverse(Q)
    assert bad.tolist() == [False, True, False]
    np.testing.assert_allclose(inv[[0, 2]] @ Q[[0, 2]], np.eye(5)[None].repeat(2, 0), atol=1e-10)
    assert np.array_equal(inv[1], np.eye(5))
