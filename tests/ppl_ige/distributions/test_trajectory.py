"""The EKF trajectory likelihood against dense multivariate-normal answers on linear-Gaussian systems."""

from types import SimpleNamespace

import numpy as np
import pyro
import pyro.distributions as dist
import pytest
import torch
from pyro import poutine

from ppl_ige.distributions import LinearSensor, MotionNoise, TrajectoryLikelihood


def linear_plan(batch=(2,), T=6, nx=4, nu=2, seed=0):
    """A random time-varying linear system with a consistent nominal rollout and feedback gains."""
    rng = np.random.default_rng(seed)
    A = np.eye(nx) + 0.2 * rng.standard_normal((*batch, T, nx, nx))
    B = 0.5 * rng.standard_normal((*batch, T, nx, nu))
    K = 0.3 * rng.standard_normal((*batch, T, nu, nx))
    U = rng.standard_normal((*batch, T, nu))
    X = np.zeros((*batch, T + 1, nx))
    X[..., 0, :] = rng.standard_normal(nx)
    for t in range(T):
        X[..., t + 1, :] = ((A[..., t, :, :] @ X[..., t, :, None])[..., 0]
                            + (B[..., t, :, :] @ U[..., t, :, None])[..., 0])
    return SimpleNamespace(states=X, controls=U, gains=K, A=A, B=B)


def dense_mvn(plan, sensor, noise):
    """The joint Gaussian of y_{0:T} built explicitly from the closed-loop system in x-space.

    x_{t+1} = A x_t + B (ū_t + K (x_t - x̄_t) + ε_t) + n_t, so x_t is an affine function of
    (x_0, ε_{0:t-1}, n_{0:t-1}); stack that map and push the noise covariance through it.
    """
    A, B, K = (torch.as_tensor(a) for a in (plan.A, plan.B, plan.gains))
    Xbar = torch.as_tensor(plan.states)
    *batch, T, nx, nu = B.shape
    C, d, R = sensor.C, sensor.d, sensor.covariance
    m = C.shape[0]
    su2 = torch.as_tensor(noise.control_std, dtype=torch.float64) ** 2 * torch.ones(nu, dtype=torch.float64)
    sx2 = torch.as_tensor(noise.state_std, dtype=torch.float64) ** 2 * torch.ones(nx, dtype=torch.float64)
    s02 = torch.as_tensor(noise.initial_std, dtype=torch.float64) ** 2 * torch.ones(nx, dtype=torch.float64)
    n_noise = nx + T * (nu + nx)
    noise_var = torch.cat([s02] + [torch.cat([su2, sx2]) for _ in range(T)])
    # Map from noise vector to each x_t deviation: M_t (nx, n_noise).
    M = torch.zeros(*batch, nx, n_noise, dtype=torch.float64)
    M[..., :, :nx] = torch.eye(nx, dtype=torch.float64)
    Ms = [M]
    for t in range(T):
        closed = A[..., t, :, :] + B[..., t, :, :] @ K[..., t, :, :]
        M = closed @ M
        off = nx + t * (nu + nx)
        M[..., :, off:off + nu] += B[..., t, :, :]
        M[..., :, off + nu:off + nu + nx] += torch.eye(nx, dtype=torch.float64)
        Ms.append(M)
    Mx = torch.stack(Ms, -3)                                   # (*b, T+1, nx, n_noise)
    My = (C @ Mx).reshape(*batch, (T + 1) * m, n_noise)
    cov = My @ torch.diag(noise_var) @ My.transpose(-1, -2) + torch.block_diag(*[R] * (T + 1))
    mean = (Xbar @ C.T + d).reshape(*batch, (T + 1) * m)
    return mean, cov


def make_sensor(nx=4, m=2, seed=1):
    rng = np.random.default_rng(seed)
    C = rng.standard_normal((m, nx))
    d = rng.standard_normal(m)
    L = 0.3 * rng.standard_normal((m, m)) + np.eye(m)
    return LinearSensor(C, d, L @ L.T + 0.1 * np.eye(m))


NOISE = MotionNoise(control_std=(0.4, 0.7), state_std=0.05, initial_std=0.2)


def observations(plan, sensor, seed=3, T=6):
    rng = np.random.default_rng(seed)
    track = TrajectoryLikelihood(plan, sensor, NOISE)
    mean = track.precomputation.ybar[:, 0]
    return mean.numpy() + rng.standard_normal(mean.shape)


def test_log_prob_equals_dense_mvn():
    plan, sensor = linear_plan(), make_sensor()
    y = observations(plan, sensor)
    track = TrajectoryLikelihood(plan, sensor, NOISE)
    mean, cov = dense_mvn(plan, sensor, NOISE)
    expected = torch.distributions.MultivariateNormal(mean, cov).log_prob(torch.as_tensor(y).reshape(-1))
    assert track.batch_shape == (2,) and track.event_shape == (7, 2)
    torch.testing.assert_close(track.log_prob(y), expected, rtol=1e-9, atol=1e-9)


def test_every_prefix_equals_dense_mvn_marginal():
    plan, sensor = linear_plan(T=5), make_sensor()
    y = observations(plan, sensor)
    track = TrajectoryLikelihood(plan, sensor, NOISE)
    mean, cov = dense_mvn(plan, sensor, NOISE)
    cumulative = track.log_likelihoods(y).cumsum(-1)
    for k in range(1, 7):
        n = 2 * k
        ref = torch.distributions.MultivariateNormal(mean[..., :n], cov[..., :n, :n]).log_prob(
            torch.as_tensor(y[:k]).reshape(-1))
        torch.testing.assert_close(cumulative[..., k - 1], ref, rtol=1e-9, atol=1e-9)
        torch.testing.assert_close(track.log_prob(y[:k]), ref, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("lost", [[2], [0, 3], [1, 2, 4], [6]])
def test_lost_frames_equal_marginalizing_them_out(lost):
    plan, sensor = linear_plan(), make_sensor()
    y = observations(plan, sensor)
    y_lost = y.copy()
    y_lost[lost] = np.nan
    keep = [t for t in range(7) if t not in lost]
    idx = torch.tensor([2 * t + j for t in keep for j in range(2)])
    mean, cov = dense_mvn(plan, sensor, NOISE)
    ref = torch.distributions.MultivariateNormal(mean[..., idx], cov[..., idx[:, None], idx]).log_prob(
        torch.as_tensor(y[keep]).reshape(-1))
    track = TrajectoryLikelihood(plan, sensor, NOISE)
    torch.testing.assert_close(track.log_prob(y_lost), ref, rtol=1e-9, atol=1e-9)
    ll = track.log_likelihoods(y_lost)
    assert torch.all(ll[..., lost] == 0)


def test_steps_predictives_sum_to_log_prob_and_online_filter_agrees():
    plan, sensor = linear_plan(batch=(3,)), make_sensor()
    y = observations(plan, sensor)
    y[[1, 4]] = np.nan
    track = TrajectoryLikelihood(plan, sensor, NOISE)
    frames = track.steps(y)
    zero = torch.zeros(3, dtype=torch.float64)
    total = sum(torch.where(f.seen, f.predictive.log_prob(f.y), zero) for f in frames)
    torch.testing.assert_close(total, track.log_prob(y))
    assert all(torch.isfinite(f.y).all() for f in frames)
    assert [bool(f.seen) for f in frames] == [True, False, True, True, False, True, True]
    filt = track.filter()
    online = torch.stack([filt.update(row) for row in y], -1)
    torch.testing.assert_close(online, track.log_likelihoods(y))
    torch.testing.assert_close(filt.log_likelihood, track.log_prob(y))


def test_steps_in_a_pyro_model_with_mask():
    plan, sensor = linear_plan(batch=(2,)), make_sensor()
    y = observations(plan, sensor)
    y[3] = np.nan
    track = TrajectoryLikelihood(plan, sensor, NOISE)

    def model():
        for t, frame in enumerate(track.steps(y)):
            with poutine.mask(mask=frame.seen):
                pyro.sample(f"y_{t}", frame.predictive, obs=frame.y)

    tr = poutine.trace(model).get_trace()
    tr.compute_log_prob()
    total = sum(site["log_prob"] for site in tr.nodes.values() if site["type"] == "sample")
    torch.testing.assert_close(total, track.log_prob(y))


def test_sample_moments_match_dense_mvn():
    torch.manual_seed(0)
    plan, sensor = linear_plan(batch=(1,), T=3), make_sensor()
    track = TrajectoryLikelihood(plan, sensor, NOISE)
    draws = track.sample((20000,))[:, 0].reshape(20000, -1)
    mean, cov = dense_mvn(plan, sensor, NOISE)
    torch.testing.assert_close(draws.mean(0), mean[0], atol=0.08, rtol=0)
    emp = torch.cov(draws.T)
    assert (emp - cov[0]).abs().max() < 0.05 * cov[0].abs().max() + 0.05


def test_kalman_beats_a_wrong_plan():
    """Observations drawn from plan 0 score higher under plan 0 than under a shifted plan 1."""
    torch.manual_seed(1)
    plan, sensor = linear_plan(batch=(1,)), make_sensor()
    shifted = linear_plan(batch=(1,))
    shifted.states = shifted.states + 1.5
    both = SimpleNamespace(**{k: np.concatenate([getattr(plan, k), getattr(shifted, k)]) for k in vars(plan)})
    y = TrajectoryLikelihood(plan, sensor, NOISE).sample()[0]
    lp = TrajectoryLikelihood(both, sensor, NOISE).log_prob(y)
    assert lp[0] > lp[1]


def test_bad_inputs():
    plan, sensor = linear_plan(), make_sensor()
    track = TrajectoryLikelihood(plan, sensor, NOISE)
    with pytest.raises(ValueError, match="expected shape"):
        track.log_prob(np.zeros((3, 5)))
    with pytest.raises(ValueError, match="more than the plan"):
        track.log_prob(np.zeros((8, 2)))
    with pytest.raises(ValueError, match="infinite"):
        track.log_prob(np.full((2, 2), np.inf))
    with pytest.raises(ValueError, match="frames must be"):
        TrajectoryLikelihood(plan, sensor, NOISE, frames=9)
    with pytest.raises(ValueError, match="control_std"):
        TrajectoryLikelihood(plan, sensor, MotionNoise(control_std=(1.0, 2.0, 3.0)))
    with pytest.raises(ValueError, match="inconsistent plan"):
        TrajectoryLikelihood(SimpleNamespace(**{**vars(plan), "states": plan.states[..., :3, :]}), sensor)
    assert isinstance(track.steps(np.zeros((2, 2)))[0].predictive, dist.MultivariateNormal)


class PolarSensor:
    """A nonlinear sensor: y = (x0 cos x1, x0 sin x1), the position of a point at range x0, bearing x1."""

    dim = 2
    covariance = torch.diag(torch.tensor([0.05, 0.08], dtype=torch.float64))

    def observe(self, states):
        states = torch.as_tensor(states, dtype=torch.float64)
        r, a = states[..., 0], states[..., 1]
        return torch.stack([r * torch.cos(a), r * torch.sin(a)], -1)

    def jacobian(self, states):
        states = torch.as_tensor(states, dtype=torch.float64)
        r, a = states[..., 0], states[..., 1]
        J = torch.zeros(*states.shape[:-1], 2, states.shape[-1], dtype=torch.float64)
        J[..., 0, 0], J[..., 0, 1] = torch.cos(a), -r * torch.sin(a)
        J[..., 1, 0], J[..., 1, 1] = torch.sin(a), r * torch.cos(a)
        return J


def textbook_ekf(plan, sensor, noise, y):
    """A plain numpy EKF in absolute coordinates, one goal: x̂ is the state estimate itself."""
    A, B, K, X = (np.asarray(getattr(plan, k)) for k in ("A", "B", "gains", "states"))
    nx, nu = A.shape[-1], B.shape[-1]
    Su = np.eye(nu) * np.square(np.broadcast_to(noise.control_std, nu))
    Sx, P = np.eye(nx) * noise.state_std**2, np.eye(nx) * noise.initial_std**2
    R = sensor.covariance.numpy()
    x, total = X[0].copy(), []
    for t, yt in enumerate(y):
        h = sensor.observe(x).numpy()
        H = sensor.jacobian(x).numpy()
        S = H @ P @ H.T + R
        if np.isfinite(yt).all():
            e = yt - h
            total.append(-0.5 * e @ np.linalg.solve(S, e) - 0.5 * np.linalg.slogdet(2 * np.pi * S)[1])
            G = P @ H.T @ np.linalg.inv(S)
            x, P = x + G @ e, (np.eye(nx) - G @ H) @ P
        else:
            total.append(0.0)
        if t + 1 < len(y):
            F = A[t] + B[t] @ K[t]
            x = X[t + 1] + F @ (x - X[t])
            P = F @ P @ F.T + B[t] @ Su @ B[t].T + Sx
    return np.array(total)


def test_relinearized_ekf_equals_a_textbook_ekf_on_a_nonlinear_sensor():
    plan = linear_plan(batch=(1,), T=8, nx=4, nu=2, seed=4)
    plan.states[..., 0] += 3.0                           # ranges well away from 0
    sensor = PolarSensor()
    track = TrajectoryLikelihood(plan, sensor, NOISE, relinearize=True)
    y = track.sample()[0].numpy() + 0.3                  # off the nominal, so relinearizing matters
    y[[2, 5]] = np.nan
    expected = textbook_ekf(SimpleNamespace(**{k: getattr(plan, k)[0] for k in vars(plan)}), sensor, NOISE, y)
    got = track.log_likelihoods(y)[0].numpy()
    np.testing.assert_allclose(got, expected, rtol=1e-9, atol=1e-9)
    nominal = TrajectoryLikelihood(plan, sensor, NOISE).log_likelihoods(y)[0].numpy()
    assert np.abs(nominal - expected).max() > 1e-4          # the nominal linearization is a different filter
    filt = track.filter()
    online = torch.stack([filt.update(row) for row in y], -1)
    torch.testing.assert_close(online, track.log_likelihoods(y))
    frames = track.steps(y)
    zero = torch.zeros(1, dtype=torch.float64)
    total = sum(torch.where(f.seen, f.predictive.log_prob(f.y), zero) for f in frames)
    torch.testing.assert_close(total, track.log_prob(y))


def test_relinearized_equals_nominal_for_a_linear_sensor():
    plan, sensor = linear_plan(batch=(2, 3)), make_sensor()
    ybar = TrajectoryLikelihood(plan, sensor, NOISE).precomputation.ybar[:, 0, 0].numpy()
    y = ybar + np.random.default_rng(5).standard_normal(ybar.shape)
    y[[1, 4]] = np.nan
    a = TrajectoryLikelihood(plan, sensor, NOISE).log_likelihoods(y)
    b = TrajectoryLikelihood(plan, sensor, NOISE, relinearize=True).log_likelihoods(y)
    assert a.shape == (2, 3, 7)
    torch.testing.assert_close(a, b, rtol=1e-9, atol=1e-9)


def test_sensor_matches_mujoco_sites_and_jacobians():
    """The kinematic sensor (torch kinematics) against mj_kinematics and mj_jacSite at random states."""
    from ppl_ige.distributions import Sensor
    from ppl_ige.physics.arm import build_arm

    body = build_arm()
    sensor = Sensor(body, ("elbow", "hand"), noise_std=(0.01, 0.01, 0.02, 0.01, 0.01, 0.02))
    rng = np.random.default_rng(0)
    X = np.concatenate([body.start[:6] + 0.3 * rng.standard_normal((5, 6)), rng.standard_normal((5, 6))], -1)
    P, J = body.site_jacobians(X, ("elbow", "hand"))
    np.testing.assert_allclose(sensor.observe(torch.as_tensor(X)).numpy(), P.reshape(5, 6), atol=1e-10)
    H = sensor.jacobian(torch.as_tensor(X)).numpy()
    np.testing.assert_allclose(H[..., :6], J.reshape(5, 6, 6), atol=1e-10)
    assert np.all(H[..., 6:] == 0)                       # positions do not depend on velocities
    np.testing.assert_allclose(np.diag(sensor.covariance.numpy()), [1e-4, 1e-4, 4e-4] * 2)
    with pytest.raises(ValueError, match="unknown sites"):
        Sensor(body, ("nose",))
    with pytest.raises(ValueError, match="noise_std"):
        Sensor(body, ("hand",), noise_std=0.0)
