"""Body (MuJoCo world) and the arm: stepping, rollouts, linearizations, gravity compensation."""

import json

import mujoco
import numpy as np
import pytest

from ppl_ige.physics import ArmDescription, Body, build_arm, default_targets
from ppl_ige.physics.world import interpolation_grid
from ppl_ige.planning import ILQG, ReachTask


@pytest.fixture(scope="module")
def arm():
    return build_arm()


def _mj_loop(model, x0, U):
    d = mujoco.MjData(model)
    nq = model.nq
    d.qpos[:], d.qvel[:] = x0[:nq], x0[nq:]
    out = [np.concatenate([d.qpos, d.qvel])]
    for u in U:
        d.ctrl[:] = u
        mujoco.mj_step(model, d)
        out.append(np.concatenate([d.qpos, d.qvel]))
    return np.array(out)


def test_arm_layout_and_target_grid(arm):
    assert (arm.nq, arm.nv, arm.nu, arm.nx) == (6, 6, 6, 12)
    assert arm.dt == pytest.approx(0.01) and arm.horizon == 119
    assert arm.tracked_sites == ("hand", "wrist", "elbow")
    g = default_targets(0.75)
    assert g.shape == (16, 3)
    grid = g.reshape(4, 4, 3)
    assert np.all(np.diff(grid[:, 0, 0]) > 0), "rows go away from the body (x grows with the row)"
    assert np.all(np.diff(grid[0, :, 1]) < 0), "column 0 is on the left (+y), columns go right"
    assert np.all(grid[:, :2, 1] > 0) and np.all(grid[:, 2:, 1] < 0), "columns 0-1 left of the midline"
    assert np.allclose(g[:, 2], 0.75 + 0.03)
    desc = ArmDescription()
    dist = np.linalg.norm(g - np.array(desc.shoulder), axis=1)
    assert dist.max() < 0.9 * desc.reach, "every target within 90% of the arm's reach"
    # start pose: elbow bent, hand off the grid, in front of the body
    assert 0.5 < arm.start[3] < 2.6
    hand = arm.site_positions(arm.start, "hand")[0]
    assert hand[0] < g[:, 0].min() - 0.05


def test_zero_control_holds_the_arm_still(arm):
    assert arm.gravity_compensated
    np.testing.assert_allclose(arm.gravity_compensation(arm.start[:6]), 0.0, atol=1e-12)
    X = arm.rollout(arm.start, np.zeros((50, 6)))
    np.testing.assert_allclose(X[-1], arm.start, atol=1e-10)


def test_gravity_compensation_of_an_uncompensated_arm_holds_it_still():
    desc = ArmDescription(gravity_compensation=False)
    body = build_arm(desc)
    assert not body.gravity_compensated
    q = body.start[:6]
    ug = body.gravity_compensation(q)
    d = mujoco.MjData(body.model)
    d.qpos[:] = q
    mujoco.mj_forward(body.model, d)
    np.testing.assert_allclose(ug * np.array(desc.gear), d.qfrc_bias, rtol=1e-10, atol=1e-12)
    X = body.rollout(body.start, np.repeat(ug[None], 50, axis=0))
    np.testing.assert_allclose(X[-1], body.start, atol=1e-9)
    G = body.gravity_compensation_jacobian(q)
    dq = 1e-4 * np.random.default_rng(0).standard_normal(6)
    np.testing.assert_allclose(body.gravity_compensation(q + dq) - ug, G @ dq, atol=1e-7)


def test_rollout_and_step_match_a_plain_mj_step_loop(arm):
    rng = np.random.default_rng(1)
    U = 0.05 * rng.standard_normal((3, 40, 6))
    x0 = np.repeat(arm.start[None], 3, axis=0)
    x0[1, 6:] = 0.3
    X = arm.rollout(x0, U)
    assert X.shape == (3, 41, 12)
    for i in range(3):
        np.testing.assert_allclose(X[i], _mj_loop(arm.model, x0[i], U[i]), atol=1e-12)
    np.testing.assert_allclose(arm.step(x0, U[:, 0]), X[:, 1], atol=1e-12)
    # broadcasting: one start, a (2, 2) batch of control sequences
    assert arm.rollout(arm.start, U[:2, None].repeat(2, axis=1)).shape == (2, 2, 41, 12)


def test_linearize_matches_central_differences_of_step(arm):
    rng = np.random.default_rng(2)
    x = arm.start + np.concatenate([0.1 * rng.standard_normal(6), 0.2 * rng.standard_normal(6)])
    u = 0.05 * rng.standard_normal(6)
    A, B = arm.linearize(x[None], u[None])
    A, B = A[0], B[0]
    h = 1e-6
    Ad = np.stack([(arm.step(x + h * e, u) - arm.step(x - h * e, u)) / (2 * h) for e in np.eye(12)], axis=1)
    Bd = np.stack([(arm.step(x, u + h * e) - arm.step(x, u - h * e)) / (2 * h) for e in np.eye(6)], axis=1)
    np.testing.assert_allclose(A, Ad, atol=2e-4 * np.abs(Ad).max())
    np.testing.assert_allclose(B, Bd, atol=2e-4 * np.abs(Bd).max())


def test_frame_skip_steps_and_linearizes_whole_frames():
    body = build_arm(ArmDescription(timestep=0.005, frame_skip=2))
    assert body.dt == pytest.approx(0.01)
    rng = np.random.default_rng(4)
    x = body.start + np.concatenate([np.zeros(6), 0.2 * rng.standard_normal(6)])
    u = 0.05 * rng.standard_normal(6)
    np.testing.assert_allclose(body.step(x, u), _mj_loop(body.model, x, [u, u])[-1], atol=1e-12)
    A, B = body.linearize(x[None], u[None])
    h = 1e-6
    Ad = np.stack([(body.step(x + h * e, u) - body.step(x - h * e, u)) / (2 * h) for e in np.eye(12)], axis=1)
    Bd = np.stack([(body.step(x, u + h * e) - body.step(x, u - h * e)) / (2 * h) for e in np.eye(6)], axis=1)
    np.testing.assert_allclose(A[0], Ad, atol=2e-4 * np.abs(Ad).max())
    np.testing.assert_allclose(B[0], Bd, atol=2e-4 * np.abs(Bd).max())
    U = np.repeat(u[None, None], 2, axis=0).repeat(5, axis=1)
    X, _ = body.closed_loop(np.repeat(x[None], 2, axis=0), U)
    np.testing.assert_allclose(X, body.rollout(np.repeat(x[None], 2, axis=0), U), atol=1e-12)


def test_derivative_skip_interpolates_linearly_between_grid_points(arm):
    rng = np.random.default_rng(3)
    U = 0.1 * rng.standard_normal((1, 13, 6))
    X = arm.rollout(arm.start, U)
    A1, B1 = arm.linearize(X, U, derivative_skip=1)
    A4, B4 = arm.linearize(X, U, derivative_skip=4)
    grid, _, _, _ = interpolation_grid(13, 4)
    assert grid.tolist() == [0, 4, 8, 12]
    np.testing.assert_allclose(A4[:, grid], A1[:, grid], atol=1e-12)
    np.testing.assert_allclose(A4[:, 5], 0.75 * A1[:, 4] + 0.25 * A1[:, 8], atol=1e-12)
    np.testing.assert_allclose(B4[:, 11], 0.25 * B1[:, 8] + 0.75 * B1[:, 12], atol=1e-12)
    with pytest.raises(ValueError, match="derivative_skip"):
        arm.linearize(X, U, derivative_skip=0)


def test_simulate_shapes_noise_and_zero_noise_reproduces_the_plan(arm):
    task = ReachTask("hand", default_targets()[[0, 15]])
    plan = ILQG(max_iterations=3, warn=False)(arm, task, horizon=30)
    S = arm.simulate(plan)
    assert S.shape == (2, 31, 12)
    np.testing.assert_allclose(S, plan.states, atol=1e-10)
    noisy = arm.simulate(plan, control_noise=0.05, n=4, seed=0)
    assert noisy.shape == (4, 2, 31, 12)
    np.testing.assert_allclose(noisy, arm.simulate(plan, control_noise=0.05, n=4, seed=0))
    assert not np.allclose(noisy, arm.simulate(plan, control_noise=0.05, n=4, seed=1))
    assert np.abs(noisy[:, :, -1] - plan.states[:, -1]).max() > 1e-4
    states, controls = arm.simulate(plan, control_noise=0.05, n=4, seed=0, return_controls=True)
    assert controls.shape == (4, 2, 30, 6)
    np.testing.assert_allclose(states, noisy)
    np.testing.assert_allclose(arm.rollout(states[..., 0, :], controls), states, atol=1e-10)
    # closed loop: the feedback keeps noisy runs nearer the plan than open-loop replay does
    open_loop = arm.rollout(
        plan.states[:, 0],
        plan.controls[None] + 0.05 * np.random.default_rng(0).standard_normal((4, 2, 30, 6)),
    )
    assert np.abs(noisy - plan.states).mean() < np.abs(open_loop - plan.states).mean()


def test_site_jacobians_match_differences_of_site_positions(arm):
    x = arm.start.copy()
    P, J = arm.site_jacobians(x, ["hand", "elbow"])
    assert P.shape == (2, 3) and J.shape == (2, 3, 6)
    h = 1e-6
    for i in range(6):
        dx = np.zeros(12)
        dx[i] = h
        d = (
            arm.site_positions(x + dx, ["hand", "elbow"]) - arm.site_positions(x - dx, ["hand", "elbow"])
        ) / (2 * h)
        np.testing.assert_allclose(J[..., i], d, atol=1e-7)


def test_arm_description_round_trips_through_json():
    desc = ArmDescription(upper_arm_length=0.31, start_qpos=(-0.5, 0.3, 0.2, 2.0, 0.0, 0.0))
    again = ArmDescription.from_dict(json.loads(json.dumps(desc.to_dict())))
    assert again == desc
    a, b = build_arm(desc), build_arm(again)
    assert a.cache_key() == b.cache_key()
    assert build_arm().cache_key() != a.cache_key()


def test_bad_inputs_raise_clear_errors(arm):
    with pytest.raises(ValueError, match="arm description: unknown keys"):
        ArmDescription.from_dict({"elbow_length": 0.3})
    with pytest.raises(ValueError, match="6 entries"):
        ArmDescription(damping=(1.0, 1.0))
    with pytest.raises(ValueError, match="positive"):
        ArmDescription(forearm_length=-0.1)
    with pytest.raises(ValueError, match="unknown site 'nose'"):
        arm.site_positions(arm.start, "nose")
    with pytest.raises(ValueError, match="nx=12"):
        arm.rollout(np.zeros(5), np.zeros((3, 6)))
    with pytest.raises(ValueError, match="nu=6"):
        arm.rollout(arm.start, np.zeros((3, 2)))
    with pytest.raises(ValueError, match="targets must have shape"):
        build_arm(targets=np.zeros((4, 2)))
    s = mujoco.MjSpec()
    b = s.worldbody.add_body(name="ball")
    b.add_freejoint()
    b.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.1, 0, 0], mass=1.0)
    free = Body(s.compile())
    assert (free.nx, free.ndx, free.euclidean) == (13, 12, False)
    with pytest.raises(ValueError, match="quaternion of the state is zero"):
        Body(s.compile(), start=np.zeros(13))
    with pytest.raises(ValueError, match=r"start must have shape \(13,\)"):
        Body(s.compile(), start=np.zeros(12))
