"""The reaching model: scenes as data, the Pyro model under enumeration, synthetic reaches, the experiment."""

import dataclasses
import json

import numpy as np
import pandas as pd
import pytest
import torch

import ppl_ige as ige
from ppl_ige import goals as G
from ppl_ige.inference import enumerate_posterior
from ppl_ige.models import reaching as R

FRAMES = 60  # a shorter reach than the built-in 120 frames keeps the tests fast


@pytest.fixture(scope="module")
def scene():
    return dataclasses.replace(R.ReachingScene.default(), frames=FRAMES)


def test_target_numbering():
    assert R.target_index(1, 2) == 6 and R.target_index(3, 3) == 15
    assert R.target_row_col(13) == (3, 1)
    assert R.report_number(1) == 5 and R.report_number(13) == 8      # the report's targets 5 and 8
    assert sorted(R.report_number(k) for k in range(16)) == list(range(1, 17))
    with pytest.raises(ValueError, match="off the 4x4 grid"):
        R.target_index(4, 0)
    with pytest.raises(ValueError, match="off the grid"):
        R.target_row_col(16)


def test_filter_noise_defaults_to_the_generative_noise(scene):
    assert scene.motion_noise.control_std == scene.control_noise
    other = dataclasses.replace(scene, filter_control_noise=0.05)
    assert other.motion_noise.control_std == 0.05 and other.control_noise == scene.control_noise


def test_scene_json_round_trip(tmp_path, scene):
    path = tmp_path / "scene.json"
    scene.save(path)
    again = R.ReachingScene.load(path)
    assert again.to_dict() == scene.to_dict()
    assert again.cache_key() == scene.cache_key()
    assert again.body.nu == 6 and again.body.horizon == FRAMES - 1
    np.testing.assert_allclose(again.body.start[:6], scene.start_pose)
    default = R.ReachingScene.default()
    assert default.frames == 120 and default.observation_noise == 0.015


@pytest.mark.parametrize("edit, message", [
    (lambda d: d.pop("targets"), "missing key 'targets'"),
    (lambda d: d.update(targets=[[0, 0, 0]] * 15),
     r"targets: expected 16 targets, each \[x, y, z\] in metres, got a list of 15"),
    (lambda d: d.update(colour="red"), "unknown key 'colour'"),
    (lambda d: d.update(observation_noise=0.0), "observation_noise"),
    (lambda d: d.update(goal_prior=[0.5] * 16), "goal_prior"),
    (lambda d: d["arm"].update(forearm_length=-1),
     "arm.forearm_length: expected a length > 0 and <= 2 m, got -1"),
    (lambda d: d.update(frames=1), "frames"),
    (lambda d: d.update(frames=None), r"frames: expected a whole number of frames 2..1000 .*, got None"),
    (lambda d: d.update(start_pose=[0.0, 0.1]),
     "start_pose: expected 6 joint angles in radians, got a list of 2"),
    (lambda d: d.update(filter_control_noise=-1.0), "filter_control_noise"),
    (lambda d: d.update(sites=[]),
     r"sites: expected a list of tracked sites among \['hand', 'wrist', 'elbow'\], got a list of 0"),
    (lambda d: d.update(arm=[1, 2]), "arm: expected an arm description, got a list of 2"),
])
def test_bad_scenes(tmp_path, scene, edit, message):
    d = scene.to_dict()
    edit(d)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(d))
    with pytest.raises(ValueError, match=message):
        R.ReachingScene.load(path)


def test_bad_scene_files(tmp_path):
    with pytest.raises(ValueError, match="does not exist"):
        R.ReachingScene.load(tmp_path / "nope.json")
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(ValueError, match="not valid JSON"):
        R.ReachingScene.load(bad)


def test_plans_reach_every_target(plans, scene):
    assert plans.batch_shape == (16,)
    hand = scene.sensor.observe(torch.as_tensor(plans.states[:, -1])).numpy()
    assert np.linalg.norm(hand - scene.targets, axis=-1).max() <= 0.015


def test_synthetic_reach_is_seeded_and_noisy(scene, plans):
    a = G.synthetic_observations(scene, 5, seed=3, plans=plans)
    b = G.synthetic_observations(scene, 5, seed=3, plans=plans)
    c = G.synthetic_observations(scene, 5, seed=4, plans=plans)
    assert a.shape == (FRAMES, 3)
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)
    # The noisy reach still ends near its target, and its frame-to-frame noise is the sensor's.
    assert np.linalg.norm(a[-5:].mean(0) - scene.targets[5]) < 0.05
    nominal = scene.sensor.observe(torch.as_tensor(plans.states[5, :FRAMES])).numpy()
    resid = (a - nominal)[:3]                        # early frames: the motion noise has not built up
    assert 0.5 * scene.observation_noise < resid.std() < 2.5 * scene.observation_noise


def test_enumeration_equals_online_fast_path_and_sums_to_one(scene, store, plans):
    y = G.synthetic_observations(scene, 13, seed=0, plans=plans)
    y[[4, 5, 20]] = np.nan                                            # lost frames
    with ige.handlers.cache(store=store):
        probs = G.enumerated_posterior(scene, y)
        fast = G.online_posterior(scene, y)
    assert probs.shape == (FRAMES, 16)
    torch.testing.assert_close(probs.sum(-1), torch.ones(FRAMES, dtype=probs.dtype))
    torch.testing.assert_close(fast.to(probs.dtype), probs, atol=1e-9, rtol=0)
    torch.testing.assert_close(probs[5], probs[3])     # a lost frame leaves the posterior where it was
    assert torch.isfinite(probs).all()


def test_a_target_the_prior_rules_out_stays_at_zero(scene, store, plans):
    """A zero prior is exact (log 0 = -inf), not clamped to log(eps): strong evidence for the
    excluded target must not resurrect it, under enumeration as on the fast path."""
    prior = np.full(16, 1 / 15)
    prior[0] = 0.0
    ruled_out = dataclasses.replace(scene, goal_prior=tuple(prior))
    y = G.synthetic_observations(scene, 0, seed=0, plans=plans)
    with ige.handlers.cache(store=store):
        probs = G.enumerated_posterior(ruled_out, y)
        fast = G.online_posterior(ruled_out, y)
    assert (probs[:, 0] == 0).all() and (fast[:, 0] == 0).all()
    torch.testing.assert_close(fast.to(probs.dtype), probs, atol=1e-9, rtol=0)


def test_the_model_posterior_is_bayes_rule_over_per_target_likelihoods(scene, store, plans):
    """Independent check: score each target's plan alone (no enumeration) and apply Bayes' rule."""
    from ppl_ige.distributions import TrajectoryLikelihood

    y = G.synthetic_observations(scene, 6, seed=2, plans=plans)[:30]
    with ige.handlers.cache(store=store):
        post = enumerate_posterior(G.goal_model, scene, y)
    logp = torch.stack([
        TrajectoryLikelihood(plans[k], scene.sensor, scene.motion_noise, frames=FRAMES).log_prob(y)
        for k in range(16)])
    torch.testing.assert_close(post.probs("goal").to(logp.dtype), torch.softmax(logp, 0), atol=1e-9, rtol=0)
    assert abs(post.log_evidence - float(torch.logsumexp(logp - np.log(16), 0))) < 1e-6
    assert post.step_names == [f"hand_{t}" for t in range(30)]


def test_enumeration_under_cache_equals_enumeration_without(scene, store, plans):
    y = G.synthetic_observations(scene, 2, seed=5, plans=plans)[:25]
    with ige.handlers.cache(store=store) as c:
        cached = G.enumerated_posterior(scene, y)
        again = G.enumerated_posterior(scene, y)
    assert c.counts["plan"] == {"hits": 2, "misses": 0}          # the store already holds the plans
    assert c.counts["ekf_precomputation"] == {"hits": 2, "misses": 0}   # ... and their EKF precomputation
    uncached = G.enumerated_posterior(scene, y)                            # plans from scratch
    torch.testing.assert_close(cached, again)
    torch.testing.assert_close(cached, uncached, atol=1e-6, rtol=0)


def test_prefix_posterior_is_the_prefix_of_the_full_posterior(scene, store, plans):
    y = G.synthetic_observations(scene, 9, seed=6, plans=plans)
    with ige.handlers.cache(store=store):
        full = G.enumerated_posterior(scene, y)
        prefix = G.enumerated_posterior(scene, y[:17])
    torch.testing.assert_close(prefix, full[:17])


def test_recovers_the_true_target_on_synthetic_reaches(scene, store):
    """One noisy reach to each of the 16 targets: the final-frame MAP is the true target in >= 15 of 16
    (measured: 16 of 16 at the default noise levels)."""
    with ige.handlers.cache(store=store):
        trials, posteriors = R.run_experiment(scene, reaches_per_target=1, seed=11, progress=False)
    assert len(trials) == 16 and set(trials.target) == set(range(16))
    for probs in posteriors.values():
        np.testing.assert_allclose(probs.sum(-1), 1.0, atol=1e-9)
    assert trials.final_correct.sum() >= 15
    assert (trials.settling_frame[trials.final_correct] < FRAMES).all()
    # At frame 0 (the hand at rest at the start) nothing is known yet: the posterior is the prior.
    np.testing.assert_allclose(posteriors[(0, 0)][0], np.full(16, 1 / 16), atol=1e-6)


def test_settling_frame():
    probs = np.full((6, 16), 0.01)
    probs[:, 3] = [0.5, 0.1, 0.6, 0.1, 0.7, 0.8]
    probs[:, 4] = [0.2, 0.3, 0.1, 0.3, 0.1, 0.1]
    assert G.settling_frame(probs, 3) == 4
    assert G.settling_frame(probs, 4) == 6
    probs[:, 3] = 0.9
    assert G.settling_frame(probs, 3) == 0


def _balanced_trials(reaches: int = 5, target_sd: float = 5.0) -> pd.DataFrame:
    """Settling frames of 16 targets x ``reaches``: row and side effects, a target effect, noise."""
    rng = np.random.default_rng(0)
    rows = []
    for target in range(16):
        row, col = divmod(target, 4)
        side = "left" if col < 2 else "right"
        effect = 10 * row + (5 if side == "right" else 0) + rng.normal(0, target_sd)
        rows += [dict(target=target, row=row, side=side, settling_frame=float(effect + rng.normal(0, 4)))
                 for _ in range(reaches)]
    return pd.DataFrame(rows)


def _hand_anova(df: pd.DataFrame) -> tuple[float, float, int]:
    """Main-effects F of row and side in a balanced table, by hand: (F_row, F_side, residual df)."""
    y, grand = df.settling_frame.to_numpy(), df.settling_frame.mean()
    ss_row = sum(len(g) * (g.settling_frame.mean() - grand) ** 2 for _, g in df.groupby("row"))
    ss_side = sum(len(g) * (g.settling_frame.mean() - grand) ** 2 for _, g in df.groupby("side"))
    by = lambda factor: df.groupby(factor).settling_frame.transform("mean")
    fitted = by("row") + by("side") - grand
    df_res = len(df) - 1 - 3 - 1
    ms_res = float(((y - fitted) ** 2).sum()) / df_res
    return ss_row / 3 / ms_res, ss_side / ms_res, df_res


def test_anova_is_on_per_target_means_with_11_residual_df():
    """Row and side are properties of the target: the default unit is the target (16 means,
    residual df 11); unit="trial" is the pseudo-replicated analysis (80 reaches, df 75). Both
    against a hand-computed balanced two-way ANOVA."""
    df = _balanced_trials()
    table = R.anova_row_side(df)
    means = df.groupby(["target", "row", "side"], as_index=False).settling_frame.mean()
    f_row, f_side, df_res = _hand_anova(means)
    assert df_res == 11 and table.loc["Residual", "df"] == 11
    assert table.loc["C(row)", "F"] == pytest.approx(f_row, rel=1e-10)
    assert table.loc["C(side)", "F"] == pytest.approx(f_side, rel=1e-10)
    trial = R.anova_row_side(df, unit="trial")
    f_row, f_side, df_res = _hand_anova(df)
    assert trial.loc["Residual", "df"] == df_res == 75
    assert trial.loc["C(row)", "F"] == pytest.approx(f_row, rel=1e-10)
    assert trial.loc["C(side)", "F"] == pytest.approx(f_side, rel=1e-10)
    with pytest.raises(ValueError, match="unit"):
        R.anova_row_side(df, unit="reach")


def test_the_mixed_model_agrees_with_the_per_target_anova():
    """A balanced design with a target effect: MixedLM's Wald chi2 / df (target as grouping factor,
    REML) equals the per-target F (measured to 1e-5), and its variance components are near the
    generating ones (target sd 5, reach sd 4)."""
    from ppl_ige.models.reaching.experiment import mixed_row_side

    df = _balanced_trials()
    mixed, table = mixed_row_side(df), R.anova_row_side(df)
    assert mixed.loc["C(row)", "df"] == 3 and mixed.loc["C(side)", "df"] == 1
    for term in ("C(row)", "C(side)"):
        wald = mixed.loc[term, "chi2"] / mixed.loc[term, "df"]
        assert wald == pytest.approx(table.loc[term, "F"], rel=1e-4)
    assert 2.5 < np.sqrt(mixed.loc["C(row)", "target_var"]) < 8
    assert 3 < np.sqrt(mixed.loc["C(row)", "residual_var"]) < 5


def test_bad_inputs(scene, store):
    with pytest.raises(ValueError, match="target indices"):
        scene.task(16)
    with pytest.raises(ValueError, match="expected shape"):
        G.online_posterior(scene, np.zeros((5, 2)))
    with ige.handlers.cache(store=store):
        with pytest.raises(ValueError, match="more than"):
            G.enumerated_posterior(scene, np.zeros((FRAMES + 1, 3)))
    with pytest.raises(ValueError, match="method"):
        R.run_experiment(scene, 1, method="guess")
    with pytest.raises(ValueError, match="no usable frame"):
        G.check_observations(scene, np.full((3, 3), np.nan))


def test_enumeration_with_goal_on_a_deeper_dimension(scene, store, plans):
    """Under max_plate_nesting=2 the goal has shape (16, 1, 1): plans and EKF broadcast the same way."""
    y = G.synthetic_observations(scene, 10, seed=7, plans=plans)[:30]
    with ige.handlers.cache(store=store):
        flat = G.enumerated_posterior(scene, y)
        deep = enumerate_posterior(G.goal_model, scene, y, max_plate_nesting=2).step_probs("goal")
    torch.testing.assert_close(deep.to(flat.dtype), flat, atol=1e-9, rtol=0)


def test_relinearized_ekf_gives_nearly_the_same_posterior(scene, plans):
    """Relinearizing the kinematics at every frame (a textbook EKF update) barely moves the posterior:
    the nominal linearization the fast path uses is adequate here (measured max |dP| ~ 0.01)."""
    from ppl_ige.distributions import TrajectoryLikelihood

    y = G.synthetic_observations(scene, 7, seed=8, plans=plans)
    log_prior = torch.log(scene.goal_probs)[:, None]
    posts = []
    for relinearize in (False, True):
        track = TrajectoryLikelihood(plans, scene.sensor, scene.motion_noise, frames=FRAMES,
                                     relinearize=relinearize)
        posts.append(torch.softmax(log_prior + track.log_likelihoods(y).cumsum(-1), 0).T)
    assert (posts[0] - posts[1]).abs().max() < 0.1
    assert posts[0][-1].argmax() == posts[1][-1].argmax() == 7


def test_the_whole_reach_as_one_observed_site(scene, store, plans):
    """TrajectoryLikelihood is itself a distribution: one site for all frames gives the final posterior."""
    import pyro
    import pyro.distributions as dist

    from ppl_ige.distributions import TrajectoryLikelihood

    y = G.synthetic_observations(scene, 3, seed=9, plans=plans)[:35]
    y[10] = np.nan

    def one_site(scene, observed):
        goal = pyro.sample("goal", dist.Categorical(scene.goal_probs))
        plan = ige.plan(scene.body, scene.task(goal))
        pyro.sample("hand", TrajectoryLikelihood(plan, scene.sensor, scene.motion_noise, frames=scene.frames),
                    obs=torch.as_tensor(observed))

    with ige.handlers.cache(store=store):
        whole = enumerate_posterior(one_site, scene, y).probs("goal")
        per_frame = G.enumerated_posterior(scene, y)[-1]
    torch.testing.assert_close(whole.to(per_frame.dtype), per_frame, atol=1e-9, rtol=0)
