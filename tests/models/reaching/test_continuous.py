"""Importance sampling and SMC on reaching: agreement with enumeration, continuous targets, noise scale."""

import dataclasses
import math

import numpy as np
import pytest
import torch

import ppl_ige as ige
from ppl_ige.distributions import TrajectoryLikelihood
from ppl_ige.goals import goal_model, plan_all_goals, synthetic_observations
from ppl_ige.inference import enumerate_posterior
from ppl_ige.inference.importance import importance
from ppl_ige.inference.smc import smc
from ppl_ige.models.reaching import ReachingScene
from ppl_ige.models.reaching.continuous import (
    NOISE_SCALE_PRIOR,
    PlanBank,
    ScaledSensor,
    reaching_continuous_model,
    reaching_noise_model,
    synthetic_reach_to,
    table_rectangle,
)
from ppl_ige.planning import planner_for
from ppl_ige.planning.tasks import ReachTask


def tv(p, q):
    p, q = (torch.as_tensor(x, dtype=torch.float64) for x in (p, q))
    return 0.5 * (p - q).abs().sum(-1)


@pytest.fixture(scope="module")
def scene():
    return ReachingScene.default()


@pytest.fixture(scope="module")
def plans(scene):
    return plan_all_goals(scene)


@pytest.fixture(scope="module")
def short():
    """The built-in scene cut to 40 frames, for the continuous-target tests."""
    s = dataclasses.replace(ReachingScene.default(), frames=40)
    return s, plan_all_goals(s)


def test_importance_and_smc_agree_with_enumeration_on_reaching(scene, plans):
    y = synthetic_observations(scene, 5, seed=1, plans=plans)
    with ige.handlers.cache():
        exact = enumerate_posterior(goal_model, scene, y, max_plate_nesting=0)
        sampled = importance(goal_model, scene, y, num_samples=20_000, seed=0, max_plate_nesting=0)
        filtered = smc(goal_model, scene, y, num_particles=20_000, seed=0, rejuvenate=True,
                       max_plate_nesting=0)
    for post in (sampled, filtered):
        assert post.step_probs("goal").shape == (scene.frames, 16)
        assert tv(post.step_probs("goal"), exact.step_probs("goal")).max() <= 0.03
        assert abs(post.log_evidence - exact.log_evidence) <= 3 * post.log_evidence_se
        assert int(post.probs("goal").argmax()) == 5


def test_plan_bank_plans_each_target_once_and_warm_starts(short):
    scene, plans = short
    bank = PlanBank(scene.body, seeds=(plans, scene.targets))
    assert len(bank) == 16
    lo, hi, height = table_rectangle(scene)
    assert (lo < torch.as_tensor(scene.targets[:, :2]).min(0).values).all()
    assert (hi > torch.as_tensor(scene.targets[:, :2]).max(0).values).all()
    rng = np.random.default_rng(0)
    pts = np.c_[rng.uniform(lo, hi, (6, 2)), np.full(6, height)]
    batch = np.concatenate([pts, pts[:2]])
    plan = bank(scene.body, ReachTask(scene.sites[0], batch))
    assert plan.states.shape[0] == 8 and bank.planned == 6
    assert (plan.final_error <= 0.01).all()
    np.testing.assert_array_equal(plan.states[6:], plan.states[:2])
    cold = planner_for(scene.body)(scene.body, ReachTask(scene.sites[0], pts[:2]))
    np.testing.assert_allclose(plan.states[:2, -1], cold.states[:, -1], atol=0.01)
    again = bank(scene.body, ReachTask(scene.sites[0], pts[3:5]))
    assert bank.planned == 6 and bank.served == 4
    np.testing.assert_array_equal(again.controls, plan.controls[3:5])
    with pytest.raises(ValueError, match="different body"):
        bank(ReachingScene.default().body, ReachTask(scene.sites[0], pts))


def test_continuous_target_is_located_by_importance_and_smc(short):
    scene, plans = short
    bank = PlanBank(scene.body, seeds=(plans, scene.targets))
    truth = np.array([0.35, 0.19])
    y = synthetic_reach_to(scene, truth, seed=0, bank=bank)
    sampled = importance(reaching_continuous_model, scene, y, bank, num_samples=96, seed=0,
                         max_plate_nesting=0)
    filtered = smc(reaching_continuous_model, scene, y, bank, num_particles=48, num_islands=4, seed=0,
                   rejuvenate=True, ess_threshold=0.3, max_plate_nesting=0)
    # importance sampling can do no better than its nearest prior draw (96 draws over the table:
    # a few cm); SMC's random-walk moves home in on the target
    for post, tolerance in ((sampled, 0.06), (filtered, 0.02)):
        means = post.diagnostics["step_means"]["target"]
        assert means.shape == (scene.frames, 2)
        errors = torch.linalg.norm(means - torch.as_tensor(truth), dim=-1)
        assert errors[-1] < tolerance
        assert errors[-1] < errors[5]
    assert filtered.diagnostics["acceptance"], "rejuvenation should have moved the targets"
    assert "target" not in filtered.marginals


def test_noise_scale_inferred_jointly_with_the_target(short):
    scene, plans = short
    true_scale = 2.0
    noisier = dataclasses.replace(scene, observation_noise=true_scale * scene.observation_noise)
    y = synthetic_observations(noisier, 9, seed=3, plans=plans)
    post = importance(reaching_noise_model, scene, y, plans, num_samples=1500, seed=0, batch_size=500,
                      max_plate_nesting=0)
    filt = smc(reaching_noise_model, scene, y, plans, num_particles=240, num_islands=4, seed=0,
               rejuvenate=True, max_plate_nesting=0)
    # the reference: quadrature over the scale with the target known (its posterior is ~1 here)
    grid = torch.linspace(math.log(0.8), math.log(4.0), 48, dtype=torch.float64).exp()
    track = TrajectoryLikelihood(plans[np.full(48, 9)], ScaledSensor(scene.sensor, grid), scene.motion_noise,
                                 frames=scene.frames)
    prior = torch.distributions.LogNormal(*NOISE_SCALE_PRIOR)
    log_post = track.log_prob(torch.as_tensor(y)) + prior.log_prob(grid) + grid.log()   # d log s
    w = torch.softmax(log_post, 0)
    reference = float((w * grid).sum())
    assert 1.6 < reference < 2.5
    for p in (post, filt):
        assert float(p.probs("goal")[9]) > 0.99
        assert float(p.mean("noise_scale")) == pytest.approx(reference, rel=0.06)
    assert post.samples["noise_scale"].shape == (1500,)
