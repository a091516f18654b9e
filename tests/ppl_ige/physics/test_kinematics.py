"""Kinematics (pytorch-kinematics chain built from the MjModel) against MuJoCo itself."""

import mujoco
import numpy as np
import pytest
import torch

from ppl_ige.physics import Kinematics, build_arm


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
    s = mujoco.MjSpec()
    b = s.worldbody.add_body(name="ball")
    b.add_freejoint(name="free")
    b.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.1, 0, 0], mass=1.0)
    b.add_site(name="c")
    with pytest.raises(ValueError, match="not a hinge or slide"):
        Kinematics(s.compile(), ["c"])
