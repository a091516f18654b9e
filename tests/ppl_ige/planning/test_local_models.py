"""Learned local models (ppl_ige.planning.local_models), checked against closed forms and brute force."""

import numpy as np
import pytest
from scipy.stats import multivariate_normal

import ppl_ige as ige
from ppl_ige.planning.local_models import (
    LearnedLocalModels,
    LinearGaussianController,
    LinearGaussianDynamics,
    expected_cost,
    fit_dynamics,
    fit_gaussian_mixture,
    kl_constrained_update,
    lqg_backward,
    niw_posterior,
    step_multiplier,
    trajectory_distribution,
    trajectory_kl,
)
from ppl_ige.planning.plan import Plan
from ppl_ige.planning.plans import StackedPlan, stack_plans


def random_linear_system(nx=4, nu=2, T=8, seed=0, noise=0.01):
    rng = np.random.default_rng(seed)
    A = np.eye(nx) + 0.1 * rng.standard_normal((nx, nx))
    B = 0.3 * rng.standard_normal((nx, nu))
    c = 0.05 * rng.standard_normal(nx)
    F = np.tile(np.concatenate([A, B], 1), (T, 1, 1))
    f = np.tile(c, (T, 1))
    S = np.tile(noise**2 * np.eye(nx), (T, 1, 1))
    return LinearGaussianDynamics(F, f, S, rng.standard_normal(nx) * 0.1, 1e-4 * np.eye(nx))


def quadratic_cost(nx, nu, T, seed=1):
    """l_t = 1/2 |x - g|^2 + 0.05/2 |u|^2, final 5/2 |x - g|^2, as (C, c, c0)."""
    g = np.random.default_rng(seed).standard_normal(nx)
    nz = nx + nu
    W = np.diag(np.r_[np.ones(nx), 0.05 * np.ones(nu)])
    C = np.tile(W, (T + 1, 1, 1))
    C[T] = 0
    C[T, :nx, :nx] = 5 * np.eye(nx)
    c = np.zeros((T + 1, nz))
    c[:, :nx] = -np.diagonal(C[:, :nx, :nx], axis1=1, axis2=2) * g
    c0 = 0.5 * np.einsum("ti,ti->t", np.diagonal(C[:, :nx, :nx], axis1=1, axis2=2), np.tile(g**2, (T + 1, 1)))
    return C, c, c0


def sample_system(dyn, ctrl, n, rng):
    T, nx, nu = dyn.horizon, dyn.nx, dyn.nu
    X = np.empty((n, T + 1, nx))
    U = np.empty((n, T, nu))
    X[:, 0] = rng.multivariate_normal(dyn.x0_mean, dyn.x0_cov, n)
    for t in range(T):
        U[:, t] = X[:, t] @ ctrl.K[t].T + ctrl.k[t] + rng.multivariate_normal(np.zeros(nu), ctrl.cov[t], n)
        Z = np.concatenate([X[:, t], U[:, t]], 1)
        X[:, t + 1] = Z @ dyn.F[t].T + dyn.f[t] + rng.multivariate_normal(np.zeros(nx), dyn.S[t], n)
    return X, U


def test_gaussian_mixture_recovers_separated_clusters_and_its_density_is_exact():
    rng = np.random.default_rng(0)
    centres = np.array([[0.0, 0.0, 0.0], [6.0, 0.0, 1.0], [0.0, 7.0, -2.0]])
    z = np.concatenate([c + 0.5 * rng.standard_normal((300, 3)) for c in centres])
    g = fit_gaussian_mixture(z, 3, rng=1)
    found = g.means[np.argsort(g.means[:, 0] + 10 * g.means[:, 1])]
    want = centres[np.argsort(centres[:, 0] + 10 * centres[:, 1])]
    assert np.allclose(found, want, atol=0.15)
    assert np.allclose(g.weights, 1 / 3, atol=0.02)
    ref = np.log(
        sum(w * multivariate_normal(m, c).pdf(z[:7]) for w, m, c in zip(g.weights, g.means, g.covariances))
    )
    assert np.allclose(g.log_density(z[:7]), ref)


def test_dynamics_fit_recovers_a_known_linear_system():
    true = random_linear_system(T=3, noise=0.02)
    rng = np.random.default_rng(2)
    ctrl = LinearGaussianController.constant(np.zeros(true.nu), 1.0, true.nx, true.horizon)
    true.x0_cov = np.eye(true.nx)
    X, U = sample_system(true, ctrl, 400, rng)
    pts = np.concatenate([X[:, :-1], U, X[:, 1:]], 2).reshape(-1, 2 * true.nx + true.nu)
    prior = fit_gaussian_mixture(pts, 2, rng=0)
    for fit in (fit_dynamics(X, U), fit_dynamics(X, U, prior=prior)):
        assert np.allclose(fit.F, true.F, atol=0.02)
        assert np.allclose(fit.f, true.f, atol=0.01)
        assert np.allclose(fit.S, true.S, rtol=0.25, atol=8e-5)  # sampling error ~ 0.0004 / sqrt(400)


def test_niw_posterior_interpolates_between_data_and_prior():
    rng = np.random.default_rng(3)
    pts = rng.standard_normal((50, 3)) + 2.0
    mu0, S0 = np.zeros(3), 4.0 * np.eye(3)
    mu, S = niw_posterior(pts, mu0, S0, strength=1e-9)
    assert np.allclose(mu, pts.mean(0)) and np.allclose(S, np.cov(pts.T, bias=True))
    mu, S = niw_posterior(pts, mu0, S0, strength=1e9)
    assert np.allclose(mu, mu0, atol=1e-6) and np.allclose(S, S0, atol=1e-5)
    mu, S = niw_posterior(pts[:1], mu0, S0, strength=1.0)
    assert np.all(np.linalg.eigvalsh(S) > 0)


@pytest.mark.parametrize("n", [1, 2, 3])
def test_few_noisy_samples_keep_covariances_positive_definite_with_the_prior(n):
    true = random_linear_system(nx=6, nu=3, T=5, noise=0.05, seed=4)
    rng = np.random.default_rng(5)
    ctrl = LinearGaussianController.constant(np.zeros(3), 0.5, 6, 5)
    pool_X, pool_U = sample_system(true, ctrl, 20, rng)
    pts = np.concatenate([pool_X[:, :-1], pool_U, pool_X[:, 1:]], 2).reshape(-1, 15)
    prior = fit_gaussian_mixture(pts, 5, rng=0)
    X, U = sample_system(true, ctrl, n, rng)
    X = X + 0.05 * rng.standard_normal(X.shape)
    fit = fit_dynamics(X, U, prior=prior)
    assert np.all(np.linalg.eigvalsh(fit.S) > 1e-6)
    mu, sigma = trajectory_distribution(fit, ctrl)
    assert np.all(np.linalg.eigvalsh(sigma[:, :6, :6]) > 0)
    if n >= 2:
        bare = fit_dynamics(X, U)
        assert np.min(np.linalg.eigvalsh(bare.S)) < 1e-6


def test_trajectory_kl_matches_monte_carlo():
    dyn = random_linear_system(T=5)
    rng = np.random.default_rng(6)
    T, nx, nu = dyn.horizon, dyn.nx, dyn.nu
    old = LinearGaussianController(
        0.1 * rng.standard_normal((T, nu, nx)),
        rng.standard_normal((T, nu)),
        np.tile(np.diag([0.3, 0.5]), (T, 1, 1)),
    )
    new = LinearGaussianController(
        old.K + 0.2 * rng.standard_normal(old.K.shape),
        old.k + 0.3,
        np.tile(np.array([[0.2, 0.05], [0.05, 0.4]]), (T, 1, 1)),
    )
    mu, sigma = trajectory_distribution(dyn, new)
    X, U = sample_system(dyn, new, 40000, rng)
    mc = 0.0
    for t in range(T):
        m_new = X[:, t] @ new.K[t].T + new.k[t]
        m_old = X[:, t] @ old.K[t].T + old.k[t]
        d_new, d_old = U[:, t] - m_new, U[:, t] - m_old
        lp_new = (
            -0.5 * np.einsum("ni,ij,nj->n", d_new, np.linalg.inv(new.cov[t]), d_new)
            - 0.5 * np.linalg.slogdet(new.cov[t])[1]
        )
        lp_old = (
            -0.5 * np.einsum("ni,ij,nj->n", d_old, np.linalg.inv(old.cov[t]), d_old)
            - 0.5 * np.linalg.slogdet(old.cov[t])[1]
        )
        mc += np.mean(lp_new - lp_old)
    assert trajectory_kl(new, old, mu, sigma) == pytest.approx(mc, rel=0.03)
    assert trajectory_kl(old, old, *trajectory_distribution(dyn, old)) == pytest.approx(0.0, abs=1e-9)


def test_lqg_at_small_eta_is_the_brute_force_optimum():
    """As eta -> 0 the mean controls minimise the expected cost; for a deterministic linear
    system from a known start that is a least-squares problem over the stacked controls."""
    dyn = random_linear_system(T=6, noise=1e-6)
    dyn.x0_cov = 1e-12 * np.eye(dyn.nx)
    T, nx, nu = dyn.horizon, dyn.nx, dyn.nu
    C, c, c0 = quadratic_cost(nx, nu, T)
    old = LinearGaussianController.constant(np.zeros(nu), 1.0, nx, T)
    new = lqg_backward(dyn, C, c, old, eta=1e-9)
    mu, _ = trajectory_distribution(dyn, new)
    A, B = dyn.F[0, :, :nx], dyn.F[0, :, nx:]

    def total(Uflat):
        U = Uflat.reshape(T, nu)
        x, J = dyn.x0_mean, 0.0
        for t in range(T):
            z = np.r_[x, U[t]]
            J += 0.5 * z @ C[t] @ z + c[t] @ z + c0[t]
            x = A @ x + B @ U[t] + dyn.f[0]
        return J + 0.5 * x[:nx] @ C[T, :nx, :nx] @ x + c[T, :nx] @ x + c0[T]

    # the cost is quadratic in U: recover its Hessian and gradient at 0 by finite differences
    n = T * nu
    e = np.eye(n)
    g = np.array([(total(e[i]) - total(-e[i])) / 2 for i in range(n)])
    H = np.array(
        [
            [(total(e[i] + e[j]) - total(e[i]) - total(e[j]) + total(0 * e[0])) for j in range(n)]
            for i in range(n)
        ]
    )
    best = np.linalg.solve(H, -g)
    assert np.allclose(mu[:T, nx:].ravel(), best, atol=1e-5)
    assert total(mu[:T, nx:].ravel()) == pytest.approx(total(best), rel=1e-8)


@pytest.mark.parametrize("epsilon", [0.3, 3.0, 30.0])
def test_kl_bounded_step_respects_its_bound_and_improves(epsilon):
    dyn = random_linear_system(T=10)
    T, nx, nu = dyn.horizon, dyn.nx, dyn.nu
    C, c, c0 = quadratic_cost(nx, nu, T)
    old = LinearGaussianController.constant(np.zeros(nu), 0.5, nx, T)
    new, eta, kl = kl_constrained_update(dyn, C, c, old, epsilon)
    mu, sigma = trajectory_distribution(dyn, new)
    assert trajectory_kl(new, old, mu, sigma) == pytest.approx(kl)
    assert 0.9 * epsilon <= kl <= 1.1 * epsilon
    before = expected_cost(C, c, c0, *trajectory_distribution(dyn, old))
    assert expected_cost(C, c, c0, mu, sigma) < before
    # a larger trust region never does worse
    wider, _, _ = kl_constrained_update(dyn, C, c, old, 2 * epsilon)
    assert expected_cost(C, c, c0, *trajectory_distribution(dyn, wider)) <= expected_cost(C, c, c0, mu, sigma)


def test_kl_step_raises_eta_where_quu_is_not_positive_definite():
    dyn = random_linear_system(T=4)
    T, nx, nu = dyn.horizon, dyn.nx, dyn.nu
    C, c, c0 = quadratic_cost(nx, nu, T)
    C[:T, nx:, nx:] = -0.5 * np.eye(nu)  # concave in u: small eta makes Q_uu indefinite
    old = LinearGaussianController.constant(np.zeros(nu), 0.3, nx, T)
    new, eta, kl = kl_constrained_update(dyn, C, c, old, 1.0, eta=1e-6)
    assert np.all(np.linalg.eigvalsh(new.cov) > 0)
    assert kl <= 1.1


def test_step_multiplier_follows_predicted_against_actual_improvement():
    assert step_multiplier(1.0, 1.0, 1.0) == 5.0  # as good as predicted: widen (clipped factor 5)
    assert step_multiplier(1.0, 0.0, 1.0) == pytest.approx(0.5)  # no gain: the quadratic's minimum is halfway
    assert step_multiplier(1.0, -10.0, 1.0) == pytest.approx(0.1)  # got worse: shrink hard
    assert step_multiplier(1.0, -10.0, 0.05) == 0.01  # kept within 0.01..10
    assert step_multiplier(1.0, 1.0, 8.0) == 10.0


class LinearBody:
    """A body known only through step(): x' = A x + B u (a double integrator pair)."""

    def __init__(self):
        dt = 0.1
        self.A = np.array([[1, dt, 0, 0], [0, 1, 0, 0], [0, 0, 1, dt], [0, 0, 0, 1.0]])
        self.B = np.array([[0, 0], [dt, 0], [0, 0], [0, dt]])
        self.nx, self.nu = 4, 2
        self.start = np.zeros(4)
        self.u_rest = np.zeros(2)

    def step(self, x, u):
        return self.A @ x + self.B @ u

    def cache_key(self):
        return "LinearBody"


class ReachOrigin:
    name = "reach"

    def __init__(self, T=20):
        self.horizon = T
        self.C, self.c, self.c0 = quadratic_cost(4, 2, T, seed=7)

    def expansion(self):
        return self.C, self.c, self.c0

    def total_cost(self, X, U):
        Z = np.concatenate([X[..., :-1, :], U], -1)
        run = 0.5 * np.einsum("...ti,tij,...tj->...", Z, self.C[:-1], Z) + np.einsum(
            "...ti,ti->...", Z, self.c[:-1]
        )
        xT = X[..., -1, :]
        fin = 0.5 * np.einsum("...i,ij,...j->...", xT, self.C[-1, :4, :4], xT) + xT @ self.c[-1, :4]
        return run + fin + self.c0.sum()

    def cache_key(self):
        return ("ReachOrigin", self.horizon)


def test_learning_lowers_the_task_cost_behind_the_plan_primitive():
    body, task = LinearBody(), ReachOrigin()
    planner = LearnedLocalModels(iterations=4, samples=3, init_std=0.5, seed=0)
    with ige.handlers.cache() as cache:
        plan = ige.plan(body, task, planner=planner)
        again = ige.plan(body, task, planner=planner)
    assert again is plan and cache.hits == 1
    assert len(plan.costs) == 5 and len(plan.history) == 5
    assert plan.costs[-1] < 0.5 * plan.costs[0]
    assert plan.states.shape == (21, 4) and plan.gains.shape == (20, 2, 4)
    assert plan.A.shape == (20, 4, 4) and plan.B.shape == (20, 4, 2)
    # with 3 rollouts per step in 6 dimensions the prior shapes F; the fit still predicts the data
    Z = np.concatenate([plan.sample_states[:, :-1], plan.sample_controls], -1)
    predicted = np.einsum("tij,ntj->nti", np.concatenate([plan.A, plan.B], -1), Z) + plan.dynamics.f
    spread = np.std(plan.sample_states[:, 1:] - plan.sample_states[:, :-1])
    assert np.sqrt(np.mean((predicted - plan.sample_states[:, 1:]) ** 2)) < 0.2 * spread
    assert LearnedLocalModels(seed=1).cache_key() != planner.cache_key()


class ReachOriginProtocol:
    """The same cost as ReachOrigin, offered through the iLQG task protocol only."""

    batch_shape = ()

    def __init__(self, T=20):
        self.exact = ReachOrigin(T)

    def cost(self, body, X, U, idx):
        return self.exact.total_cost(X, U)

    def derivatives(self, body, X, U, idx):
        C, c = self.exact.C, self.exact.c
        Z = np.concatenate([X[:, :-1], U], -1)
        gz = np.einsum("tij,ntj->nti", C[:-1], Z) + c[:-1]
        lxT = X[:, -1] @ C[-1, :4, :4] + c[-1, :4]
        lx = np.concatenate([gz[..., :4], lxT[:, None]], 1)
        N = len(X)
        lxx = np.broadcast_to(C[:, :4, :4], (N, *C[:, :4, :4].shape))
        return (
            lx,
            gz[..., 4:],
            lxx,
            np.broadcast_to(C[:-1, 4:, 4:], (N, 20, 2, 2)),
            np.broadcast_to(C[:-1, 4:, :4], (N, 20, 2, 4)),
        )


def test_an_ilqg_protocol_task_learns_exactly_like_its_quadratic_expansion():
    body = LinearBody()
    body.horizon = 20
    planner = LearnedLocalModels(iterations=3, samples=3, init_std=0.5, seed=2)
    a = planner(body, ReachOrigin())
    b = planner(body, ReachOriginProtocol())
    assert np.allclose(a.costs, b.costs, rtol=1e-6)
    assert np.allclose(a.controls, b.controls, atol=1e-6)


def test_bad_input_is_rejected_with_clear_messages():
    X, U = np.zeros((3, 5, 2)), np.zeros((3, 4, 1))
    with pytest.raises(ValueError, match="expected states"):
        fit_dynamics(X, U[:, :3])
    with pytest.raises(ValueError, match="NaN"):
        fit_dynamics(X * np.nan, U)
    with pytest.raises(ValueError, match="needs a prior"):
        fit_dynamics(X[:1], U[:1])
    with pytest.raises(ValueError, match="n_components"):
        fit_gaussian_mixture(np.zeros((10, 2)), 0)
    with pytest.raises(ValueError, match="points"):
        fit_gaussian_mixture(np.zeros(10), 2)
    dyn = random_linear_system(T=3)
    C, c, _ = quadratic_cost(4, 2, 3)
    with pytest.raises(ValueError, match="epsilon"):
        kl_constrained_update(dyn, C, c, LinearGaussianController.constant(np.zeros(2), 1.0, 4, 3), 0.0)
    with pytest.raises(ValueError, match="iterations"):
        LearnedLocalModels(iterations=-1)
    with pytest.raises(ValueError, match="samples"):
        LearnedLocalModels(samples=0)
    with pytest.raises(ValueError, match="init_std"):
        LearnedLocalModels(init_std=-1.0)
    with pytest.raises(ValueError, match="start"):
        LearnedLocalModels(iterations=1)(LinearBody(), ReachOrigin(), start=np.zeros(3))


def test_stacked_plans_index_their_goal_axis_like_a_batched_plan():
    """Learned skills of K goals, stacked, are indexed by goal as an iLQG plan batched over
    goals is: an int gives one goal's arrays, a slice or an enumerated goal tensor a sub-batch."""
    import torch

    body = LinearBody()
    tasks = [ReachOrigin(T=6), ReachOrigin(T=6), ReachOrigin(T=6)]
    for i, task in enumerate(tasks):
        task.c = task.c + 0.1 * i
    plans = [LearnedLocalModels(iterations=1, samples=3, seed=0)(body, task) for task in tasks]
    stacked = stack_plans(plans)
    assert stacked.batch_shape == (3,) and stacked.horizon == 6
    fields = ("states", "controls", "gains", "A", "B")
    one = stacked[1]
    assert isinstance(one, StackedPlan) and one.batch_shape == ()
    for k in fields:
        assert np.array_equal(getattr(one, k), getattr(plans[1], k))
    assert stacked[1:].batch_shape == (2,)
    goal = torch.arange(3).reshape(3, 1)  # an enumerated goal site's value
    picked = stacked[goal]
    assert picked.batch_shape == (3, 1)
    assert np.array_equal(picked.controls[2, 0], plans[2].controls)
    batched = Plan(*(getattr(stacked, k) for k in fields), np.zeros(3), np.zeros(3, int), np.ones(3, bool),
                   np.zeros(3), dt=0.1)
    for index in (2, slice(0, 2), np.array([2, 0]), goal):
        for k in fields:
            assert np.array_equal(getattr(stacked[index], k), getattr(batched[index], k))
    with pytest.raises(IndexError, match="no batch"):
        one[0]
    with pytest.raises(IndexError, match="too many"):
        stacked[0, 0]
