"""The atlas filter against the EKF of full plans and against quadrature over the table."""

import numpy as np
import pytest

import ppl_ige as ige
from ppl_ige.distributions import TrajectoryLikelihood
from ppl_ige.goals import online_posterior, plan_all_goals, synthetic_observations
from ppl_ige.goals.atlas_filter import AtlasTables, ContinuousGoalSMC, atlas_log_likelihoods
from ppl_ige.models.reaching.continuous import PlanBank, synthetic_reach_to, table_rectangle
from ppl_ige.models.reaching.scene import ReachingScene
from ppl_ige.planning.plan_atlas import PlanAtlas
from ppl_ige.threads import torch_threads


@pytest.fixture(scope="module")
def scene():
    return ReachingScene.default()


@pytest.fixture(scope="module")
def tables(scene):
    lo, hi, h = table_rectangle(scene)
    atlas = PlanAtlas.build(scene.body, lo.numpy(), hi.numpy(), h)
    return AtlasTables(atlas, scene.sensor, scene.motion_noise, scene.frames)


def test_at_the_nodes_the_filter_is_the_ekf_of_the_nodes_plans(scene, tables):
    atlas = tables.atlas
    y = synthetic_observations(scene, 6, seed=2)
    y[[5, 40, 41]] = np.nan
    nodes = np.arange(0, atlas.n_nodes, 7)
    xy = np.stack(
        [
            atlas.lo[0] + atlas.spacing[0] * (nodes // atlas.shape[1]),
            atlas.lo[1] + atlas.spacing[1] * (nodes % atlas.shape[1]),
        ],
        1,
    )
    plan = atlas.node_plan()
    sub = type(plan)(
        **{k: getattr(plan, k)[nodes] for k in ("states", "controls", "gains", "A", "B")}, dt=plan.dt
    )
    with torch_threads(1):
        expected = TrajectoryLikelihood(sub, scene.sensor, scene.motion_noise).log_likelihoods(y).numpy()
        got = atlas_log_likelihoods(tables, y, xy)
    np.testing.assert_allclose(got, expected, atol=1e-8)


def test_the_sixteen_targets_posterior_is_the_fully_planned_ones(scene, tables):
    """16 reaches, one to each grid target: P(target | frames) from the atlas against the EKF
    of iLQG plans to the 16 targets themselves."""
    worst = 0.0
    with torch_threads(1), ige.handlers.cache():
        plans = plan_all_goals(scene)
        for g in range(16):
            y = synthetic_observations(scene, g, seed=g, plans=plans)
            full = online_posterior(scene, y, plans).numpy()
            ll = atlas_log_likelihoods(tables, y, scene.targets[:, :2]).cumsum(1)
            p = np.exp(ll - ll.max(0))
            worst = max(worst, np.abs((p / p.sum(0)).T - full).max())
            assert (p / p.sum(0))[:, -1].argmax() == g
    assert worst < 0.05  # measured 0.034


def test_smc_with_2000_particles_agrees_with_quadrature_over_the_table(scene, tables):
    atlas = tables.atlas
    bank = PlanBank(scene.body)
    point = np.array([0.31, 0.06])
    y = synthetic_reach_to(scene, point, seed=4, bank=bank)
    gx = np.linspace(atlas.lo[0], atlas.hi[0], 57)
    gy = np.linspace(atlas.lo[1], atlas.hi[1], 73)
    grid = np.stack(np.meshgrid(gx, gy, indexing="ij"), -1).reshape(-1, 2)
    with torch_threads(1):
        ll = atlas_log_likelihoods(tables, y, grid).cumsum(1)
        smc = ContinuousGoalSMC(tables, particles=2000, seed=0)
        out = smc.run(y)
    for frame in (30, 60, 90, 119):
        w = np.exp(ll[:, frame] - ll[:, frame].max())
        w /= w.sum()
        mean = w @ grid
        sd = np.sqrt(np.trace((w[:, None] * (grid - mean)).T @ (grid - mean)) / 2)
        assert np.linalg.norm(out[frame]["mean"] - mean) < 0.35 * sd, frame    # measured <= 0.23 sd, 4 seeds
    assert np.linalg.norm(out[-1]["mean"] - point) < 0.006                     # measured 3.4-4.0 mm


def test_bad_frames(tables):
    smc = ContinuousGoalSMC(tables, particles=50, seed=0)
    with pytest.raises(ValueError, match="a frame has 3 values"):
        smc.update(np.zeros(2))
    s = smc.update(np.full(3, np.nan))  # a lost frame changes no weight
    assert s["ess"] == pytest.approx(50.0)
    with pytest.raises(ValueError, match="at least 2 particles"):
        ContinuousGoalSMC(tables, particles=1)
