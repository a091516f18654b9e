"""Importance sampling against closed forms, brute force and enumeration."""

import math

import pyro
import pyro.distributions as dist
import pytest
import torch

from ppl_ige.inference.importance import importance
from tests.inference.particle_toys import (
    FLIPS,
    Y_GAUSS,
    Y_HMM,
    Y_PLATE,
    coin,
    coin_closed_form,
    gaussian_closed_form,
    gaussian_mean,
    hmm,
    hmm_brute_force,
    plated,
    plated_brute_force,
    tv,
)


def test_coin_matches_closed_form_at_every_step():
    post = importance(coin, FLIPS, num_samples=20_000, seed=0)
    probs, log_ev = coin_closed_form(FLIPS)
    assert post.method == "importance"
    assert post.step_names == [f"flip_{t}" for t in range(8)]
    assert tv(post.step_probs("k"), probs).max() <= 0.03
    assert tv(post.probs("k"), probs[-1]) <= 0.03
    assert 0 < post.log_evidence_se < 0.05
    assert abs(post.log_evidence - float(log_ev[-1])) <= 3 * post.log_evidence_se
    assert torch.allclose(post.step_log_evidence, log_ev, atol=0.05)
    assert post.samples["k"].shape == (20_000,)
    assert torch.allclose(post.log_weights.exp().sum(), torch.tensor(1.0, dtype=post.log_weights.dtype))
    assert 1 <= post.ess <= 20_000
    assert torch.allclose(post.support("k"), torch.arange(5))


def test_deduplicated_scoring_equals_full_scoring():
    a = importance(coin, FLIPS, num_samples=3000, seed=3)
    b = importance(coin, FLIPS, num_samples=3000, seed=3, dedupe=False)
    assert torch.allclose(a.step_probs("k"), b.step_probs("k"), atol=1e-6)
    assert a.log_evidence == pytest.approx(b.log_evidence, abs=1e-9)


def test_batches_give_the_same_estimator():
    post = importance(coin, FLIPS, num_samples=20_000, seed=1, batch_size=3000)
    probs, log_ev = coin_closed_form(FLIPS)
    assert post.samples["k"].shape == (20_000,)
    assert tv(post.probs("k"), probs[-1]) <= 0.03
    assert abs(post.log_evidence - float(log_ev[-1])) <= 3 * post.log_evidence_se


def test_seed_reproducible_and_global_rng_untouched():
    torch.manual_seed(123)
    before = torch.rand(1)
    torch.manual_seed(123)
    a = importance(coin, FLIPS, num_samples=500, seed=7)
    after = torch.rand(1)
    b = importance(coin, FLIPS, num_samples=500, seed=7)
    assert torch.equal(before, after)
    assert torch.equal(a.samples["k"], b.samples["k"])


def test_continuous_latent_prior_and_guide_proposals():
    mean, sd, log_ev = gaussian_closed_form(Y_GAUSS)

    def guide(y):
        pyro.sample("mu", dist.Normal(torch.tensor(mean + 0.1, dtype=torch.float64), 1.5 * sd))

    prior = importance(gaussian_mean, Y_GAUSS, num_samples=20_000, seed=0)
    guided = importance(gaussian_mean, Y_GAUSS, guide=guide, num_samples=20_000, seed=0)
    for post in (prior, guided):
        assert post.mean("mu") == pytest.approx(mean, abs=4 * sd / math.sqrt(post.ess))
        assert abs(post.log_evidence - log_ev) <= 3 * post.log_evidence_se
        var = post.mean("mu", fn=lambda v: v**2) - post.mean("mu") ** 2
        assert float(var) ** 0.5 == pytest.approx(sd, rel=0.05)
        assert post.diagnostics["step_means"]["mu"].shape == (5,)
    assert guided.ess > 3 * prior.ess
    assert guided.log_evidence_se < prior.log_evidence_se
    assert "mu" not in prior.marginals


def test_plated_model_against_brute_force():
    post = importance(plated, Y_PLATE, num_samples=20_000, seed=0)
    pk, pz, log_ev = plated_brute_force(Y_PLATE)
    assert post.probs("k").shape == (3,)
    assert post.probs("z").shape == (4, 2)
    assert post.samples["z"].shape == (20_000, 4)
    assert tv(post.probs("k"), pk) <= 0.03
    assert tv(post.probs("z"), pz).max() <= 0.03
    assert abs(post.log_evidence - log_ev) <= 3 * post.log_evidence_se


def test_markov_chain_against_brute_force():
    marg, log_ev = hmm_brute_force(Y_HMM)
    post = importance(hmm, Y_HMM, num_samples=20_000, seed=0)
    for t in range(len(Y_HMM)):
        assert tv(post.probs(f"z_{t}"), marg[t]) <= 0.03
    assert abs(post.log_evidence - float(log_ev[-1])) <= 3 * post.log_evidence_se
    assert torch.allclose(post.step_log_evidence, log_ev, atol=0.1)


def test_bad_input():
    with pytest.raises(ValueError, match="num_samples"):
        importance(coin, FLIPS, num_samples=0)
    with pytest.raises(TypeError, match="callable"):
        importance("coin", FLIPS)
    with pytest.raises(TypeError, match="guide"):
        importance(coin, FLIPS, guide=3)
    with pytest.raises(ValueError, match="batch_size"):
        importance(coin, FLIPS, batch_size=-1)

    def no_latent():
        pyro.sample("y", dist.Normal(0.0, 1.0), obs=torch.tensor(0.3))

    with pytest.raises(ValueError, match="no latent"):
        importance(no_latent, num_samples=10)

    def impossible():
        pyro.sample("k", dist.Categorical(torch.tensor([0.5, 0.5])))
        pyro.factor("never", torch.tensor(-math.inf))

    with pytest.raises(ValueError, match="zero weight"):
        importance(impossible, num_samples=10)
