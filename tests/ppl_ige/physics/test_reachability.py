"""Reachability by bounded IK, checked against closed forms for planar arms, a pendulum and bounds."""

import mujoco
import numpy as np
import pytest

from ppl_ige.physics.arm import ArmDescription, build_arm
from ppl_ige.physics.reachability import Reachability, _SiteIK, actuated_dofs, reachability
from tests.public_models import gymnasium_asset

REACHER_L1, REACHER_L2 = 0.1, 0.11  # body0 -> body1 -> fingertip, gymnasium's reacher.xml
REACHER_JOINT1_LIMIT = 3.0  # joint1's range is [-3, 3] rad


def _site_pos(model, qpos, site):
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)
    return data.site(site).xpos.copy()


def _check_poses(model, result, targets, site, qpos0):
    """The returned poses put the site at the returned distance, respect hinge/slide limits and
    leave unactuated coordinates at qpos0."""
    dofs = actuated_dofs(model, qpos0)
    moved = {int(model.dof_jntid[d]) for d in dofs}
    for q, t, d in zip(result.qpos, targets, result.distance):
        assert np.linalg.norm(_site_pos(model, q, site) - t) == pytest.approx(d, abs=1e-9)
        for j in range(model.njnt):
            adr = model.jnt_qposadr[j]
            if j not in moved:
                assert q[adr] == qpos0[adr]
            elif model.jnt_limited[j] and model.jnt_type[j] in (mujoco.mjtJoint.mjJNT_HINGE,
                                                                 mujoco.mjtJoint.mjJNT_SLIDE):
                lo, hi = model.jnt_range[j]
                assert lo - 1e-12 <= q[adr] <= hi + 1e-12


@pytest.fixture(scope="module")
def reacher():
    spec = mujoco.MjSpec.from_file(str(gymnasium_asset("reacher.xml")))
    spec.body("fingertip").add_site(name="tip")
    model = spec.compile()
    height = _site_pos(model, model.qpos0, "tip")[2]
    return model, height


def _planar(radius, angle, z):
    return np.array([radius * np.cos(angle), radius * np.sin(angle), z])


def test_reacher_in_plane_target_is_reachable(reacher):
    model, z = reacher
    targets = np.array([_planar(0.15, 1.0, z), _planar(0.2, -2.5, z), _planar(0.05, 0.3, z)])
    r = reachability(model, "tip", targets)
    assert isinstance(r, Reachability)
    assert r.distance.shape == (3,) and r.qpos.shape == (3, model.nq)
    assert r.reachable.all() and (r.distance <= 0.001).all()
    _check_poses(model, r, targets, "tip", model.qpos0)  # includes: the target slides did not move


def test_reacher_beyond_span_is_out_of_reach_by_the_gap(reacher):
    model, z = reacher
    r = reachability(model, "tip", _planar(0.30, 2.0, z))
    assert not r.reachable[0]
    assert r.distance[0] == pytest.approx(0.30 - (REACHER_L1 + REACHER_L2), abs=1e-4)


def test_reacher_is_planar(reacher):
    model, z = reacher
    r = reachability(model, "tip", _planar(0.15, -0.7, z + 0.05))
    assert not r.reachable[0]
    assert r.distance[0] == pytest.approx(0.05, abs=1e-4)


def test_reacher_elbow_limit_keeps_the_tip_off_the_base(reacher):
    """joint1 in [-3, 3] rad: the tip is at least sqrt(l1^2 + l2^2 + 2 l1 l2 cos 3) from the base
    axis (0.0179 m, vs l2 - l1 = 0.01 m without the limit)."""
    model, z = reacher
    l1, l2 = REACHER_L1, REACHER_L2
    r_min = np.sqrt(l1**2 + l2**2 + 2 * l1 * l2 * np.cos(REACHER_JOINT1_LIMIT))
    target = _planar(0.005, 0.4, z)
    r = reachability(model, "tip", target)
    assert r.distance[0] == pytest.approx(r_min - 0.005, abs=1e-4)
    assert not r.reachable[0]  # 0.0129 m > the 0.01 m tolerance
    assert r.reachable[0] == (r_min - 0.005 <= 0.01)
    assert reachability(model, "tip", target, tolerance=0.02).reachable[0]
    assert reachability(model, "tip", _planar(r_min + 0.002, 0.4, z)).reachable[0]


def test_restarts_escape_the_start_poses_saddle(reacher):
    """From the straight start pose a target straight behind the base is a saddle (zero
    gradient): the first solve stays there, a restart finds the gap 0.30 - 0.21."""
    model, z = reacher
    target = np.array([-0.30, 0.0, z])
    stuck = reachability(model, "tip", target, restarts=0)
    assert stuck.distance[0] == pytest.approx(0.30 + REACHER_L1 + REACHER_L2, abs=1e-6)
    found = reachability(model, "tip", target)
    assert found.distance[0] == pytest.approx(0.30 - REACHER_L1 - REACHER_L2, abs=1e-4)
    again = reachability(model, "tip", target)
    np.testing.assert_array_equal(again.qpos, found.qpos)  # seeded


@pytest.fixture(scope="module")
def arm():
    body = build_arm()
    return body.model, np.asarray(body.start[: body.model.nq], dtype=float)


def test_builtin_arm_reaches_the_scene_targets(arm):
    from models.reaching.scene import ReachingScene

    model, qpos0 = arm
    targets = ReachingScene.default().targets
    r = reachability(model, "hand", targets, qpos0)
    assert r.reachable.all(), r.distance
    _check_poses(model, r, targets, "hand", qpos0)


def test_builtin_arm_far_target_is_out_of_reach_by_the_gap(arm):
    """The palm is never farther from the shoulder than upper arm + forearm + palm (the arm's
    span), so a target D from the shoulder is at least D - span away; pointing the straight arm
    at a target along a pose within the limits attains the bound."""
    model, qpos0 = arm
    desc = ArmDescription()
    span = desc.upper_arm_length + desc.forearm_length + desc.palm
    shoulder = np.array(desc.shoulder)
    straight = np.array([1.2, 0.3, 0.0, 0.0, 0.0, 0.0])  # within every joint's range
    direction = _site_pos(model, straight, "hand") - shoulder
    assert np.linalg.norm(direction) == pytest.approx(span)
    target = shoulder + 2.0 * direction / np.linalg.norm(direction)
    r = reachability(model, "hand", target, qpos0)
    assert not r.reachable[0]
    assert 2.0 - span - 1e-9 <= r.distance[0] <= 2.0 - span + 1e-4

    behind = shoulder + np.array([-2.0, 0.3, 0.5])  # past the limits for a straight arm
    r = reachability(model, "hand", behind, qpos0)
    lower = np.linalg.norm(behind - shoulder) - span
    assert lower - 1e-9 <= r.distance[0] <= np.linalg.norm(_site_pos(model, qpos0, "hand") - behind)
    _check_poses(model, r, behind[None], "hand", qpos0)


def _two_link(l1=0.3, l2=0.2, shoulder_range=None, elbow_range=None, transmission="joint"):
    """A planar 2-hinge arm about z at the origin: links l1, l2, site "tip" at the end."""
    spec = mujoco.MjSpec()
    spec.compiler.degree = False
    upper = spec.worldbody.add_body(name="upper")
    fore = upper.add_body(name="fore", pos=[l1, 0, 0])
    links = ((upper, "shoulder", l1, shoulder_range), (fore, "elbow", l2, elbow_range))
    for body, name, length, rng in links:
        j = body.add_joint(name=name, type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 0, 1])
        if rng is not None:
            j.range, j.limited = list(rng), mujoco.mjtLimited.mjLIMITED_TRUE
        else:
            j.limited = mujoco.mjtLimited.mjLIMITED_FALSE
        body.add_geom(type=mujoco.mjtGeom.mjGEOM_CAPSULE, fromto=[0, 0, 0, length, 0, 0], size=[0.02, 0, 0])
    fore.add_site(name="tip", pos=[l2, 0, 0])
    if transmission == "joint":
        for name in ("shoulder", "elbow"):
            spec.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
    elif transmission == "tendon":
        tendon = spec.add_tendon(name="coupled")
        tendon.wrap_joint("shoulder", 1.0)
        tendon.wrap_joint("elbow", -0.5)
        spec.add_actuator(name="t", target="coupled", trntype=mujoco.mjtTrn.mjTRN_TENDON)
    elif transmission == "site":
        spec.add_actuator(name="s", target="tip", trntype=mujoco.mjtTrn.mjTRN_SITE, gear=[0, 1, 0, 0, 0, 0])
    return spec.compile()


def test_shoulder_limit_puts_a_target_out_of_reach():
    """Shoulder in [-0.5, 0.5], elbow free: the reachable set is the circles of radius l2 about
    l1 (cos a, sin a), |a| <= 0.5; a fully stretched target at angle 1.2 is
    sqrt(R^2 + l1^2 - 2 R l1 cos 0.7) - l2 from the nearest."""
    l1, l2, R, angle = 0.3, 0.2, 0.5, 1.2
    target = _planar(R, angle, 0.0)
    assert reachability(_two_link(l1, l2), "tip", target).reachable[0]
    model = _two_link(l1, l2, shoulder_range=(-0.5, 0.5))
    r = reachability(model, "tip", target)
    expected = np.sqrt(R**2 + l1**2 - 2 * R * l1 * np.cos(angle - 0.5)) - l2
    assert not r.reachable[0]
    assert r.distance[0] == pytest.approx(expected, abs=1e-4)
    assert r.qpos[0, 0] == pytest.approx(0.5)
    _check_poses(model, r, target[None], "tip", model.qpos0)


def test_elbow_limit_leaves_a_hole_around_the_base():
    """Elbow in [0, 1] rad: the tip stays at least sqrt(l1^2 + l2^2 + 2 l1 l2 cos 1) from the base."""
    l1, l2 = 0.3, 0.2
    target = _planar(0.2, -2.0, 0.0)
    assert reachability(_two_link(l1, l2), "tip", target).reachable[0]
    model = _two_link(l1, l2, elbow_range=(0.0, 1.0))
    r = reachability(model, "tip", target)
    r_min = np.sqrt(l1**2 + l2**2 + 2 * l1 * l2 * np.cos(1.0))
    assert r.distance[0] == pytest.approx(r_min - 0.2, abs=1e-4)
    _check_poses(model, r, target[None], "tip", model.qpos0)


def test_builtin_arm_narrowed_elbow_range():
    """With the elbow held within [0, 0.3] rad the palm cannot come within
    sqrt(u^2 + f^2 + 2 u f cos 0.3) - palm of the shoulder (u, f: upper arm, forearm)."""
    desc = ArmDescription()
    ranges = list(desc.joint_ranges)
    ranges[3] = (0.0, 0.3)
    start = list(desc.start_qpos)
    start[3] = 0.2
    model = build_arm(ArmDescription(joint_ranges=tuple(ranges), start_qpos=tuple(start))).model
    qpos0 = np.asarray(start, dtype=float)
    u, f = desc.upper_arm_length, desc.forearm_length
    wrist_min = np.sqrt(u**2 + f**2 + 2 * u * f * np.cos(0.3))
    shoulder = np.array(desc.shoulder)
    target = shoulder + np.array([0.25, 0.0, -0.1])  # reachable by the normal arm
    assert reachability(build_arm().model, "hand", target, qpos0).reachable[0]
    r = reachability(model, "hand", target, qpos0)
    assert not r.reachable[0]
    assert r.distance[0] >= wrist_min - desc.palm - np.linalg.norm(target - shoulder) - 1e-9
    _check_poses(model, r, target[None], "hand", qpos0)


def _pendulum(kind, length=0.4):
    spec = mujoco.MjSpec()
    spec.compiler.degree = False
    bob = spec.worldbody.add_body(name="bob", pos=[0, 0, 1])
    if kind == "ball":
        j = bob.add_joint(name="j", type=mujoco.mjtJoint.mjJNT_BALL)
        j.range, j.limited = [0, 0.5], mujoco.mjtLimited.mjLIMITED_TRUE
        gear = [1, 1, 1, 0, 0, 0]
    else:
        bob.add_freejoint(name="j")
        gear = [1] * 6
    bob.add_geom(type=mujoco.mjtGeom.mjGEOM_CAPSULE, fromto=[0, 0, 0, 0, 0, -length], size=[0.02, 0, 0])
    bob.add_site(name="tip", pos=[0, 0, -length])
    spec.add_actuator(name="m", target="j", trntype=mujoco.mjtTrn.mjTRN_JOINT, gear=gear)
    return spec.compile()


def test_ball_joint_reaches_its_sphere_and_ignores_its_limit():
    model = _pendulum("ball")
    pivot = np.array([0, 0, 1.0])
    direction = np.array([1.0, 1.0, 0.3]) / np.linalg.norm([1.0, 1.0, 0.3])  # ~1.3 rad from hanging
    r = reachability(model, "tip", [pivot + 1.0 * direction, pivot + 0.4 * direction])
    assert r.distance[0] == pytest.approx(0.6, abs=1e-4)
    assert r.distance[1] <= 0.001  # past the ball's 0.5 rad limit: ball limits are ignored


@pytest.mark.parametrize("kind", ["ball", "free"])
def test_tangent_space_jacobian_matches_finite_differences(kind):
    model = _pendulum(kind)
    qpos0 = model.qpos0.copy()
    qpos0[-4:] = np.array([0.9, 0.1, -0.3, 0.2]) / np.linalg.norm([0.9, 0.1, -0.3, 0.2])
    dofs = actuated_dofs(model, qpos0)
    problem = _SiteIK(model, 0, dofs, qpos0)
    problem.reset(np.zeros(3), 0.0)
    rng = np.random.default_rng(3)
    for _ in range(3):
        x = 1.2 * rng.normal(size=len(dofs))
        J = problem.jacobian(x).copy()
        h = 1e-6
        steps = h * np.eye(len(dofs))
        numeric = np.stack([(problem.residual(x + e) - problem.residual(x - e)) / (2 * h) for e in steps], 1)
        np.testing.assert_allclose(J, numeric, atol=1e-8)


def test_actuated_dofs(reacher):
    model, _ = reacher
    np.testing.assert_array_equal(actuated_dofs(model), [0, 1])  # not the target's two slides
    for transmission in ("tendon", "site"):
        two_link = _two_link(transmission=transmission)
        np.testing.assert_array_equal(actuated_dofs(two_link), [0, 1])
        assert reachability(two_link, "tip", _planar(0.35, 0.8, 0.0)).reachable[0]
    np.testing.assert_array_equal(actuated_dofs(_pendulum("free")), np.arange(6))


def test_bad_input(reacher):
    model, z = reacher
    target = _planar(0.15, 0.0, z)
    with pytest.raises(ValueError, match="unknown site 'hand'.*'tip'"):
        reachability(model, "hand", target)
    for bad in (np.zeros((2, 2)), np.zeros((2, 3, 3)), [0.1, 0.2], [[np.nan, 0, 0]], [[np.inf, 0, 0]], "abc"):
        with pytest.raises(ValueError, match="targets"):
            reachability(model, "tip", bad)
    with pytest.raises(ValueError, match="qpos0"):
        reachability(model, "tip", target, np.zeros(model.nq + 1))
    with pytest.raises(ValueError, match="tolerance"):
        reachability(model, "tip", target, tolerance=0.0)
    with pytest.raises(ValueError, match="restarts"):
        reachability(model, "tip", target, restarts=-1)
    spec = mujoco.MjSpec.from_file(str(gymnasium_asset("reacher.xml")))
    spec.body("fingertip").add_site(name="tip")
    for actuator in list(spec.actuators):
        spec.delete(actuator)
    with pytest.raises(ValueError, match="no actuators"):
        reachability(spec.compile(), "tip", target)


def test_single_target_and_empty_batch(reacher):
    model, z = reacher
    r = reachability(model, "tip", _planar(0.15, 0.0, z))
    assert r.distance.shape == (1,) and r.qpos.shape == (1, model.nq) and r.reachable.shape == (1,)
    empty = reachability(model, "tip", np.zeros((0, 3)))
    assert empty.distance.shape == (0,) and empty.qpos.shape == (0, model.nq)
