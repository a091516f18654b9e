"""``ppl_ige.inference.enumerate`` against brute-force sums."""

import itertools
import math

import pyro
import pyro.distributions as dist
import pytest
import torch
from pyro import poutine

from ppl_ige.inference import Posterior, enumerate_posterior

PRIOR = torch.tensor([0.2, 0.3, 0.5])
MU = torch.tensor([-1.0, 0.0, 1.0])
YS = torch.tensor([0.5, 0.8, float("nan"), 1.2])
TRANS = torch.tensor([[0.9, 0.1], [0.2, 0.8]])


def global_model(ys):
    g = pyro.sample("g", dist.Categorical(PRIOR))
    for t, y in enumerate(ys):
        seen = bool(torch.isfinite(y))
        with poutine.mask(mask=torch.tensor(seen)):
            pyro.sample(f"y_{t}", dist.Normal(MU[g], 1.0), obs=y if seen else torch.tensor(0.0))


def hmm(ys):
    w = pyro.sample("w", dist.Categorical(torch.tensor([0.5, 0.5])))
    z = pyro.sample("z_0", dist.Categorical(torch.tensor([0.5, 0.5])))
    for t in pyro.markov(range(len(ys))):
        z = pyro.sample(f"z_{t + 1}", dist.Categorical(TRANS[z]))
        pyro.sample(f"y_{t}", dist.Normal(torch.tensor([-1.0, 1.0])[z] * (1 + w), 1.0), obs=ys[t])


def test_global_latent_matches_closed_form_at_every_step():
    post = enumerate_posterior(global_model, YS)
    assert isinstance(post, Posterior)
    assert post.step_names == ["y_0", "y_1", "y_2", "y_3"]
    lp = PRIOR.log().clone()
    for t, y in enumerate(YS):
        if torch.isfinite(y):
            lp = lp + dist.Normal(MU, 1.0).log_prob(y)
        assert torch.allclose(post.step_probs("g")[t], torch.softmax(lp, 0), atol=1e-6)
        assert math.isclose(float(post.step_log_evidence[t]), float(lp.logsumexp(0)), rel_tol=1e-6)
    assert torch.allclose(post.probs("g").sum(), torch.tensor(1.0))
    assert math.isclose(float(post.mean("g")), float((torch.softmax(lp, 0) * torch.arange(3.0)).sum()),
                        rel_tol=1e-6)
    assert int(post.map("g")) == int(lp.argmax())


def brute_force_hmm(ys, n):
    totals = torch.zeros(2, dtype=torch.float64)
    for w in (0, 1):
        for zs in itertools.product([0, 1], repeat=n + 1):
            p = 0.25
            for t in range(n):
                p *= float(TRANS[zs[t], zs[t + 1]])
                mean = torch.tensor([-1.0, 1.0])[zs[t + 1]] * (1 + w)
                p *= float(dist.Normal(mean, 1.0).log_prob(ys[t]).exp())
            totals[w] += p
    return totals / totals.sum(), math.log(float(totals.sum()))


def test_markov_chain_contracted_exactly_at_every_step():
    ys = torch.tensor([0.5, 1.8, 1.2])
    post = enumerate_posterior(hmm, ys)
    for t in range(3):
        probs, log_z = brute_force_hmm(ys, t + 1)
        assert torch.allclose(post.step_probs("w")[t].double(), probs, atol=1e-5)
        assert math.isclose(float(post.step_log_evidence[t]), log_z, rel_tol=1e-5)
    assert math.isclose(post.log_evidence, brute_force_hmm(ys, 3)[1], rel_tol=1e-5)


def test_continuous_latent_is_rejected_with_a_clear_message():
    def model():
        x = pyro.sample("x", dist.Normal(0.0, 1.0))
        pyro.sample("y", dist.Normal(x, 1.0), obs=torch.tensor(0.3))

    with pytest.raises(ValueError, match="cannot be enumerated"):
        enumerate_posterior(model)


def test_model_without_latents_is_rejected():
    with pytest.raises(ValueError, match="no discrete latent"):
        enumerate_posterior(lambda: pyro.sample("y", dist.Normal(0.0, 1.0), obs=torch.tensor(0.0)))
    with pytest.raises(TypeError, match="callable"):
        enumerate_posterior(3)


def test_plated_observations_are_contracted():
    def model(ys):
        g = pyro.sample("g", dist.Categorical(torch.ones(2) / 2))
        with pyro.plate("data", len(ys)):
            pyro.sample("y", dist.Normal(torch.tensor([0.0, 1.0])[g], 1.0), obs=ys)

    ys = torch.tensor([0.9, 1.1, 0.7])
    lp = dist.Normal(torch.tensor([0.0, 1.0]).unsqueeze(-1), 1.0).log_prob(ys).sum(-1)
    post = enumerate_posterior(model, ys)
    assert torch.allclose(post.probs("g"), torch.softmax(lp, 0), atol=1e-6)
    assert math.isclose(post.log_evidence, float((lp + math.log(0.5)).logsumexp(0)), rel_tol=1e-6)


def test_the_old_name_warns_and_names_the_new_one():
    import ppl_ige.inference as inference

    new = r"ppl_ige\.inference\.enumerate is deprecated: use ppl_ige\.inference\.enumerate_posterior"
    with pytest.warns(DeprecationWarning, match=new):
        old = inference.enumerate
    assert old is enumerate_posterior
