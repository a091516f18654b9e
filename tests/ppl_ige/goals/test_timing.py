"""The timed goal model against independent answers: a brute-force Kalman filter per hypothesis
summed over the grid, Pyro's enumeration, MuJoCo's own dynamics for the holds, and synthetic
movements of known timing."""

import dataclasses

import numpy as np
import pytest
import torch
from scipy.stats import lognorm

import ppl_ige as ige
from ppl_ige.goals.timing import (
    DURATION_S,
    ONSET_S,
    FittsPrior,
    PhaseTables,
    TimingGrid,
    continuous_scores,
    continuous_timed_goal_model,
    continuous_timing_summary,
    fixed_timing,
    plan_timed,
    retimed_controls,
    timed_goal_model,
    timed_observations,
    timed_posterior,
    timed_scores,
    timing_summary,
)
from ppl_ige.inference import enumerate_posterior, smc
from ppl_ige.models.reaching.minimum_jerk import minimum_jerk_path, minimum_jerk_reach
from ppl_ige.models.reaching.scene import ReachingScene
from ppl_ige.threads import torch_threads

FRAMES = 60


@pytest.fixture(scope="module")
def scene():
    return dataclasses.replace(ReachingScene.default(), frames=FRAMES)


@pytest.fixture(scope="module")
def grid(scene):
    """A small grid: 4 durations, onsets 0..20 frames every 10."""
    d = np.linalg.norm(scene.targets - scene.hand_start(), axis=1)
    return TimingGrid.build(
        d,
        scene.body.dt,
        scene.horizon,
        min_duration_s=0.3,
        max_duration_s=1.0,
        n_durations=4,
        max_onset_s=0.2,
        onset_step=10,
    )


@pytest.fixture(scope="module")
def timed(scene, grid):
    with ige.handlers.cache():
        return plan_timed(scene, grid)


def brute_force_log_likelihoods(scene, timed, y):
    """Per hypothesis, the textbook Kalman filter over its assembled closed loop, frame by frame:
    (K, J, O, n). The initial covariance is the start hold's filter iterated to convergence."""
    n, m = y.shape
    R = np.asarray(scene.sensor.covariance)
    su2 = scene.motion_noise.control_std**2
    rest = timed.rest
    F0 = rest.A[0] + rest.B[0] @ rest.gains[0]
    Q0 = su2 * rest.B[0] @ rest.B[0].T
    H0 = np.asarray(scene.sensor.jacobian(torch.as_tensor(rest.states[0])))
    P0 = Q0.copy()
    for _ in range(20000):
        Pu = P0 - P0 @ H0.T @ np.linalg.inv(H0 @ P0 @ H0.T + R) @ H0 @ P0
        P0 = F0 @ Pu @ F0.T + Q0
    g = timed.grid
    out = np.zeros((timed.n_goals, g.n_durations, g.n_onsets, n))
    for k in range(timed.n_goals):
        for j in range(g.n_durations):
            for i, o in enumerate(g.onsets):
                plan = timed.assembled(k, j, o, n)
                X = torch.as_tensor(plan.states)
                ybar = scene.sensor.observe(X).numpy()
                H = scene.sensor.jacobian(X).numpy()
                d, P = np.zeros(plan.A.shape[-1]), P0.copy()
                for t in range(n):
                    S = H[t] @ P @ H[t].T + R
                    e = y[t] - ybar[t] - H[t] @ d
                    if np.isfinite(y[t]).all():
                        out[k, j, i, t] = (
                            -0.5 * e @ np.linalg.solve(S, e)
                            - 0.5 * np.linalg.slogdet(S)[1]
                            - 0.5 * m * np.log(2 * np.pi)
                        )
                        G = P @ H[t].T @ np.linalg.inv(S)
                        d, P = d + G @ e, P - G @ H[t] @ P
                    if t + 1 < n:
                        F = plan.A[t] + plan.B[t] @ plan.gains[t]
                        d, P = F @ d, F @ P @ F.T + su2 * plan.B[t] @ plan.B[t].T
    return out


def brute_force_goal_posterior(scene, timed, ll):
    """P(goal | frames 0..t) by summing the joint over every (duration, onset) of the grid: (n, K)."""
    g = timed.grid
    K, J, O, n = ll.shape
    out = np.zeros((n, K))
    for t in range(n):
        joint = np.full(K, -np.inf)  # log Σ over (duration, onset), term by term
        for k in range(K):
            for j in range(J):
                for i in range(O):
                    term = (
                        np.log(scene.goal_probs[k].item() * g.duration_probs[k, j] / O)
                        + ll[k, j, i, : t + 1].sum()
                    )
                    joint[k] = np.logaddexp(joint[k], term)
        joint = np.exp(joint - joint.max())
        out[t] = joint / joint.sum()
    return out


@pytest.mark.parametrize("lost", [False, True], ids=["all seen", "lost frames"])
def test_enumeration_over_the_grid_equals_a_brute_force_sum(scene, timed, lost):
    n = 75  # longer than the scene's frames
    y = timed_observations(scene, timed, goal=6, duration_index=1, onset=10, frames=n, seed=3)
    if lost:
        y[[0, 11, 12, 40]] = np.nan  # before and after the onset
    ll = timed_scores(timed, scene.sensor, scene.motion_noise, y).log_likelihoods.numpy()
    brute = brute_force_log_likelihoods(scene, timed, y)
    np.testing.assert_allclose(ll, brute, rtol=0, atol=1e-7)
    post = timed_posterior(scene, y, timed)
    np.testing.assert_allclose(post.goal.numpy(), brute_force_goal_posterior(scene, timed, brute), atol=1e-9)
    pyro_post = enumerate_posterior(timed_goal_model, scene, y, timed, max_plate_nesting=0)
    np.testing.assert_allclose(pyro_post.step_probs("goal").numpy(), post.goal.numpy(), atol=1e-9)
    np.testing.assert_allclose(pyro_post.step_probs("duration").numpy(), post.duration.numpy(), atol=1e-9)
    np.testing.assert_allclose(pyro_post.step_probs("onset").numpy(), post.onset.numpy(), atol=1e-9)
    assert pyro_post.log_evidence == pytest.approx(float(post.log_evidence[-1]), abs=1e-7)


def test_the_lesion_is_the_program_with_the_timing_fixed(scene, timed, grid):
    y = timed_observations(
        scene, timed, goal=3, duration_index=grid.fixed_index, onset=0, frames=FRAMES, seed=1
    )
    lesion = enumerate_posterior(fixed_timing(grid, timed_goal_model), scene, y, timed, max_plate_nesting=0)
    fast = timed_posterior(scene, y, timed, fixed=True)
    assert lesion.step_probs("goal").shape == (FRAMES, 16)
    np.testing.assert_allclose(lesion.step_probs("goal").numpy(), fast.goal.numpy(), atol=1e-9)
    ll = timed_scores(timed, scene.sensor, scene.motion_noise, y).log_likelihoods
    only = scene.goal_distribution().logits + ll[:, grid.fixed_index, 0].sum(-1)
    assert lesion.log_evidence == pytest.approx(float(torch.logsumexp(only, 0)), abs=1e-8)


@pytest.mark.parametrize("goal, j, onset", [(1, 0, 0), (13, 2, 20), (10, 3, 10), (4, 1, 20)])
def test_the_posterior_over_timing_concentrates_on_the_truth(scene, timed, goal, j, onset):
    D = timed.grid.durations[j]
    y = timed_observations(scene, timed, goal, j, onset, frames=onset + D + 20, seed=goal + 7 * j)
    post = timed_posterior(scene, y, timed)
    assert post.goal[-1].argmax() == goal
    assert post.duration[-1, j] > 0.999                                  # measured 1 - 1e-11 or closer
    assert post.onset[-1, timed.grid.onsets.index(onset)] > 0.999


def test_a_hold_is_a_fixed_point_that_pulls_back(scene, timed):
    body, rest = scene.body, timed.rest
    x = rest.states[0]
    X = np.asarray(body.rollout(x[None], np.broadcast_to(rest.controls, (1, 100, body.nu))))
    np.testing.assert_allclose(X[0, -1], x, atol=1e-9)  # MuJoCo keeps it still
    plan = dataclasses.replace(timed.assembled(0, 0, 200, 150))  # the start hold throughout
    kicked = x.copy()
    kicked[body.nq :] += 0.3  # a push on every joint
    X = np.asarray(body.simulate(plan, start=kicked))
    speed = np.abs(X[:, body.nq :]).max(-1)
    assert speed[-1] < 1e-2 * speed[0]
    free = np.asarray(body.simulate(dataclasses.replace(plan, gains=np.zeros_like(plan.gains)), start=kicked))
    assert (
        np.abs(free[-1, : body.nq] - x[: body.nq]).max() > 10 * np.abs(X[-1, : body.nq] - x[: body.nq]).max()
    )


def test_recordings_may_outlast_every_plan(scene, timed):
    n = 251
    y = timed_observations(scene, timed, goal=9, duration_index=0, onset=20, frames=n, seed=0)
    post = timed_posterior(scene, y, timed)
    assert post.goal.shape == (n, 16) and post.goal[-1].argmax() == 9


def test_the_duration_prior_is_the_lognormal_mass_of_each_cell():
    prior = FittsPrior(a=0.3, b=0.1, width=0.04, log_std=0.4)
    times = np.array([0.3, 0.5, 0.8, 1.2])
    p = TimingGrid.lognormal_cells(times, prior.mean_time([0.2]), prior.log_std)[0]
    mt = 0.3 + 0.1 * np.log2(2 * 0.2 / 0.04)
    edges = np.sqrt(times[1:] * times[:-1])
    cdf = lognorm(s=0.4, scale=mt).cdf(edges)
    np.testing.assert_allclose(p, np.diff(np.concatenate([[0], cdf, [1]])), atol=1e-12)


def test_retimed_controls_stretch_time():
    U = np.linspace(0, 1, 10)[:, None] * np.array([1.0, -2.0])
    V = retimed_controls(U, 30)
    assert V.shape == (30, 2)
    mid = (np.arange(30) + 0.5) * 10 / 30 - 0.5  # each new step's place in old steps
    np.testing.assert_allclose(V[:, 0], np.clip(mid, 0, 9) / 9, atol=1e-12)
    np.testing.assert_allclose(retimed_controls(np.ones((7, 3)), 4), np.ones((4, 3)))


def test_timing_summary_means_and_intervals(grid):
    d = np.zeros(grid.n_durations)
    d[1], d[2] = 0.25, 0.75
    o = np.zeros(grid.n_onsets)
    o[0] = 1.0
    s = timing_summary(d, o, grid)
    dur_s, _ = grid.seconds()
    assert s["duration_s"]["mean"] == pytest.approx(0.25 * dur_s[1] + 0.75 * dur_s[2])
    assert s["duration_s"]["interval"] == [pytest.approx(dur_s[1]), pytest.approx(dur_s[2])]
    assert s["onset_s"] == {"mean": 0.0, "interval": [0.0, 0.0]}


def test_minimum_jerk_path_closed_form():
    p = minimum_jerk_path([0, 0, 0], [1, 2, 3], duration_s=1.0, onset_s=0.2, frames=131, dt=0.01)
    np.testing.assert_allclose(p[:21], 0.0)
    np.testing.assert_allclose(p[70], [0.5, 1.0, 1.5], atol=1e-12)  # halfway at half the time
    np.testing.assert_allclose(p[120:], np.broadcast_to([1, 2, 3], (11, 3)), atol=1e-12)
    v = np.diff(p[:, 0]) / 0.01
    assert v.max() == pytest.approx(1.875, rel=2e-3)  # peak speed 15/8 D/T


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(durations=(5, 3), onsets=(0,)), "durations must be increasing"),
        (dict(durations=(3, 5), onsets=(-1,)), "onsets must be increasing"),
        (dict(durations=(3, 5), onsets=(0,), fixed_duration=4), "not on the grid"),
    ],
)
def test_bad_grids(kwargs, message):
    args = dict(duration_probs=np.full((1, 2), 0.5), dt=0.01, fixed_duration=3) | kwargs
    with pytest.raises(ValueError, match=message):
        TimingGrid(**args)


def test_bad_input(scene, timed, grid):
    with pytest.raises(ValueError, match="log_std"):
        FittsPrior(log_std=0)
    with pytest.raises(ValueError, match="no frames"):
        timed_scores(timed, scene.sensor, scene.motion_noise, np.zeros((0, 3)))
    other = dataclasses.replace(scene, frames=50)
    with pytest.raises(ValueError, match="fixed duration"):
        plan_timed(other, grid)
    with pytest.raises(ValueError, match="off the grid"):
        timed_observations(scene, timed, 0, grid.n_durations, 0, 10, seed=0)


def test_continuous_timing_at_grid_points_is_the_grid_model(scene, timed):
    y = timed_observations(scene, timed, goal=5, duration_index=2, onset=10, frames=80, seed=2)
    ll = timed_scores(timed, scene.sensor, scene.motion_noise, y).log_likelihoods
    K, J, O, n = ll.shape
    g = np.repeat(np.arange(K), J * O)
    j = np.tile(np.repeat(np.arange(J), O), K)
    o = np.tile(np.arange(O), K * J)
    grid = timed.grid
    c, _, _ = continuous_scores(
        timed,
        scene.sensor,
        scene.motion_noise,
        y,
        g,
        np.asarray(grid.durations)[j] * grid.dt,
        np.asarray(grid.onsets)[o] * grid.dt,
    )
    np.testing.assert_allclose(c.numpy(), ll.reshape(-1, n).numpy(), atol=1e-8)


def test_smc_over_continuous_timing_agrees_with_quadrature(scene, timed):
    """SMC's posterior means of a minimum-jerk reach's duration and onset (off the grid: 0.55 s
    after 0.12 s) against a 71 x 41 quadrature of the same model's posterior for the true goal
    (the goal's own posterior is 1 to 1e-6 here)."""
    grid = timed.grid
    y, _ = minimum_jerk_reach(
        scene.hand_start(), scene.targets[9], 0.55, 0.12, 0.2, scene.body.dt, 0.008, seed=0
    )
    phase = PhaseTables(timed, scene.sensor, scene.motion_noise)
    with torch_threads(1):
        post = smc(
            continuous_timed_goal_model,
            scene,
            y,
            timed,
            phase,
            num_particles=200,
            seed=0,
            rejuvenate=True,
            max_plate_nesting=0,
        )
        ds = np.exp(np.linspace(np.log(0.3), np.log(1.0), 71))
        os_ = np.linspace(0.0, max(grid.onsets) * grid.dt, 41)
        D, O = (a.ravel() for a in np.meshgrid(ds, os_, indexing="ij"))
        ll, _, _ = continuous_scores(
            timed, scene.sensor, scene.motion_noise, y, np.full(D.size, 9), D, O, phase
        )
    assert post.step_probs("goal")[-1, 9] > 1 - 1e-6
    logp = (
        ll.sum(-1).numpy() + lognorm(s=grid.log_std, scale=grid.mean_times[9]).logpdf(D) + np.log(D)
    )  # du = dD / D
    w = np.exp(logp - logp.max())
    w /= w.sum()
    for site, values in ((DURATION_S, D), (ONSET_S, O)):
        mean = w @ values
        sd = np.sqrt(w @ (values - mean) ** 2)
        assert abs(float(post.mean(site)) - mean) < 0.5 * sd, site  # measured 0.24 and 0.05 sd
    summary = continuous_timing_summary(post, grid)
    lo, hi = summary["duration_s"]["interval"]
    assert lo < w @ D < hi


def test_continuous_timing_needs_a_sampler(capsys):
    from ppl_ige.models.cli import main

    assert main(["reach", "--timing", "continuous"]) == 2
    assert "enumeration cannot list" in capsys.readouterr().err
