"""State differences and sums in the tangent space against MuJoCo's mj_differentiatePos and
mj_integratePos, on a public model with a free root (gymnasium's humanoid) and a ball joint."""

import mujoco
import numpy as np
import pytest

from ppl_ige.physics import Body
from tests.public_models import gymnasium_asset


def _ball_chain():
    """A hinge, then a ball joint, then a slide: every kind of joint but free, out of order."""
    s = mujoco.MjSpec()
    a = s.worldbody.add_body(name="a", pos=[0, 0, 1])
    a.add_joint(name="h", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 1, 0])
    a.add_geom(type=mujoco.mjtGeom.mjGEOM_CAPSULE, fromto=[0, 0, 0, 0, 0, -0.3], size=[0.03, 0, 0], mass=1)
    b = a.add_body(name="b", pos=[0, 0, -0.3])
    b.add_joint(name="ball", type=mujoco.mjtJoint.mjJNT_BALL)
    b.add_geom(type=mujoco.mjtGeom.mjGEOM_CAPSULE, fromto=[0, 0, 0, 0, 0, -0.3], size=[0.03, 0, 0], mass=1)
    c = b.add_body(name="c", pos=[0, 0, -0.3])
    c.add_joint(name="s", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[1, 0, 0])
    c.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.05, 0, 0], mass=1)
    c.add_site(name="tip")
    return s.compile()


def _models():
    humanoid = mujoco.MjModel.from_xml_path(str(gymnasium_asset("humanoid.xml")))
    return {"humanoid": humanoid, "ball_chain": _ball_chain()}


@pytest.mark.parametrize("name", ["humanoid", "ball_chain"])
def test_difference_and_integration_match_mujoco(name):
    model = _models()[name]
    body = Body(model)
    assert (body.nx, body.ndx) == (model.nq + model.nv + model.na, 2 * model.nv + model.na)
    rng = np.random.default_rng(2)
    x0 = np.concatenate([body.random_poses(5, seed=1), rng.standard_normal((5, model.nv))], 1)
    x1 = np.concatenate([body.random_poses(5, seed=3), rng.standard_normal((5, model.nv))], 1)
    dx = body.state_difference(x1, x0)
    for i in range(5):
        expect = np.zeros(model.nv)
        mujoco.mj_differentiatePos(model, expect, 1.0, x0[i, : model.nq], x1[i, : model.nq])
        np.testing.assert_allclose(dx[i, : model.nv], expect, atol=1e-10)
        np.testing.assert_allclose(dx[i, model.nv :], x1[i, model.nq :] - x0[i, model.nq :], atol=1e-12)
    step = 0.3 * np.random.default_rng(5).standard_normal((5, body.ndx))
    moved = body.state_integrate(x0, step)
    for i in range(5):
        q = x0[i, : model.nq].copy()
        mujoco.mj_integratePos(model, q, step[i, : model.nv], 1.0)
        np.testing.assert_allclose(moved[i, : model.nq], q, atol=1e-10)
    np.testing.assert_allclose(body.state_difference(moved, x0), step, atol=1e-9)


def test_hinge_and_slide_bodies_keep_plain_arithmetic():
    s = mujoco.MjSpec()
    b = s.worldbody.add_body(name="b")
    b.add_joint(name="x", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[1, 0, 0])
    b.add_joint(name="r", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 0, 1])
    b.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.1, 0, 0], mass=1.0)
    body = Body(s.compile())
    x0, x1 = np.array([0.1, 5.0, 0.2, 0.3]), np.array([0.4, -2.0, 0.0, 1.0])
    assert body.euclidean and body.ndx == body.nx == 4
    np.testing.assert_array_equal(body.state_difference(x1, x0), x1 - x0)
    np.testing.assert_array_equal(body.state_integrate(x0, x1), x0 + x1)


def test_bad_shapes_are_named():
    body = Body(_ball_chain())
    assert (body.nx, body.ndx) == (11, 10)  # qpos: 1 + 4 + 1, qvel: 1 + 3 + 1
    with pytest.raises(ValueError, match="last dimension 11"):
        body.state_difference(np.zeros(10), body.start)
    with pytest.raises(ValueError, match="last dimension 10"):
        body.state_integrate(body.start, np.zeros(11))
