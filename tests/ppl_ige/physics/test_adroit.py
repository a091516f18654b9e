"""The ADROIT hand from gymnasium-robotics' assets (issue 17's first step): the scene compiles on
mujoco 4 with the sizes the issue measured, starts at rest, and its servos hold the start pose.

The references are MuJoCo's own: the model's sizes, ``mj_step`` with the servos at their rest
targets, and ``mj_kinematics``' site positions.
"""

import importlib.util

import mujoco
import numpy as np
import pytest

from ppl_ige.physics import adroit
from ppl_ige.physics.adroit import FINGERTIP_SITES, AdroitBody, adroit_mjcf, build_adroit


@pytest.fixture(scope="module")
def pen():
    return build_adroit("pen", horizon=20)


def test_the_pen_scene_has_the_hand_and_the_pen(pen):
    assert isinstance(pen, AdroitBody) and pen.scene == "pen"
    assert (pen.nq, pen.nv, pen.nu, pen.nx) == (30, 30, 24, 60)
    assert pen.dt == pytest.approx(0.01)                                   # 5 steps of 2 ms
    assert pen.tracked_sites == (*FINGERTIP_SITES, "object_top", "object_bottom")
    lo, hi = pen.model.actuator_ctrlrange.T
    assert np.all(pen.u_rest >= lo) and np.all(pen.u_rest <= hi)


def test_the_servos_hold_the_start_pose(pen):
    m = pen.model
    d = mujoco.MjData(m)
    d.qpos[:] = pen.start[: pen.nq]
    d.ctrl[:] = pen.u_rest
    hand = np.array([m.jnt_qposadr[m.actuator_trnid[a, 0]] for a in range(m.nu)])
    for _ in range(100):                                                    # 0.2 s
        mujoco.mj_step(m, d)
    assert np.abs(d.qpos[hand] - pen.start[hand]).max() < 0.006             # measured 4.2e-3 rad
    assert np.abs(d.qvel[hand]).max() < 0.03                                # measured 0.022 rad/s


def test_the_kinematic_chain_is_mujocos_on_random_poses(pen):
    """The torch chain built from the compiled model (``Kinematics``, what the observer's EKF
    differentiates) against ``mj_kinematics`` on 20 random poses within the joints' ranges."""
    import torch

    m = pen.model
    d = mujoco.MjData(m)
    rng = np.random.default_rng(0)
    lo, hi = m.jnt_range.T
    ids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, s) for s in pen.tracked_sites]
    for _ in range(20):
        q = np.where(m.jnt_limited.astype(bool), rng.uniform(lo, hi), rng.uniform(-0.5, 0.5, m.njnt))
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        got = pen.kinematics.forward(torch.as_tensor(q)).reshape(-1, 3).numpy()
        np.testing.assert_allclose(got, d.site_xpos[ids], atol=1e-9)


def test_bad_scenes_and_a_missing_package(monkeypatch):
    with pytest.raises(ValueError, match="unknown scene 'glove'"):
        adroit_mjcf("glove")
    assert adroit_mjcf("relocate").name == "adroit_relocate.xml"
    monkeypatch.setattr(importlib.util, "find_spec", lambda name: None)
    with pytest.raises(ModuleNotFoundError, match=r"pip install 'ppl-ige\[adroit\]'"):
        adroit.adroit_mjcf("pen")
