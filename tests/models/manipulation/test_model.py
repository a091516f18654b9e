"""The twirling hand (ppl_ige.physics.hand, models/manipulation): physics, tasks, learning, goals."""

import io
import json
from contextlib import redirect_stderr, redirect_stdout

import mujoco
import numpy as np
import pytest
import torch

from ppl_ige.models import manipulation as M
from ppl_ige.models.cli import main
from ppl_ige.models.manipulation.goal_reading import goal_reading, ilqg_demonstrations
from ppl_ige.physics import Body
from ppl_ige.planning.local_models import LearnedLocalModels


@pytest.fixture(scope="module")
def body():
    return M.build_hand()


def test_hand_layout_and_rest_state(body):
    n = body.scene.n_fingers
    assert (body.nq, body.nv, body.nu, body.nx) == (1 + 2 * n, 1 + 2 * n, 2 * n, 2 * (1 + 2 * n))
    assert all(body.model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE for j in range(body.model.njnt))
    d = mujoco.MjData(body.model)
    d.qpos[:], d.qvel[:] = body.start[: body.nq], body.start[body.nq :]
    mujoco.mj_forward(body.model, d)
    cyl = body.model.geom("cylinder").id
    touching = {int(d.contact[i].geom1) for i in range(d.ncon)} | {
        int(d.contact[i].geom2) for i in range(d.ncon)
    }
    assert {body.model.geom(f"finger{i}_tip").id for i in range(n)} | {cyl} <= touching
    tips = body.site_positions(body.start)[:n]
    r = body.scene.cylinder_radius + body.scene.tip_radius
    assert np.allclose(np.linalg.norm(tips[:, :2], axis=1), r, atol=0.002)
    # the rest posture is an equilibrium: holding it leaves the cylinder still
    X = body.rollout(body.start, np.tile(body.u_rest, (50, 1)))
    assert np.abs(X[:, 0]).max() < 1e-3


def test_the_fingers_turn_the_cylinder_both_ways(body):
    """Friction at the fingertips carries the cylinder: swinging every proximal joint back
    (servo targets -0.15 rad) rolls it counter-clockwise, swinging the fingers forward and
    pressing (+0.15 rad on both joints) rolls it clockwise; without a grip it stays put."""
    turn = lambda dq: body.rollout(
        body.start, np.tile(body.u_rest + np.tile(dq, body.scene.n_fingers), (40, 1))
    )[-1, 0]
    assert turn([-0.15, 0.0]) > 0.3
    assert turn([0.15, 0.15]) < -0.3
    spec_free = M.hand_model(body.scene)
    spec_free.geom_contype[:] = 0
    spec_free.geom_conaffinity[:] = 0
    free = Body(spec_free, start=body.start)
    X = free.rollout(body.start, np.tile(body.u_rest + np.tile([-0.15, 0.0], body.scene.n_fingers), (40, 1)))
    assert abs(X[-1, 0]) < 1e-6


def test_closed_loop_rollouts_agree_with_stepping(body):
    rng = np.random.default_rng(0)
    K = 0.1 * rng.standard_normal((10, body.nu, body.nx))
    k = body.u_rest + 0.05 * rng.standard_normal((10, body.nu))
    X1, U1 = body.rollout_policy(body.start, lambda t, x: K[t] @ x + k[t], 10)
    X2, U2 = body.closed_loop(body.start[None], k[None], K[None], np.zeros((1, 11, body.nx)))
    assert np.allclose(X1, X2[0]) and np.allclose(U1, U2[0])


def test_tasks_are_exact_quadratics_and_their_derivatives_match_finite_differences(body):
    rng = np.random.default_rng(1)
    for task in (M.twirl_task(body, -1, 0.8, horizon=5), M.hold_task(body, "curl", horizon=5)):
        X = body.start + 0.1 * rng.standard_normal((2, 6, body.nx))
        U = body.u_rest + 0.1 * rng.standard_normal((2, 5, body.nu))
        C, c, c0 = task.expansion()
        Z = np.concatenate([X[:, :-1], U], -1)
        quad = (
            0.5 * np.einsum("nti,tij,ntj->n", Z, C[:-1], Z)
            + np.einsum("nti,ti->n", Z, c[:-1])
            + c0[:-1].sum()
        )
        xT = X[:, -1]
        quad += (
            0.5 * np.einsum("ni,ij,nj->n", xT, C[-1, : body.nx, : body.nx], xT)
            + xT @ c[-1, : body.nx]
            + c0[-1]
        )
        assert np.allclose(quad, task.total_cost(X, U))
        lx, lu, lxx, luu, lux = task.derivatives(body, X, U)
        eps = 1e-6
        dX = np.zeros_like(X)
        dX[0, 2, 0] = eps
        assert (task.cost(body, X + dX, U)[0] - task.cost(body, X - dX, U)[0]) / (2 * eps) == pytest.approx(
            lx[0, 2, 0], abs=1e-6
        )
        dU = np.zeros_like(U)
        dU[1, 3, 4] = eps
        assert (task.cost(body, X, U + dU)[1] - task.cost(body, X, U - dU)[1]) / (2 * eps) == pytest.approx(
            lu[1, 3, 4], abs=1e-6
        )
    assert task.error(body, body.start[None]).shape == (1,)


def test_learning_lowers_the_twirl_cost(body):
    task = M.twirl_task(body, 1, 0.4, horizon=30)
    plan = LearnedLocalModels(iterations=3, samples=4, seed=0)(body, task)
    assert len(plan.costs) == 4
    assert plan.costs[-1] < 0.5 * plan.costs[0]
    assert np.mean(plan.sample_states[:, -1, 0]) > 0.2  # turned counter-clockwise toward 0.4 rad
    for r in plan.history[:-1]:
        assert r.kl <= 1.1 * r.epsilon
        assert np.all(np.linalg.eigvalsh(plan.dynamics.S) > 0)


def test_sensor_matches_mujoco_kinematics(body):
    sensor = M.tracking_sensor(body, noise_std=0.001)
    rng = np.random.default_rng(2)
    X = body.start + 0.2 * rng.standard_normal((3, body.nx))
    y = sensor.observe(torch.as_tensor(X)).numpy().reshape(3, -1, 3)
    for i in range(3):
        assert np.allclose(y[i], body.site_positions(X[i]), atol=1e-9)
    angle = np.arctan2(y[:, -1, 1], y[:, -1, 0])
    assert np.allclose(angle, X[:, 0], atol=1e-9)


def test_goal_reading_of_demonstrations_by_ilqg_falls_with_sensor_noise(body):
    """The observer's four twirl skills are learned (3 iterations x 4 rollouts); the
    demonstrations are not theirs but iLQG's on the true model, run closed loop with iLQG's own
    gains and servo noise, 5 of each goal; the observer sees only the fingertips and the rim mark.

    Measured (2026-12-22) over five draws of the sensor noise: at 1 cm the final MAP is right for
    18-20 of the 20 and the true goal's mean posterior is 0.93-0.98; at 10 cm 0.38-0.46; at 30 cm
    the rate is 6-9 of 20 and the mean posterior 0.27-0.30, near chance (0.25)."""
    import ppl_ige as ige

    candidates, tasks = M.goal_tasks(body, "twirl", horizon=30)
    planner = LearnedLocalModels(iterations=3, samples=4, seed=0)
    with ige.handlers.cache():
        demos = ilqg_demonstrations(body, tasks, per_goal=5, seed=100)
        readings = goal_reading(body, tasks, planner, demos, [0.01, 0.1, 0.3])
    assert len(demos) == 20 and sorted({d.goal for d in demos}) == [0, 1, 2, 3]
    # the demonstrations do what their goals ask: each twirl ends on its own side, past half its angle
    for d in demos:
        direction, angle = candidates[d.goal]
        assert direction * d.states[-1, 0] > 0.5 * angle
    truth = [d.goal for d in demos]
    p_true = [float(np.mean(r.posterior[np.arange(20), truth])) for r in readings]
    assert readings[0].rate >= 0.85 and p_true[0] >= 0.9
    assert p_true[1] <= 0.55
    assert readings[2].rate <= 0.6 and p_true[2] <= 0.4
    assert np.allclose(readings[0].posterior.sum(1), 1.0)
    with pytest.raises(ValueError, match="per_goal"):
        ilqg_demonstrations(body, tasks, per_goal=0)
    with pytest.raises(ValueError, match="control_std"):
        ilqg_demonstrations(body, tasks, per_goal=1, control_std=-0.1)


def test_bad_input(body):
    with pytest.raises(ValueError, match="direction"):
        M.twirl_task(body, 0, 0.5)
    with pytest.raises(ValueError, match="angle"):
        M.twirl_task(body, 1, -0.5)
    with pytest.raises(ValueError, match="unknown pose"):
        M.hold_task(body, "fist")
    with pytest.raises(ValueError, match="pair"):
        M.hold_task(body, (0.1, 0.2, 0.3))
    with pytest.raises(ValueError, match="horizon"):
        M.hold_task(body, "spread", horizon=1)
    with pytest.raises(ValueError, match="n_fingers"):
        M.HandDescription(n_fingers=1)
    with pytest.raises(ValueError, match="cylinder_radius"):
        M.HandDescription(cylinder_radius=-0.01)
    with pytest.raises(ValueError, match="skill"):
        M.goal_tasks(body, "juggle")
    other = M.twirl_task(body, 1, 0.5)
    with pytest.raises(ValueError, match="task is for"):
        other.validate(type("B", (), {"nx": 4, "nu": 2})())


def run_cli(*argv):
    out, err = io.StringIO(), io.StringIO()
    with redirect_stdout(out), redirect_stderr(err):
        status = main(list(argv))
    return status, out.getvalue(), err.getvalue()


def test_cli_json_contract_and_bad_input():
    status, out, _ = run_cli("manipulate", "--task", "hold", "--iterations", "1", "--samples", "3", "--json")
    assert status == 0
    res = json.loads(out)
    assert res["task"] == "hold" and res["hand"] == "toy" and len(res["costs"]) == 2
    assert res["trials"] == [3, 6] and res["ilqg_cost"] == res["reference_cost"] > 0
    gi = res["goal_inference"]
    assert len(gi["posterior"]) == len(gi["candidates"]) == 3 and gi["true"] == 0
    assert abs(sum(gi["posterior"]) - 1) < 1e-6
    for argv in (
        ["--task", "juggle"],
        ["--iterations", "-2"],
        ["--iterations", "0"],
        ["--angle", "0.5"],
        ["--direction", "up"],
        ["--task", "hold", "--pose", "fist"],
        ["--samples", "0"],
        ["--hand", "robot"],
        ["--turn", "yaw+"],
        ["--task", "reorient"],
        ["--horizon", "1"],
        ["--sensor-noise", "nan"],
        ["--sensor-noise", "0"],
    ):
        status, out, err = run_cli("manipulate", *argv)
        assert status == 2 and out == "" and len(err.strip().splitlines()) == 1
