"""iLQG against LQR on an exactly linear system, and on the arm's 16 reaches."""

import mujoco
import numpy as np
import pytest

from ppl_ige.handlers.fingerprint import fingerprint
from ppl_ige.physics import ArmDescription, Body, build_arm, default_targets
from ppl_ige.planning import ILQG, Plan, ReachTask, backward_pass

DT, MASS, HEIGHT = 0.05, 2.0, 0.5


def point_mass(force_limit: float | None = None) -> Body:
    """A point mass on two slide joints, no gravity, damping or contacts: exactly linear dynamics
    under MuJoCo's semi-implicit Euler step (v' = v + dt u / m, q' = q + dt v'); with
    ``force_limit`` its two forces are limited to ``[-force_limit, force_limit]`` N."""
    s = mujoco.MjSpec()
    s.option.timestep = DT
    s.option.gravity = [0, 0, 0]
    s.option.integrator = mujoco.mjtIntegrator.mjINT_EULER
    s.option.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    b = s.worldbody.add_body(name="mass", pos=[0, 0, HEIGHT])
    b.add_joint(name="x", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[1, 0, 0])
    b.add_joint(name="y", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0, 1, 0])
    b.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.05, 0, 0], mass=MASS)
    b.add_site(name="p")
    limits = {} if force_limit is None else {"ctrllimited": 1, "ctrlrange": [-force_limit, force_limit]}
    for j in ("x", "y"):
        s.add_actuator(name=j, target=j, trntype=mujoco.mjtTrn.mjTRN_JOINT, **limits)
    return Body(s.compile(), ("p",), start=np.array([0.1, -0.2, 0.3, 0.0]), horizon=20, name="point_mass")


def linear_model():
    I2, Z2 = np.eye(2), np.zeros((2, 2))
    A = np.block([[I2, DT * I2], [Z2, I2]])
    B = np.vstack([DT * DT / MASS * I2, DT / MASS * I2])
    return A, B


def lq_by_least_squares(x0, goal, T, wu, wp, wv):
    """The optimal open-loop controls of the LQ problem, by dense least squares over all controls."""
    A, B = linear_model()
    Phi = np.linalg.matrix_power(A, T)
    G = np.hstack([np.linalg.matrix_power(A, T - 1 - t) @ B for t in range(T)])  # x_T = Phi x0 + G U
    Cp, Cv = np.eye(4)[:2], np.eye(4)[2:]
    rows = [np.sqrt(wu) * np.eye(2 * T), np.sqrt(wp) * Cp @ G, np.sqrt(wv) * Cv @ G]
    rhs = [np.zeros(2 * T), np.sqrt(wp) * (goal[:2] - Cp @ Phi @ x0), -np.sqrt(wv) * Cv @ Phi @ x0]
    U = np.linalg.lstsq(np.vstack(rows), np.concatenate(rhs), rcond=None)[0]
    return U.reshape(T, 2)


def riccati_gains(T, wu, wp, wv):
    A, B = linear_model()
    P = 2 * np.diag([wp, wp, wv, wv])
    R = 2 * wu * np.eye(2)
    K = np.empty((T, 2, 4))
    for t in range(T - 1, -1, -1):
        K[t] = -np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
        P = A.T @ P @ A + A.T @ P @ B @ K[t]
    return K


@pytest.mark.parametrize("regularization", ["control", "state"])
def test_ilqg_equals_lqr_on_a_linear_system(regularization):
    body = point_mass()
    goal = np.array([0.6, 0.4, HEIGHT])
    wu, wp, wv = 0.01, 100.0, 1.0
    task = ReachTask("p", goal, control_weight=wu, position_weight=wp, velocity_weight=wv, scaling="none",
                     tolerance=None)
    plan = ILQG(tol_fun=1e-12, tol_grad=1e-9, derivative_skip=3, regularization=regularization)(body, task)
    assert plan.converged and plan.batch_shape == ()
    np.testing.assert_allclose(
        plan.controls, lq_by_least_squares(body.start, goal, 20, wu, wp, wv), atol=1e-6
    )
    np.testing.assert_allclose(plan.gains, riccati_gains(20, wu, wp, wv), atol=1e-5)
    A, _ = linear_model()
    np.testing.assert_allclose(plan.A, np.broadcast_to(A, (20, 4, 4)), atol=1e-7)


def test_backward_pass_matches_a_plain_per_problem_recursion():
    rng = np.random.default_rng(1)
    N, T, nx, nu = 3, 7, 4, 2
    A = rng.standard_normal((N, T, nx, nx)) * 0.5
    B = rng.standard_normal((N, T, nx, nu))
    lx, lu = rng.standard_normal((N, T + 1, nx)), rng.standard_normal((N, T, nu))
    G = rng.standard_normal((N, T + 1, nx, nx))
    lxx = G @ np.swapaxes(G, -1, -2)
    luu = np.broadcast_to(2 * np.eye(nu), (N, T, nu, nu)).copy()
    lux = 0.1 * rng.standard_normal((N, T, nu, nx))
    lam = np.array([0.0, 0.3, 2.0])
    k, K, dV, ok = backward_pass(A, B, lx, lu, lxx, luu, lux, lam)
    assert ok.all()
    for n in range(N):
        Vx, Vxx, d1, d2 = lx[n, T], lxx[n, T], 0.0, 0.0
        for t in reversed(range(T)):
            a, b = A[n, t], B[n, t]
            Qx, Qu = lx[n, t] + a.T @ Vx, lu[n, t] + b.T @ Vx
            Qxx, Quu, Qux = lxx[n, t] + a.T @ Vxx @ a, luu[n, t] + b.T @ Vxx @ b, lux[n, t] + b.T @ Vxx @ a
            kk = -np.linalg.solve(Quu + lam[n] * np.eye(nu), Qu)
            KK = -np.linalg.solve(Quu + lam[n] * np.eye(nu), Qux)
            np.testing.assert_allclose(k[n, t], kk, atol=1e-9)
            np.testing.assert_allclose(K[n, t], KK, atol=1e-9)
            d1, d2 = d1 + kk @ Qu, d2 + 0.5 * kk @ Quu @ kk
            Vx = Qx + KK.T @ Quu @ kk + KK.T @ Qu + Qux.T @ kk
            Vxx = Qxx + KK.T @ Quu @ KK + KK.T @ Qux + Qux.T @ KK
        np.testing.assert_allclose(dV[n], [d1, d2], atol=1e-9)
    bad = luu.copy()
    bad[1] = -np.eye(nu)
    *_, ok = backward_pass(A, B, lx, lu, 0 * lxx, bad, lux, np.zeros(N))
    assert ok.tolist() == [True, False, True]


@pytest.fixture(scope="module")
def arm():
    return build_arm()


@pytest.fixture(scope="module")
def all_reaches(arm):
    return ILQG()(arm, ReachTask("hand", default_targets()))


def test_reaches_every_default_target_within_a_centimetre(arm, all_reaches):
    plan = all_reaches
    targets = default_targets()
    assert plan.batch_shape == (16,) and plan.converged.all()
    hand = arm.site_positions(plan.states[:, -1], "hand")[:, 0]
    err = np.linalg.norm(hand - targets, axis=1)
    assert err.max() <= 0.01
    np.testing.assert_allclose(plan.final_error, err, atol=1e-12)
    assert np.abs(plan.states[:, -1, 6:]).max() < 0.1, "the hand stops at the target"
    np.testing.assert_allclose(arm.simulate(plan), plan.states, atol=1e-9)
    assert plan.iterations.max() < 30


def test_warm_starts(arm, all_reaches):
    """The default plans (neighbour warm starts) agree with cold starts; a converged plan as the
    warm start converges at once."""
    pick = [0, 5, 10, 15]
    task = ReachTask("hand", default_targets()[pick])
    again = ILQG()(arm, task, warm_start=all_reaches[pick])
    assert again.iterations.max() <= 2
    assert np.all(again.cost <= all_reaches.cost[pick] + 1e-6)
    cold = ILQG(warm_start="none")(arm, task)
    assert cold.converged.all() and cold.final_error.max() <= 0.01
    np.testing.assert_allclose(cold.cost, all_reaches.cost[pick], rtol=0.02)
    np.testing.assert_allclose(cold.states[:, -1, :6], all_reaches.states[pick, -1, :6], atol=0.05)


def test_plan_batches_index_and_fingerprint(arm, all_reaches):
    grid = default_targets()[:4].reshape(2, 2, 3)
    plan = ILQG(max_iterations=2, warn=False)(arm, ReachTask("hand", grid), horizon=15)
    assert plan.batch_shape == (2, 2) and plan.horizon == 15
    assert plan.states.shape == (2, 2, 16, 12) and plan.gains.shape == (2, 2, 15, 6, 12)
    assert plan.A.shape == (2, 2, 15, 12, 12) and plan.B.shape == (2, 2, 15, 12, 6)
    one = plan[1, 0]
    assert isinstance(one, Plan) and one.batch_shape == () and one.dt == arm.dt
    np.testing.assert_array_equal(one.controls, plan.controls[1, 0])
    assert fingerprint(plan[0]) == fingerprint(plan[0]) != fingerprint(plan[1])
    with pytest.raises(IndexError):
        one[0]


def test_non_convergence_warns_with_the_final_error(arm):
    with pytest.warns(RuntimeWarning, match=r"did not (converge|reach) .* final errors"):
        plan = ILQG(max_iterations=1)(arm, ReachTask("hand", default_targets()[15]))
    assert not plan.converged


def test_gravity_reference_cost_equals_builtin_gravity_compensation():
    """Cost |u - u_grav(q)|^2 on an uncompensated arm is the same problem as |u|^2 on the
    arm whose actuators compensate gravity: same motion, same total joint torques."""
    target = default_targets()[6]
    compensated = build_arm()
    plain_desc = ArmDescription(gravity_compensation=False)
    plain = build_arm(plain_desc)
    kw = dict(tol_fun=1e-7, derivative_skip=2)
    p1 = ILQG(**kw)(compensated, ReachTask("hand", target), horizon=60)
    p2 = ILQG(**kw)(plain, ReachTask("hand", target, reference_skip=1), horizon=60)  # exact derivatives
    assert p1.converged and p2.converged
    np.testing.assert_allclose(p2.states, p1.states, atol=2e-3)
    gear = np.array(plain_desc.gear)
    tau1 = gear * p1.controls + gear * plain.gravity_compensation(p1.states[:-1, :6])
    np.testing.assert_allclose(gear * p2.controls, tau1, atol=0.02 * np.abs(tau1).max())


def test_bad_inputs_raise_clear_errors(arm):
    with pytest.raises(ValueError, match=r"targets must have shape \(\*batch, 3\)"):
        ReachTask("hand", np.zeros((16, 2)))
    with pytest.raises(ValueError, match="control_weight"):
        ReachTask("hand", np.zeros(3), control_weight=0.0)
    with pytest.raises(ValueError, match="unknown site 'finger'"):
        ILQG()(arm, ReachTask("finger", np.zeros(3)))
    with pytest.raises(ValueError, match="derivative_skip"):
        ILQG(derivative_skip=0)
    with pytest.raises(ValueError, match="warm_start"):
        ILQG(warm_start="nearest")
    with pytest.raises(ValueError, match="start must have last dimension nx=12"):
        ILQG()(arm, ReachTask("hand", np.zeros(3)), start=np.zeros(4))
    with pytest.raises(ValueError, match="does not broadcast"):
        ILQG()(arm, ReachTask("hand", np.zeros((2, 3))), start=np.zeros((3, 12)))
    with pytest.raises(ValueError, match="no goals"):
        ILQG()(arm, ReachTask("hand", np.zeros((0, 3))))
    with pytest.raises(ValueError, match="warm_start controls"):
        ILQG()(arm, ReachTask("hand", np.zeros(3)), warm_start=np.zeros((10, 6)))


def test_reach_task_with_arrival_frames_derivatives_match_finite_differences(arm):
    """l_x, l_u equal central differences of the cost; the Gauss-Newton l_xx equals
    2 sum_t w_t J_t^T J_t with J_t the finite-difference Jacobian of the hand position, over the hold."""
    T, rng = 8, np.random.default_rng(1)
    targets = default_targets()[[0, 9]]
    task = ReachTask("hand", targets, arrival_frames=[3, 6], hold_weight=40.0, running_position_weight=2.0,
                     position_weight=1e3, scaling="none")
    X = np.concatenate([arm.start[:6] + 0.3 * rng.standard_normal((2, T + 1, 6)),
                        rng.standard_normal((2, T + 1, 6))], -1)
    U = 0.2 * rng.standard_normal((2, T, 6))
    idx = np.arange(2)
    lx, lu, lxx, luu, lux = task.derivatives(arm, X, U, idx)
    eps = 1e-6
    fd_x = np.zeros_like(X)
    for t in range(T + 1):
        for i in range(arm.nx):
            d = np.zeros_like(X)
            d[:, t, i] = eps  # the cost is a sum over goals, so all goals are perturbed at once
            fd_x[:, t, i] = (task.cost(arm, X + d, U, idx) - task.cost(arm, X - d, U, idx)) / (2 * eps)
    fd_u = np.zeros_like(U)
    for t in range(T):
        for i in range(arm.nu):
            d = np.zeros_like(U)
            d[:, t, i] = eps
            fd_u[:, t, i] = (task.cost(arm, X, U + d, idx) - task.cost(arm, X, U - d, idx)) / (2 * eps)
    np.testing.assert_allclose(lx, fd_x, rtol=1e-5, atol=1e-5 * np.abs(fd_x).max())
    np.testing.assert_allclose(lu, fd_u, rtol=1e-5, atol=1e-7)
    W = task.position_weights(arm, X[:, 0], T, idx)
    assert W[0].tolist() == [2.0] * 3 + [42.0] * 5 + [1e3] and W[1].tolist() == [2.0] * 6 + [42.0] * 2 + [1e3]
    for n in range(2):
        for t in range(T + 1):
            Jfd = np.zeros((3, arm.nq))
            for q in range(arm.nq):
                d = np.zeros(arm.nx)
                d[q] = eps
                Jfd[:, q] = (arm.site_positions(X[n, t] + d, "hand")[0]
                             - arm.site_positions(X[n, t] - d, "hand")[0]) / (2 * eps)
            np.testing.assert_allclose(lxx[n, t, :6, :6], 2 * W[n, t] * Jfd.T @ Jfd, rtol=1e-5, atol=1e-5)
    np.testing.assert_array_equal(lxx[:, T, 6:, 6:], np.broadcast_to(2 * np.eye(6), (2, 6, 6)))
    np.testing.assert_array_equal(luu, np.broadcast_to(2 * np.eye(6), (2, T, 6, 6)))
    assert not lux.any()


def test_backward_pass_flags_non_finite_derivatives():
    """An unstable rollout's NaN derivatives fail that goal's pass (ok False) and leave the others'."""
    rng = np.random.default_rng(2)
    N, T, nx, nu = 3, 5, 4, 2
    A = np.broadcast_to(np.eye(nx), (N, T, nx, nx)).copy()
    B = rng.standard_normal((N, T, nx, nu))
    lx, lu = rng.standard_normal((N, T + 1, nx)), rng.standard_normal((N, T, nu))
    lxx = np.broadcast_to(np.eye(nx), (N, T + 1, nx, nx)).copy()
    luu = np.broadcast_to(2 * np.eye(nu), (N, T, nu, nu)).copy()
    lux = np.zeros((N, T, nu, nx))
    clean = backward_pass(A, B, lx, lu, lxx, luu, lux, np.zeros(N), check=False)
    A[1, 2, 0, 0] = np.nan
    k, K, dV, ok = backward_pass(A, B, lx, lu, lxx, luu, lux, np.zeros(N), check=False)
    assert ok.tolist() == [True, False, True]
    for a, b in zip((k, K, dV), clean[:3]):
        np.testing.assert_array_equal(a[[0, 2]], b[[0, 2]])
