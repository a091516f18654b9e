"""Control scales read from the model, against their closed forms; gravity compensation with
control ranges narrower than one unit."""

import mujoco
import numpy as np
import pytest

from ppl_ige.physics import Body
from ppl_ige.physics.scales import control_scales


def _slider(mass=2.0, armature=0.0, **actuator):
    """One slide joint along x, no gravity, driven by one actuator (kwargs: its settings)."""
    s = mujoco.MjSpec()
    s.option.gravity = [0, 0, 0]
    b = s.worldbody.add_body(name="m")
    b.add_joint(name="x", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[1, 0, 0], armature=armature)
    b.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.05, 0, 0], mass=mass)
    s.add_actuator(name="a", target="x", trntype=mujoco.mjtTrn.mjTRN_JOINT, **actuator)
    return s.compile()


def test_the_three_rules_in_order():
    tau = 1.5
    limited = _slider(ctrllimited=1, ctrlrange=[-3.0, 1.0], gear=[7, 0, 0, 0, 0, 0])
    assert control_scales(limited, limited.qpos0, tau) == pytest.approx([2.0])  # half the range
    forced = _slider(forcelimited=1, forcerange=[-40.0, 40.0], gainprm=[4.0] + [0] * 9)
    assert control_scales(forced, forced.qpos0, tau) == pytest.approx([10.0])  # 40 / gain 4
    geared = _slider(mass=2.0, armature=0.5, gear=[10, 0, 0, 0, 0, 0])
    # inertia 2.5 kg along the slide, moment arm 10: force 2.5 * 4 / tau^2 needs a control 1/10 of it
    assert control_scales(geared, geared.qpos0, tau) == pytest.approx([2.5 * 4 / tau**2 / 10])


def test_scales_follow_the_gear():
    """Rule 3 is unit-free: ten times the gear, a tenth of the control."""
    one = _slider(gear=[1, 0, 0, 0, 0, 0])
    ten = _slider(gear=[10, 0, 0, 0, 0, 0])
    s_one, s_ten = control_scales(one, one.qpos0, 1.0)[0], control_scales(ten, ten.qpos0, 1.0)[0]
    assert s_one == pytest.approx(10 * s_ten)


def test_bad_horizon_and_unscalable_actuators():
    m = _slider()
    with pytest.raises(ValueError, match="horizon_s must be positive"):
        control_scales(m, m.qpos0, 0.0)
    dead = _slider(gear=[0, 0, 0, 0, 0, 0])
    with pytest.raises(ValueError, match="cannot scale the controls"):
        control_scales(dead, dead.qpos0, 1.0)


def test_gravity_compensation_with_a_narrow_control_range():
    """A pendulum of mass m at length l, horizontal, held by a motor of gear g whose controls
    are limited to [-0.4, 0.4]: u = m g l / gear (MuJoCo clamps probes outside the range, so a
    unit probe would find 0.4 of the gear)."""
    m_, l, gear = 1.5, 0.3, 25.0
    s = mujoco.MjSpec()
    b = s.worldbody.add_body(name="p")
    b.add_joint(name="h", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 1, 0])
    b.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.02, 0, 0], mass=m_, pos=[l, 0, 0])
    s.add_actuator(name="a", target="h", trntype=mujoco.mjtTrn.mjTRN_JOINT, ctrllimited=1,
                   ctrlrange=[-0.4, 0.4], gear=[gear, 0, 0, 0, 0, 0])
    body = Body(s.compile())
    u = body.gravity_compensation(np.zeros(1))
    assert u == pytest.approx([-m_ * 9.81 * l / gear], rel=1e-9)
    X = body.rollout(body.start, np.repeat(u[None], 50, 0))
    assert np.abs(X[:, 0]).max() < 1e-9, "the pendulum stays still"
