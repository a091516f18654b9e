"""Kinematics (torch forward kinematics over the MjModel's body tree) against MuJoCo itself."""

import mujoco
import numpy as np
import pytest
import torch

from ppl_ige.physics import Kinematics, build_arm
from tests.public_models import gymnasium_asset

HINGE, BALL = mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_BALL


def _mujoco_sites(model, q, sites):
    d = mujoco.MjData(model)
    P = np.empty((len(q), len(sites), 3))
    J = np.empty((len(q), len(sites), 3, model.nv))
    for i, qi in enumerate(q):
        d.qpos[:] = qi
        mujoco.mj_kinematics(model, d)
        mujoco.mj_comPos(model, d)
        for k, s in enumerate(sites):
            sid = model.site(s).id
            P[i, k] = d.site_xpos[sid]
            mujoco.mj_jacSite(model, d, J[i, k], None, sid)
    return P, J


def _odd_model():
    """Two bodies with several joints each, joint pos offsets, a ref, a slide and rotated frames."""
    s = mujoco.MjSpec()
    s.compiler.degree = False
    a = s.worldbody.add_body(name="a", pos=[0.1, 0.2, 1.0], quat=[0.9, 0.1, 0.2, 0.3])
    a.add_joint(name="j1", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 1, 0], pos=[0.05, 0, 0.02])
    a.add_joint(
        name="j2", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[1, 0.3, 0], pos=[0.0, 0.03, -0.01], ref=0.2
    )
    a.add_geom(type=mujoco.mjtGeom.mjGEOM_CAPSULE, fromto=[0, 0, 0, 0, 0, -0.3], size=[0.04, 0, 0], mass=2.0)
    a.add_site(name="mid", pos=[0.0, 0.0, -0.15])
    c = a.add_body(name="c", pos=[0, 0, -0.3], quat=[0.8, 0, 0.6, 0])
    c.add_joint(name="s1", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0, 0.5, 1], pos=[0.1, 0, 0], ref=0.05)
    c.add_joint(name="j3", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 0, 1], pos=[0.1, 0, 0])
    c.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.04, 0, 0], mass=1.0)
    c.add_site(name="tip", pos=[0.1, 0.05, -0.2], quat=[0.7, 0.7, 0, 0])
    return s.compile()


def test_arm_kinematics_match_mujoco_at_random_angles():
    body = build_arm()
    m = body.model
    rng = np.random.default_rng(0)
    q = rng.uniform(m.jnt_range[:, 0], m.jnt_range[:, 1], size=(20, m.nq))
    P, J = _mujoco_sites(m, q, body.tracked_sites)
    kin = body.kinematics
    assert kin.sites == ("hand", "wrist", "elbow")
    Pk = kin.forward(torch.tensor(q)).numpy()
    Jk = kin.jacobian(torch.tensor(q)).numpy()
    assert Pk.shape == (20, 3, 3) and Jk.shape == (20, 3, 3, 6)
    np.testing.assert_allclose(Pk, P, atol=1e-9)
    np.testing.assert_allclose(Jk, J, atol=1e-9)


def test_multi_joint_bodies_with_offsets_slides_and_refs():
    m = _odd_model()
    rng = np.random.default_rng(1)
    q = rng.uniform(-2, 2, size=(10, m.nq))
    sites = ["tip", "mid"]
    P, J = _mujoco_sites(m, q, sites)
    kin = Kinematics(m, sites)
    np.testing.assert_allclose(kin.forward(q).numpy(), P, atol=1e-9)
    np.testing.assert_allclose(kin.jacobian(q).numpy(), J, atol=1e-9)
    both = kin.forward_and_jacobian(q.reshape(2, 5, m.nq))
    np.testing.assert_allclose(both[0].numpy().reshape(P.shape), P, atol=1e-9)
    np.testing.assert_allclose(both[1].numpy().reshape(J.shape), J, atol=1e-9)


def test_batch_dimensions_and_autograd_agree_with_jacobian():
    m = _odd_model()
    kin = Kinematics(m, ["tip"])
    q = torch.tensor(np.random.default_rng(2).uniform(-1, 1, size=(2, 3, m.nq)), requires_grad=True)
    p = kin(q)
    assert p.shape == (2, 3, 1, 3)
    g = torch.autograd.grad(p[..., 0, 1].sum(), q)[0]
    np.testing.assert_allclose(g.numpy(), kin.jacobian(q.detach())[..., 0, 1, :].numpy(), atol=1e-9)


def test_bad_inputs_raise_value_errors():
    m = _odd_model()
    with pytest.raises(ValueError, match="unknown site 'nose'"):
        Kinematics(m, ["nose"])
    with pytest.raises(ValueError, match="at least one"):
        Kinematics(m, [])
    kin = Kinematics(m, ["tip"])
    with pytest.raises(ValueError, match="nq=4"):
        kin.forward(torch.zeros(3))
    ball = Kinematics(_ball_model(), ["end"])
    with pytest.raises(ValueError, match="nq=12"):
        ball.jacobian(torch.zeros(2, 10))


def _random_qpos(model, n, rng):
    """n random poses (n, nq): hinges and slides uniform in their ranges (or in [-2, 2] when
    unlimited), ball and free joints at random unit quaternions, free positions in a 1 m box."""
    q = np.tile(model.qpos0, (n, 1))
    for j in range(model.njnt):
        a, t = model.jnt_qposadr[j], model.jnt_type[j]
        if t == mujoco.mjtJoint.mjJNT_FREE:
            q[:, a:a + 3] = rng.uniform(-1, 1, (n, 3))
            a += 3
        if t in (mujoco.mjtJoint.mjJNT_FREE, BALL):
            u = rng.normal(size=(n, 4))
            q[:, a:a + 4] = u / np.linalg.norm(u, axis=1, keepdims=True)
        else:
            lo, hi = model.jnt_range[j] if model.jnt_limited[j] else (-2.0, 2.0)
            q[:, a] = rng.uniform(lo, hi, n)
    return q


def _ball_model():
    """hinge -> ball -> hinge down a chain of rotated bodies, every joint off its body's origin,
    and a second branch whose body has a hinge, a ball and a slide (MuJoCo refuses a rotation
    after a ball in its body). Joints unnamed."""
    s = mujoco.MjSpec()
    s.compiler.degree = False
    a = s.worldbody.add_body(name="a", pos=[0.1, -0.2, 1.0], quat=[0.9, 0.1, 0.2, 0.3])
    a.add_joint(type=HINGE, axis=[0, 1, 0.2], pos=[0.05, 0, 0.02], ref=0.3)
    a.add_geom(type=mujoco.mjtGeom.mjGEOM_CAPSULE, fromto=[0, 0, 0, 0, 0, -0.3], size=[0.04, 0, 0], mass=2.0)
    b = a.add_body(name="b", pos=[0, 0.05, -0.3], quat=[0.8, 0, 0.6, 0])
    b.add_joint(type=BALL, pos=[0.02, -0.03, 0.04])
    b.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.04, 0, 0], mass=1.0)
    b.add_site(name="knee", pos=[0.1, 0.0, -0.1])
    c = b.add_body(name="c", pos=[0.1, 0, -0.25], quat=[0.6, 0.0, 0.0, 0.8])
    c.add_joint(type=HINGE, axis=[1, 0, 0], pos=[0, 0.02, 0.03])
    c.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.03, 0, 0], mass=0.5)
    c.add_site(name="end", pos=[0.05, 0.1, -0.2], quat=[0.7, 0.7, 0, 0])
    d = a.add_body(name="d", pos=[0.2, 0, -0.1], quat=[0.5, 0.5, 0.5, 0.5])
    d.add_joint(type=HINGE, axis=[0, 0, 1], pos=[0.0, 0.03, -0.02])
    d.add_joint(type=BALL, pos=[0.01, 0.02, 0.0])
    d.add_joint(type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0.3, 0, 1], pos=[0.02, 0.0, 0.01], ref=0.1)
    d.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.03, 0, 0], mass=0.5)
    d.add_site(name="side", pos=[0.1, -0.05, 0.1])
    return s.compile()


def _humanoid():
    """gymnasium's humanoid (free root, hinges) with a hand site and a foot site."""
    spec = mujoco.MjSpec.from_file(str(gymnasium_asset("humanoid.xml")))
    spec.body("right_lower_arm").add_site(name="right_hand", pos=[0.18, 0.18, 0.18])
    spec.body("left_foot").add_site(name="left_toe", pos=[0.05, 0.0, -0.02])
    return spec.compile()


def _assert_matches_mujoco(model, sites, seed, n=12):
    q = _random_qpos(model, n, np.random.default_rng(seed))
    P, J = _mujoco_sites(model, q, sites)
    kin = Kinematics(model, sites)
    assert (kin.nq, kin.nv) == (model.nq, model.nv)
    Pk, Jk = kin.forward_and_jacobian(torch.tensor(q))
    assert Pk.shape == (n, len(sites), 3) and Jk.shape == (n, len(sites), 3, model.nv)
    np.testing.assert_allclose(Pk.numpy(), P, atol=1e-9)
    np.testing.assert_allclose(Jk.numpy(), J, atol=1e-9)
    np.testing.assert_allclose(kin.forward(q).numpy(), P, atol=1e-9)
    np.testing.assert_allclose(kin.jacobian(q).numpy(), J, atol=1e-9)
    return kin, q


def test_ball_joints_between_hinges_match_mujoco():
    m = _ball_model()
    assert (m.nq, m.nv) == (12, 10)
    _assert_matches_mujoco(m, ["end", "knee", "side"], seed=3)


def test_humanoid_with_free_root_matches_mujoco():
    m = _humanoid()
    assert m.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE and (m.nq, m.nv) == (24, 23)
    kin, q = _assert_matches_mujoco(m, ["right_hand", "left_toe"], seed=4)
    d = mujoco.MjData(m)
    T = kin.transforms(q)
    assert T.shape == (len(q), m.nbody, 4, 4)
    for i in range(len(q)):
        d.qpos[:] = q[i]
        mujoco.mj_kinematics(m, d)
        np.testing.assert_allclose(T[i, :, :3, 3].numpy(), d.xpos, atol=1e-9)
        np.testing.assert_allclose(T[i, :, :3, :3].numpy().reshape(m.nbody, 9), d.xmat, atol=1e-9)


def test_free_root_with_a_ball_child_matches_mujoco():
    """A free body ignores its body pos/quat (qpos sets its pose); a ball below it."""
    s = mujoco.MjSpec()
    root = s.worldbody.add_body(name="root", pos=[0.3, 0.1, 0.5], quat=[0.8, 0.6, 0, 0])
    root.add_freejoint()
    root.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.1, 0.05, 0.02], mass=1.0)
    root.add_site(name="corner", pos=[0.1, 0.05, 0.02])
    arm = root.add_body(name="arm", pos=[0.1, 0, 0], quat=[0.9, 0, 0.3, 0.1])
    arm.add_joint(type=BALL, pos=[-0.02, 0, 0.01])
    arm.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.03, 0, 0], mass=0.3)
    arm.add_site(name="tip", pos=[0.2, 0.0, -0.05])
    _assert_matches_mujoco(s.compile(), ["tip", "corner"], seed=5)


def test_mujoco_allows_free_joints_only_on_top_level_bodies():
    """Kinematics relies on this: a free body's pose comes from qpos alone."""
    s = mujoco.MjSpec()
    a = s.worldbody.add_body(name="a")
    a.add_joint(type=HINGE)
    a.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.1, 0, 0], mass=1.0)
    b = a.add_body(name="b", pos=[0, 0, 0.3])
    b.add_freejoint()
    b.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.1, 0, 0], mass=1.0)
    with pytest.raises(ValueError, match="free joint can only be used on top level"):
        s.compile()


@pytest.mark.parametrize("model, sites", [(_ball_model, ["end", "side"]), (_humanoid, ["right_hand"])])
def test_quaternions_need_not_be_normalized(model, sites):
    m = model()
    kin = Kinematics(m, sites)
    rng = np.random.default_rng(6)
    q = _random_qpos(m, 8, rng)
    scaled = q.copy()
    for j in np.flatnonzero(np.isin(m.jnt_type, [BALL, mujoco.mjtJoint.mjJNT_FREE])):
        a = m.jnt_qposadr[j] + (3 if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE else 0)
        scaled[:, a:a + 4] *= rng.uniform(0.2, 5.0, (len(q), 1))
    P, J = kin.forward_and_jacobian(q)
    Ps, Js = kin.forward_and_jacobian(scaled)
    np.testing.assert_allclose(Ps.numpy(), P.numpy(), atol=1e-12)
    np.testing.assert_allclose(Js.numpy(), J.numpy(), atol=1e-12)
    np.testing.assert_allclose(Ps.numpy(), _mujoco_sites(m, scaled, sites)[0], atol=1e-9)


def test_ball_jacobian_is_the_derivative_along_mujocos_tangent():
    """Away from later rotations in the body, column k of a ball's block is d p / d ω_k with
    the quaternion moved as ``mj_integratePos`` does (ω in the body's frame)."""
    m = _ball_model()
    kin = Kinematics(m, ["end"])
    q = _random_qpos(m, 1, np.random.default_rng(7))[0]
    J = kin.jacobian(q).numpy()[0]
    eps, dof = 1e-6, m.jnt_dofadr[1]
    for k in range(3):
        v = np.zeros(m.nv)
        v[dof + k] = 1.0
        qp, qm = q.copy(), q.copy()
        mujoco.mj_integratePos(m, qp, v, eps)
        mujoco.mj_integratePos(m, qm, v, -eps)
        dp = (kin.forward(qp) - kin.forward(qm)).numpy()[0] / (2 * eps)
        np.testing.assert_allclose(J[:, dof + k], dp, atol=1e-7)


def test_autograd_through_ball_quaternions_agrees_with_jacobian():
    """d p / d qpos by autograd, along MuJoCo's tangent ``du = u ⊗ (0, e_k) / 2`` of a ball's
    quaternion u, gives the Jacobian's column for ω_k."""
    m = _ball_model()
    kin = Kinematics(m, ["end", "side"])
    q = torch.tensor(_random_qpos(m, 1, np.random.default_rng(8))[0])
    Jq = torch.autograd.functional.jacobian(kin.forward, q).numpy()  # (S, 3, nq)
    J = kin.jacobian(q).numpy()
    for j in np.flatnonzero(m.jnt_type == BALL):
        qa, da = m.jnt_qposadr[j], m.jnt_dofadr[j]
        for k in range(3):
            du = np.empty(4)
            mujoco.mju_mulQuat(du, q[qa:qa + 4].numpy(), np.r_[0.0, 0.5 * np.eye(3)[k]])
            np.testing.assert_allclose(Jq[..., qa:qa + 4] @ du, J[..., da + k], atol=1e-9)


def test_a_zero_quaternion_is_the_identity_as_in_mujoco():
    m = _ball_model()
    q = _random_qpos(m, 2, np.random.default_rng(9))
    q[0, m.jnt_qposadr[1]:m.jnt_qposadr[1] + 4] = 0.0
    P, J = _mujoco_sites(m, q, ["end"])
    Pk, Jk = Kinematics(m, ["end"]).forward_and_jacobian(q)
    np.testing.assert_allclose(Pk.numpy(), P, atol=1e-9)
    np.testing.assert_allclose(Jk.numpy(), J, atol=1e-9)
