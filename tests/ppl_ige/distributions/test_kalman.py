"""The one Kalman covariance step against the textbook closed form, its two backends against each
other, and a filter built from it against the joint Gaussian density of the frames (brute force)."""

import numpy as np
import pytest
import torch
from scipy.stats import multivariate_normal

from ppl_ige.distributions.kalman import covariance_step, symmetrized


def _problem(rng, batch=(), n=4, m=2):
    A = rng.standard_normal((*batch, n, n))
    P = A @ A.swapaxes(-1, -2) + 0.5 * np.eye(n)
    H = rng.standard_normal((*batch, m, n))
    F = 0.5 * rng.standard_normal((*batch, n, n))
    B = rng.standard_normal((*batch, n, n))
    Q = B @ B.swapaxes(-1, -2) * 0.1 + 0.01 * np.eye(n)
    R = np.diag(rng.uniform(0.1, 0.5, m))
    return P, H, F, Q, R


def test_the_step_is_the_textbook_update_and_the_joseph_form():
    rng = np.random.default_rng(0)
    P, H, F, Q, R = _problem(rng)
    step = covariance_step(P, H, R, F, Q)
    S = H @ P @ H.T + R
    G = P @ H.T @ np.linalg.inv(S)
    Pf = (np.eye(4) - G @ H) @ P
    joseph = (np.eye(4) - G @ H) @ P @ (np.eye(4) - G @ H).T + G @ R @ G.T
    np.testing.assert_allclose(step.L @ step.L.T, S, atol=1e-12)
    np.testing.assert_allclose(step.Linv @ step.L, np.eye(2), atol=1e-12)
    np.testing.assert_allclose(step.gain, G, atol=1e-12)
    np.testing.assert_allclose(step.P_filtered, Pf, atol=1e-12)
    np.testing.assert_allclose(step.P_filtered, joseph, atol=1e-12)
    np.testing.assert_allclose(step.P_next, F @ Pf @ F.T + Q, atol=1e-12)
    np.testing.assert_array_equal(step.P_next, step.P_next.T)


def test_numpy_and_torch_backends_agree_over_batch_axes_and_lost_frames():
    rng = np.random.default_rng(1)
    P, H, F, Q, R = _problem(rng, batch=(3, 5))
    seen = rng.uniform(size=(3, 5)) < 0.5
    a = covariance_step(P, H, R, F, Q, seen)
    b = covariance_step(torch.from_numpy(P), H, R, torch.from_numpy(F), Q, torch.from_numpy(seen))
    for x, y in zip(a, b):
        assert isinstance(y, torch.Tensor) and y.shape == x.shape
        np.testing.assert_allclose(y.numpy(), x, atol=1e-10, rtol=1e-10)
    np.testing.assert_array_equal(a.P_filtered[~seen], P[~seen])  # a lost frame skips the update
    one = covariance_step(P[1, 2], H[1, 2], R, F[1, 2], Q[1, 2], bool(seen[1, 2]))
    np.testing.assert_allclose(one.P_next, a.P_next[1, 2], atol=1e-13)
    assert covariance_step(P, H, R).P_next is None


def test_a_filter_of_steps_gives_the_joint_density_of_the_frames():
    """Prediction-error decomposition (Harvey 1989, §3.4) against the density of the stacked
    frames under the joint Gaussian of the linear model, written out in full."""
    rng = np.random.default_rng(2)
    n, m, T = 3, 2, 5
    P0, H, F, Q, R = _problem(rng, n=n, m=m)
    y = rng.standard_normal((T, m))
    # brute force: y = [H Φ_t] δ_0 + noise; the joint covariance of every frame at once
    Phi = [np.linalg.matrix_power(F, t) for t in range(T)]
    cov = np.zeros((T * m, T * m))
    for s in range(T):
        for t in range(T):
            Cst = Phi[s] @ P0 @ Phi[t].T  # Cov(δ_s, δ_t)
            for k in range(1, min(s, t) + 1):
                Cst = Cst + Phi[s - k] @ Q @ Phi[t - k].T
            cov[s * m:(s + 1) * m, t * m:(t + 1) * m] = H @ Cst @ H.T + (R if s == t else 0)
    expected = multivariate_normal(np.zeros(T * m), cov).logpdf(y.ravel())
    delta, P, total = np.zeros(n), P0, 0.0
    for t in range(T):
        step = covariance_step(P, H, R, F, Q)
        e = y[t] - H @ delta
        z = step.Linv @ e
        total += -0.5 * z @ z - np.log(np.diag(step.L)).sum() - 0.5 * m * np.log(2 * np.pi)
        delta, P = F @ (delta + step.gain @ e), step.P_next
    assert total == pytest.approx(expected, abs=1e-9)


def test_symmetrized_and_errors():
    a = np.arange(8.0).reshape(2, 2, 2)
    np.testing.assert_array_equal(symmetrized(a), 0.5 * (a + a.transpose(0, 2, 1)))
    assert torch.equal(symmetrized(torch.from_numpy(a)), torch.from_numpy(symmetrized(a)))
    with pytest.raises(ValueError, match="F given without Q"):
        covariance_step(np.eye(2), np.eye(2), np.eye(2), np.eye(2))
