"""SMC against closed forms and brute force; systematic resampling; rejuvenation against lock-in."""

import math

import pyro
import pyro.distributions as dist
import pytest
import torch

from ppl_ige.inference import enumerate_posterior
from ppl_ige.inference.resampling import effective_sample_size, log_mean_exp, systematic_resample
from ppl_ige.inference.smc import smc, steps_model
from tests.inference.particle_toys import (
    FLIPS,
    THETA,
    Y_GAUSS,
    Y_HMM,
    coin,
    coin_closed_form,
    gaussian_closed_form,
    gaussian_mean,
    hmm,
    hmm_brute_force,
    tv,
)


def test_systematic_resampling_copies_floor_or_ceil_of_n_w():
    w = torch.tensor([0.5, 0.25, 0.125, 0.125, 0.0, 0.0, 0.0, 0.0], dtype=torch.float64)
    for seed in range(20):
        idx = systematic_resample(w.log(), generator=torch.Generator().manual_seed(seed))
        assert torch.bincount(idx, minlength=8).tolist() == [4, 2, 1, 1, 0, 0, 0, 0]
    g = torch.Generator().manual_seed(0)
    lw = torch.randn(3, 1000, dtype=torch.float64)
    idx = systematic_resample(lw, generator=g)
    assert idx.shape == (3, 1000)
    n_w = 1000 * torch.softmax(lw, -1)
    counts = torch.stack([torch.bincount(i, minlength=1000) for i in idx])
    assert ((counts >= n_w.floor() - 1e-9) & (counts <= n_w.ceil() + 1e-9)).all()


def test_effective_sample_size_and_log_mean_exp():
    assert float(effective_sample_size(torch.zeros(50))) == pytest.approx(50)
    w = torch.tensor([0.7, 0.1, 0.1, 0.1])
    assert float(effective_sample_size(w.log() + 3.0)) == pytest.approx(float(1 / (w**2).sum()), rel=1e-5)
    assert float(log_mean_exp(torch.tensor([0.0, math.log(3.0)]))) == pytest.approx(math.log(2.0))
    with pytest.raises(ValueError, match="at least one particle"):
        systematic_resample(torch.zeros(0))


@pytest.mark.parametrize("rejuvenate", [False, True])
def test_coin_matches_closed_form_at_every_step(rejuvenate):
    post = smc(coin, FLIPS, num_particles=20_000, seed=0, rejuvenate=rejuvenate)
    probs, log_ev = coin_closed_form(FLIPS)
    assert post.method == "smc" and post.diagnostics["plan"] == "static"
    assert tv(post.step_probs("k"), probs).max() <= 0.03
    assert tv(post.probs("k"), probs[-1]) <= 0.03
    assert 0 < post.log_evidence_se < 0.05
    assert abs(post.log_evidence - float(log_ev[-1])) <= 3 * post.log_evidence_se
    assert torch.allclose(post.step_log_evidence, log_ev, atol=0.05)
    assert post.diagnostics["resampled_at"], "the ESS threshold should have been crossed"
    if rejuvenate:
        assert post.diagnostics["moved"] == ["k"]
        assert all(0 < a < 1 for a in post.diagnostics["acceptance"])


def test_markov_chain_general_plan_against_brute_force():
    marg, log_ev = hmm_brute_force(Y_HMM)
    post = smc(hmm, Y_HMM, num_particles=20_000, seed=0)
    assert post.diagnostics["plan"] == "general"
    for t in range(len(Y_HMM)):
        assert tv(post.probs(f"z_{t}"), marg[t]) <= 0.03
    assert abs(post.log_evidence - float(log_ev[-1])) <= 3 * post.log_evidence_se
    assert torch.allclose(post.step_log_evidence, log_ev, atol=0.05)
    assert post.step_probs("z_0").shape == (len(Y_HMM), 2)


def test_standard_error_is_calibrated():
    """Over independent seeds, the spread of log Z matches the reported standard error."""
    _, log_ev = coin_closed_form(FLIPS)
    runs = [smc(coin, FLIPS, num_particles=400, num_islands=8, seed=s) for s in range(24)]
    estimates = torch.tensor([r.log_evidence for r in runs])
    reported = torch.tensor([r.log_evidence_se for r in runs]).mean()
    spread = estimates.std()
    assert 0.4 < float(spread / reported) < 2.5
    assert abs(float(estimates.mean()) - float(log_ev[-1])) < 3 * float(spread) / 4 + 0.01


def test_continuous_latent_with_rejuvenation():
    mean, sd, log_ev = gaussian_closed_form(Y_GAUSS)
    post = smc(gaussian_mean, Y_GAUSS, num_particles=20_000, seed=0, rejuvenate=True, moves=2)
    assert post.mean("mu") == pytest.approx(mean, abs=0.02)
    assert abs(post.log_evidence - log_ev) <= 3 * post.log_evidence_se
    assert post.diagnostics["step_means"]["mu"].shape == (len(Y_GAUSS),)


LOCK_MEANS = torch.tensor([0.0, 0.6, 1.2, 1.8], dtype=torch.float64)


def lock_in(ys):
    """Four goals; y_t ~ N(m_goal (t + 1) / T, 0.1): the goals' predictions part as time goes on."""
    goal = pyro.sample("goal", dist.Categorical(torch.full((4,), 0.25, dtype=torch.float64)))
    for t in range(len(ys)):
        pyro.sample(f"y_{t}", dist.Normal(LOCK_MEANS[goal] * (t + 1) / len(ys), 0.1), obs=ys[t])


def lock_in_data():
    """The first 12 observations follow goal 1 (a neighbour), the rest goal 2 (the truth)."""
    T = 30
    frac = (torch.arange(T, dtype=torch.float64) + 1) / T
    return torch.where(torch.arange(T) < 12, 0.6 * frac, 1.2 * frac)


def test_rejuvenation_recovers_from_lock_in():
    ys = lock_in_data()
    exact = enumerate_posterior(lock_in, ys)
    early = exact.step_probs("goal")[11]
    assert early.argmax() == 1 and early[2] < 1e-4 and exact.probs("goal")[2] > 0.999
    plain = smc(lock_in, ys, num_particles=40, num_islands=2, ess_threshold=1.0, seed=0)
    moved = smc(lock_in, ys, num_particles=40, num_islands=2, ess_threshold=1.0, seed=0, rejuvenate=True,
                moves=3)
    assert plain.probs("goal")[1] > 0.99, "without moves the filter should lock onto the neighbour"
    assert plain.log_evidence < exact.log_evidence - 50
    assert tv(moved.probs("goal"), exact.probs("goal")) < 0.01
    assert abs(moved.log_evidence - exact.log_evidence) < 3.0


class _RandomWalk:
    """An SMCFilter-style model: a discrete walk on 0..3 observed with noise."""

    def init(self, state, prior):
        state["z"] = pyro.sample("z_init", dist.Categorical(prior))

    def step(self, state, y, prior):
        move = torch.tensor([[0.6, 0.4, 0.0, 0.0], [0.2, 0.6, 0.2, 0.0], [0.0, 0.2, 0.6, 0.2],
                             [0.0, 0.0, 0.4, 0.6]], dtype=torch.float64)
        state["z"] = pyro.sample("z", dist.Categorical(move[state["z"]]))
        pyro.sample("obs", dist.Normal(state["z"].double(), 0.8), obs=y)


def test_smc_filter_style_model_runs_and_agrees_with_enumeration():
    model = steps_model(_RandomWalk())
    ys = torch.tensor([0.2, 1.1, 1.8, 2.9, 2.2], dtype=torch.float64)
    prior = torch.full((4,), 0.25, dtype=torch.float64)
    exact = enumerate_posterior(model, ys, prior)
    post = smc(model, ys, prior, num_particles=20_000, seed=0)
    assert post.step_names == [f"step_{t}/obs" for t in range(5)]
    assert tv(post.probs("step_4/z"), exact.probs("step_4/z")) <= 0.03
    assert abs(post.log_evidence - exact.log_evidence) <= 3 * post.log_evidence_se
    with pytest.raises(TypeError, match="init"):
        steps_model(object())


def test_bad_input():
    with pytest.raises(ValueError, match="num_particles"):
        smc(coin, FLIPS, num_particles=5)
    with pytest.raises(ValueError, match="ess_threshold"):
        smc(coin, FLIPS, num_particles=100, ess_threshold=1.5)
    with pytest.raises(ValueError, match="cannot rejuvenate"):
        smc(coin, FLIPS, num_particles=100, rejuvenate="goal")
    with pytest.raises(TypeError, match="callable"):
        smc(None, FLIPS)

    def no_steps():
        pyro.sample("k", dist.Categorical(THETA))

    with pytest.raises(ValueError, match="no observed site"):
        smc(no_steps, num_particles=100)
