"""``body_from_mjcf``: a user's MJCF file as a Body, checked against MuJoCo on gymnasium's public
models (reacher: a 2-link planar arm whose ``fingertip`` is a body; pusher: a 7-joint arm)."""

import math

import mujoco
import numpy as np
import pytest
import torch

from ppl_ige.physics import body_from_mjcf
from tests.public_models import gymnasium_asset


@pytest.fixture(scope="module")
def reacher():
    return gymnasium_asset("reacher.xml")


@pytest.fixture(scope="module")
def pusher():
    return gymnasium_asset("pusher.xml")


def _saved(spec, path):
    """Write ``spec`` as MJCF to ``path`` and return the path."""
    path.write_text(spec.to_xml())
    return path


def _body_xpos(model, qpos, body):
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)
    return data.xpos[model.body(body).id].copy()


def test_reacher_fingertip_body_gets_a_site_at_its_origin(reacher):
    body = body_from_mjcf(reacher, "fingertip")
    m = body.model
    assert body.tracked_sites == ("fingertip",)
    assert m.site("fingertip").bodyid == m.body("fingertip").id
    np.testing.assert_allclose(m.site_pos[m.site("fingertip").id], 0.0)
    # links 0.1 + 0.11 m along x at qpos0, 1 cm above the ground
    p = body.kinematics.forward(torch.as_tensor(body.start[: m.nq]))[0].numpy()
    np.testing.assert_allclose(p, [0.21, 0.0, 0.01], atol=1e-9)
    assert body.nx == m.nq + m.nv + m.na and body.start.shape == (body.nx,)
    assert body.name == "reacher"


def test_site_follows_the_body_at_other_joint_angles(pusher):
    body = body_from_mjcf(pusher, "tips_arm")
    m = body.model
    rng = np.random.default_rng(0)
    for _ in range(3):
        qpos = m.qpos0.copy()
        lo, hi = m.jnt_range[:7].T
        qpos[:7] = rng.uniform(lo, hi)
        p = body.kinematics.forward(torch.as_tensor(qpos))[0].numpy()
        np.testing.assert_allclose(p, _body_xpos(m, qpos, "tips_arm"), atol=1e-8)


def test_defaults_timing_and_description(reacher):
    body = body_from_mjcf(reacher, ["fingertip"])
    assert body.frame_skip == 1 and body.dt == pytest.approx(0.01) and body.horizon == 100
    d = body.description
    assert d["mjcf"] == str(reacher) and d["sites"] == ["fingertip"] and d["start"] == {}
    assert d["frame_skip"] == 1 and d["horizon"] == 100
    assert "integrator" not in d
    assert body.model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4  # the model runs as written


def test_frame_skip_and_horizon_follow_the_timestep(reacher, tmp_path):
    spec = mujoco.MjSpec.from_file(str(reacher))
    spec.option.timestep = 0.002
    body = body_from_mjcf(_saved(spec, tmp_path / "fine.xml"), "fingertip")
    assert body.frame_skip == 5 and body.dt == pytest.approx(0.01) and body.horizon == 100
    spec.option.timestep = 0.03
    body = body_from_mjcf(_saved(spec, tmp_path / "coarse.xml"), "fingertip")
    assert body.frame_skip == 1 and body.horizon == 33
    body = body_from_mjcf(reacher, "fingertip", frame_skip=2, horizon=7, name="mine")
    assert body.frame_skip == 2 and body.horizon == 7 and body.name == "mine"


def test_start_overrides_qpos0_and_the_state_is_at_rest(reacher):
    body = body_from_mjcf(reacher, "fingertip", start={"joint0": 0.4, "joint1": -1.2})
    m = body.model
    expected = m.qpos0.copy()
    expected[[m.joint("joint0").qposadr[0], m.joint("joint1").qposadr[0]]] = [0.4, -1.2]
    np.testing.assert_allclose(body.start, np.concatenate([expected, np.zeros(m.nv)]))
    assert body.description["start"] == {"joint0": 0.4, "joint1": -1.2}
    np.testing.assert_allclose(body.start[2:4], [0.1, -0.1])       # target slides keep qpos0 (their ref)


def test_keyframe_zero_is_the_base_pose_with_its_activations(reacher, tmp_path):
    spec = mujoco.MjSpec.from_file(str(reacher))
    spec.add_actuator(name="slow", target="joint1", trntype=mujoco.mjtTrn.mjTRN_JOINT,
                      dyntype=mujoco.mjtDyn.mjDYN_INTEGRATOR, gear=[1, 0, 0, 0, 0, 0])
    spec.add_key(name="home", qpos=[0.3, 0.7, 0.05, 0.02], act=[0.25])
    spec.add_key(name="other", qpos=[1.0, 1.0, 0.0, 0.0], act=[0.9])
    path = _saved(spec, tmp_path / "keyed.xml")
    body = body_from_mjcf(path, "fingertip", start={"joint1": -0.5})
    assert body.na == 1 and body.nx == 4 + 4 + 1
    np.testing.assert_allclose(body.start, [0.3, -0.5, 0.05, 0.02, 0, 0, 0, 0, 0.25])


def test_an_existing_site_is_used_as_is(reacher, tmp_path):
    spec = mujoco.MjSpec.from_file(str(reacher))
    spec.body("body1").add_site(name="tip", pos=[0.11, 0.0, 0.0])
    body = body_from_mjcf(_saved(spec, tmp_path / "tip.xml"), "tip")
    assert body.model.nsite == 1
    p = body.kinematics.forward(torch.as_tensor(body.start[:4]))[0].numpy()
    np.testing.assert_allclose(p, [0.21, 0.0, 0.01], atol=1e-9)


def test_includes_resolve_relative_to_the_file(reacher, tmp_path, monkeypatch):
    spec = mujoco.MjSpec.from_file(str(reacher))
    folder = tmp_path / "robot"
    folder.mkdir()
    _saved(spec, folder / "arm.xml")
    (folder / "scene.xml").write_text('<mujoco><include file="arm.xml"/></mujoco>')
    monkeypatch.chdir(tmp_path)
    body = body_from_mjcf("robot/scene.xml", "fingertip")
    assert body.nu == 2 and body.name == "scene"


def test_missing_file_and_xml_that_mujoco_rejects(tmp_path):
    with pytest.raises(ValueError, match="does not exist"):
        body_from_mjcf(tmp_path / "none.xml", "tip")
    with pytest.raises(ValueError, match="is not a file"):
        body_from_mjcf(tmp_path, "tip")
    bad = tmp_path / "bad.xml"
    bad.write_text("<mujoco><worldbody><bogus/></worldbody></mujoco>")
    with pytest.raises(ValueError, match="MuJoCo rejects .*bogus") as e:
        body_from_mjcf(bad, "tip")
    assert "\n" not in str(e.value)
    unclosed = tmp_path / "unclosed.xml"
    unclosed.write_text("<mujoco><worldbody>")
    with pytest.raises(ValueError, match="MuJoCo rejects"):
        body_from_mjcf(unclosed, "tip")


def test_a_model_without_actuators(pusher, tmp_path):
    spec = mujoco.MjSpec.from_file(str(pusher))
    for a in list(spec.actuators):
        spec.delete(a)
    path = _saved(spec, tmp_path / "limp.xml")
    with pytest.raises(ValueError, match="has no actuators: add a <motor>, <position> or <general> actuator"):
        body_from_mjcf(path, "tips_arm")


def test_an_unknown_site_lists_the_sites_and_bodies(reacher, tmp_path):
    with pytest.raises(ValueError, match=r"no site or body named \['nose'\]") as e:
        body_from_mjcf(reacher, ["fingertip", "nose"])
    assert "bodies ['world', 'body0', 'body1', 'fingertip', 'target']" in str(e.value)
    spec = mujoco.MjSpec.from_file(str(reacher))
    spec.body("body1").add_site(name="tip", pos=[0.11, 0.0, 0.0])
    with pytest.raises(ValueError, match=r"its sites are \['tip'\]"):
        body_from_mjcf(_saved(spec, tmp_path / "tip.xml"), "nose")
    with pytest.raises(ValueError, match="sites must be"):
        body_from_mjcf(reacher, [])


def test_bad_start_joints(reacher, tmp_path):
    joints = "['joint0', 'joint1', 'target_x', 'target_y']"
    with pytest.raises(ValueError, match="no joint 'elbow'") as e:
        body_from_mjcf(reacher, "fingertip", start={"elbow": 1.0})
    assert f"its hinge and slide joints are {joints}" in str(e.value)
    for bad in (math.nan, math.inf):
        with pytest.raises(ValueError, match="finite"):
            body_from_mjcf(reacher, "fingertip", start={"joint0": bad})
    with pytest.raises(ValueError, match="needs a number"):
        body_from_mjcf(reacher, "fingertip", start={"joint0": "0.3"})
    spec = mujoco.MjSpec.from_file(str(reacher))
    spec.body("target").add_body(name="ball", pos=[0, 0, 0.05]).add_joint(name="swivel",
                                                                          type=mujoco.mjtJoint.mjJNT_BALL)
    spec.body("ball").add_geom(size=[0.01, 0, 0])
    with pytest.raises(ValueError, match="'swivel' is a ball joint; one number cannot set it"):
        body_from_mjcf(_saved(spec, tmp_path / "ball.xml"), "fingertip", start={"swivel": 0.1})


@pytest.mark.parametrize("key, value", [("frame_skip", 0), ("frame_skip", 1.5), ("horizon", 0),
                                        ("horizon", True), ("horizon", math.nan)])
def test_bad_timing(reacher, key, value):
    with pytest.raises(ValueError, match=f"{key} must be an integer >= 1"):
        body_from_mjcf(reacher, "fingertip", **{key: value})
