"""Reaching with the default, body-scaled costs on one arm driven four ways: torque motors,
position servos, velocity servos and general (affine) actuators, with joint friction loss,
armature, damping, limits and gravity (no gravcomp), as published robot models have them."""

import mujoco
import numpy as np
import pytest

from ppl_ige.physics import Body
from ppl_ige.planning import ILQG, ReachTask

LINKS = (0.3, 0.25)


def _arm(kind: str) -> Body:
    """A two-link arm hanging in the x-z plane (hinges about y), gravity on, driven by ``kind``."""
    s = mujoco.MjSpec()
    s.compiler.degree = False
    s.option.timestep = 0.01
    s.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST  # MuJoCo's choice for stiff servos
    s.option.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    parent = s.worldbody
    pos = [0, 0, 1.0]
    for i, length in enumerate(LINKS):
        b = parent.add_body(name=f"link{i}", pos=pos)
        b.add_joint(name=f"j{i}", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 1, 0], range=[-2.5, 2.5],
                    limited=mujoco.mjtLimited.mjLIMITED_TRUE, frictionloss=0.05, armature=0.01, damping=0.2)
        b.add_geom(type=mujoco.mjtGeom.mjGEOM_CAPSULE, fromto=[0, 0, 0, length, 0, 0], size=[0.03, 0, 0],
                   mass=1.0)
        parent, pos = b, [length, 0, 0]
    parent.add_site(name="tip", pos=[LINKS[1], 0, 0])
    for i in range(2):
        a = s.add_actuator(name=f"a{i}", target=f"j{i}", trntype=mujoco.mjtTrn.mjTRN_JOINT)
        if kind == "motor":
            a.gear[0], a.ctrllimited, a.ctrlrange = 20.0, 1, [-1, 1]
        elif kind == "position":
            a.set_to_position(kp=80.0, kv=4.0)
            a.ctrllimited, a.ctrlrange = 1, [-2.5, 2.5]
        elif kind == "velocity":
            a.set_to_velocity(kv=10.0)
            a.ctrllimited, a.ctrlrange = 1, [-4, 4]
        elif kind == "general":  # force = 15 u - 1.5 qdot
            a.gainprm[0], a.biastype, a.biasprm[:3] = 15.0, mujoco.mjtBias.mjBIAS_AFFINE, [0, 0, -1.5]
            a.ctrllimited, a.ctrlrange = 1, [-1.5, 1.5]
    model = s.compile()
    start = np.zeros(model.nq + model.nv + model.na)
    start[:2] = [-0.6, 0.9]
    return Body(model, ("tip",), start=start, horizon=100, name=f"arm_{kind}")


def _tip(body, q):
    return body.site_positions(np.concatenate([q, np.zeros(body.nv + body.na)]), "tip")[0]


@pytest.mark.parametrize("kind", ["motor", "position", "velocity", "general"])
def test_default_costs_reach_with_every_actuator_kind(kind):
    body = _arm(kind)
    assert not body.gravity_compensated
    u = body.gravity_compensation(body.start[:2])
    X = body.rollout(body.start, np.repeat(u[None], 30, 0))
    assert np.abs(X[:, :2] - body.start[:2]).max() < 2e-3, "the hold control holds the arm still"
    q0 = body.start[:2]
    targets = np.stack([_tip(body, q0 + d) for d in ([0.5, -0.4], [-0.4, 0.6], [0.3, 0.5])])
    plan = ILQG()(body, ReachTask("tip", targets))
    assert plan.reached.all(), plan.final_error
    assert plan.final_error.max() <= 0.01
