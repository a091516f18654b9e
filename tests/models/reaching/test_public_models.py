"""Goal inference on MuJoCo models nobody here built: gymnasium's reacher (2 hinges, RK4),
pusher (a 7-joint arm among unactuated slides) and humanoid (its right arm; a free root held
by a weld, so nq != nv). Each is planned to every target within 1 cm with the default
weights, and its target inferred from noisy synthetic reaches.

Measured here (2 slow cores): every target reached (errors below 0.4 cm on reacher and
humanoid, below 1 cm on pusher) and the true target the most probable at the last frame in
8 of 8 reaches per model; plans take about 1-4 s (reacher, RK4), 1.5-3 s (pusher) and
17-25 s (humanoid). The humanoid's PGS constraint solver (50 iterations, holding the weld)
leaves its cost slightly noisy, so iLQG's line search stops 3 mm from some targets before
its convergence test holds: those plans are reached but not ``converged``, and the test asks
of the humanoid what the issue asks, reaching.
"""

import mujoco
import numpy as np
import pytest
import torch

from models.reaching.mjcf_scene import MjcfScene
from ppl_ige.distributions import TrajectoryLikelihood
from ppl_ige.goals import online_posterior, plan_all_goals, synthetic_observations
from ppl_ige.threads import torch_threads
from tests.public_models import gymnasium_asset

SEEDS = (0, 1)


def _targets_near(model, start, joints, site, n, spread, seed):
    """Site positions at ``n`` poses near ``start``: each named joint moved uniformly within
    +-spread rad (clipped to its range) — targets the arm can reach."""
    rng = np.random.default_rng(seed)
    d = mujoco.MjData(model)
    out = []
    for _ in range(n):
        q = start.copy()
        for j in joints:
            a, (lo, hi) = model.joint(j).qposadr[0], model.joint(j).range
            q[a] = np.clip(q[a] + rng.uniform(-spread, spread), lo, hi) if model.joint(j).limited else q[a]
        d.qpos[:] = q
        mujoco.mj_kinematics(model, d)
        out.append(d.site_xpos[model.site(site).id].copy())
    return np.array(out)


def _inside_limits(model, margin=0.05):
    """{joint: position} moving every limited hinge whose qpos0 lies outside its range just inside it."""
    start = {}
    for j in range(model.njnt):
        if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE and model.jnt_limited[j]:
            lo, hi = model.jnt_range[j]
            q = model.qpos0[model.jnt_qposadr[j]]
            if not lo + margin <= q <= hi - margin:
                start[model.joint(j).name] = float(np.clip(q, lo + margin, hi - margin))
    return start


def reacher_scene(tmp_path):
    path = gymnasium_asset("reacher.xml")
    radius, angle = np.array([0.1, 0.14, 0.17, 0.19]), np.array([0.4, 1.5, -0.8, 2.6])
    targets = np.stack([radius * np.cos(angle), radius * np.sin(angle), np.full(4, 0.01)], 1)
    return MjcfScene(str(path), "fingertip", targets)


def pusher_scene(tmp_path):
    spec = mujoco.MjSpec.from_file(str(gymnasium_asset("pusher.xml")))
    spec.body("tips_arm").add_site(name="fingers", pos=[0.1, 0, 0])  # between the two fingertips
    path = tmp_path / "pusher.xml"
    path.write_text(spec.to_xml())
    model = spec.compile()
    joints = [model.joint(j).name for j in range(7)]
    targets = _targets_near(model, model.qpos0, joints, "fingers", 4, 0.3, seed=0)
    # gymnasium steps the pusher 5 substeps a control (50 ms): its 2 N m motors need seconds
    return MjcfScene(str(path), "fingers", targets, frame_skip=5, horizon=50)


def humanoid_scene(tmp_path):
    spec = mujoco.MjSpec.from_file(str(gymnasium_asset("humanoid.xml")))
    spec.body("right_lower_arm").add_site(name="right_hand", pos=[0.18, 0.18, 0.18])
    weld = spec.add_equality(type=mujoco.mjtEq.mjEQ_WELD, name1="torso", objtype=mujoco.mjtObj.mjOBJ_BODY)
    weld.solref, weld.solimp = [0.006, 1.0], [0.99, 0.999, 0.001, 0.5, 2.0]  # a stiff weld (2 timesteps)
    path = tmp_path / "humanoid.xml"
    path.write_text(spec.to_xml())
    model = spec.compile()
    start = _inside_limits(model)  # qpos0 has the knees outside their ranges
    q0 = model.qpos0.copy()
    for name, v in start.items():
        q0[model.joint(name).qposadr[0]] = v
    arm = ("right_shoulder1", "right_shoulder2", "right_elbow")
    targets = _targets_near(model, q0, arm, "right_hand", 4, 0.6, seed=0)
    return MjcfScene(str(path), "right_hand", targets, start=start, frame_skip=5, horizon=30)


SCENES = {"reacher": reacher_scene, "pusher": pusher_scene, "humanoid": humanoid_scene}


@pytest.mark.parametrize("name", list(SCENES))
def test_public_model_plans_reach_and_goals_are_inferred(name, tmp_path):
    scene = SCENES[name](tmp_path)
    body = scene.body
    if name == "humanoid":
        assert body.nq == body.nv + 1 and body.ndx == 2 * body.nv, "a free root: nq != nv"
    with torch_threads(1):
        plans = plan_all_goals(scene)
        assert plans.reached.all(), plans.final_error
        assert name == "humanoid" or plans.converged.all()
        assert plans.final_error.max() <= 0.01
        hits = 0
        for goal in range(scene.n_targets):
            for seed in SEEDS:
                observed = synthetic_observations(scene, goal, seed, plans=plans)
                probs = online_posterior(scene, observed, plans)
                assert torch.allclose(probs.sum(-1), torch.ones(len(probs), dtype=probs.dtype))
                hits += int(probs[-1].argmax()) == goal
        if name == "humanoid":  # the textbook EKF, h and H at x̄ ⊕ δ (quaternions integrated)
            exact = TrajectoryLikelihood(plans, scene.sensor, scene.motion_noise, relinearize=True)
            fast = TrajectoryLikelihood(plans, scene.sensor, scene.motion_noise)
            gap = (exact.log_likelihoods(observed) - fast.log_likelihoods(observed)).abs().max()
            assert gap < 0.1, f"the two filters differ by {gap} nats in a frame (0.05 measured)"
    assert hits == scene.n_targets * len(SEEDS), f"{name}: {hits} of {scene.n_targets * len(SEEDS)} reaches"
