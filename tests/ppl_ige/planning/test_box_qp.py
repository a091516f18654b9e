"""Control-limited iLQG against the exact box-constrained LQ optimum (bounded linear least
squares), and the box QP against a brute-force solution."""

import numpy as np
import pytest
from scipy.optimize import lsq_linear, minimize

from ppl_ige.planning import ILQG, ReachTask
from ppl_ige.planning.box_qp import box_qp
from tests.ppl_ige.planning.test_ilqg import HEIGHT, linear_model, point_mass

T, LIMIT = 20, 0.6


def bounded_lq(x0, goal, wu, wp, wv):
    """The optimal controls of the LQ problem with |u| <= LIMIT, by bounded linear least squares."""
    A, B = linear_model()
    Phi = np.linalg.matrix_power(A, T)
    G = np.hstack([np.linalg.matrix_power(A, T - 1 - t) @ B for t in range(T)])
    Cp, Cv = np.eye(4)[:2], np.eye(4)[2:]
    rows = np.vstack([np.sqrt(wu) * np.eye(2 * T), np.sqrt(wp) * Cp @ G, np.sqrt(wv) * Cv @ G])
    rhs = np.concatenate([np.zeros(2 * T), np.sqrt(wp) * (goal[:2] - Cp @ Phi @ x0),
                          -np.sqrt(wv) * Cv @ Phi @ x0])
    return lsq_linear(rows, rhs, bounds=(-LIMIT, LIMIT), tol=1e-14, lsmr_tol="auto").x.reshape(T, 2)


def test_control_limited_ilqg_finds_the_bounded_lq_optimum():
    body = point_mass(force_limit=LIMIT)
    goal = np.array([0.22, -0.1, HEIGHT])  # 0.16 m in 1 s from rest at 0.3 m/s: the forces saturate
    wu, wp, wv = 0.01, 100.0, 1.0
    task = ReachTask("p", goal, control_weight=wu, position_weight=wp, velocity_weight=wv, scaling="none",
                     tolerance=None)
    best = bounded_lq(body.start, goal, wu, wp, wv)
    assert np.isclose(np.abs(best), LIMIT).sum() >= 4, "the optimum must saturate for the test to mean it"
    plan = ILQG(tol_fun=1e-12, tol_grad=1e-9, derivative_skip=1, control_limits="box")(body, task)
    assert plan.converged
    np.testing.assert_allclose(plan.controls, best, atol=1e-5)
    saturated = np.isclose(np.abs(plan.controls), LIMIT, atol=1e-9)
    assert np.all(plan.gains[saturated] == 0), "a saturated force gets no feedback"
    clipped = ILQG(tol_fun=1e-12, tol_grad=1e-9, derivative_skip=1, warn=False)(body, task)  # "clip"
    assert np.abs(clipped.gains[saturated]).max() > 1.0, "unconstrained gains act on a saturated force"


def test_box_qp_against_a_general_solver():
    rng = np.random.default_rng(0)
    n, nu = 6, 4
    G = rng.standard_normal((n, nu, nu))
    Quu = G @ np.swapaxes(G, -1, -2) + 0.5 * np.eye(nu)
    Qu = 3 * rng.standard_normal((n, nu))
    Qux = rng.standard_normal((n, nu, 5))
    lo, hi = -rng.uniform(0.1, 1.0, (n, nu)), rng.uniform(0.1, 1.0, (n, nu))
    k, K, clamped = box_qp(Quu, Qu, Qux, lo, hi)
    for i in range(n):
        f = lambda x, i=i: 0.5 * x @ Quu[i] @ x + Qu[i] @ x
        ref = minimize(f, np.zeros(nu), jac=lambda x, i=i: Quu[i] @ x + Qu[i], method="L-BFGS-B",
                       bounds=list(zip(lo[i], hi[i])), options={"ftol": 1e-15, "gtol": 1e-12}).x
        np.testing.assert_allclose(k[i], ref, atol=1e-6)
        free = ~clamped[i]
        K_free = -np.linalg.solve(Quu[i][np.ix_(free, free)], Qux[i][free])
        np.testing.assert_allclose(K[i][free], K_free, atol=1e-9)
        assert np.all(K[i][~free] == 0)
    assert clamped.any() and (~clamped).any()


def test_bad_option():
    with pytest.raises(ValueError, match="control_limits"):
        ILQG(control_limits="saturate")
