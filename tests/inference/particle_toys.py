"""Small models with closed-form posteriors, shared by the importance-sampling and SMC tests."""

import itertools
import math

import pyro
import pyro.distributions as dist
import torch

THETA = torch.tensor([0.1, 0.3, 0.5, 0.7, 0.9], dtype=torch.float64)
FLIPS = torch.tensor([1.0, 1.0, 0.0, 1.0, 1.0, 1.0, 0.0, 1.0], dtype=torch.float64)


def coin(flips):
    """Which of five coins: a static discrete latent, one observed flip per step."""
    k = pyro.sample("k", dist.Categorical(torch.full((5,), 0.2, dtype=torch.float64)))
    for t in range(len(flips)):
        pyro.sample(f"flip_{t}", dist.Bernoulli(THETA[k]), obs=flips[t])


def coin_closed_form(flips):
    """(T, 5) posterior after each flip and (T,) log evidence, by Bayes' rule."""
    lik = torch.where(flips[:, None] > 0, THETA, 1 - THETA).log().cumsum(0) + math.log(0.2)
    return torch.softmax(lik, -1), lik.logsumexp(-1)


def tv(p, q):
    """Total variation distance over the last dimension."""
    p, q = (torch.as_tensor(x, dtype=torch.float64) for x in (p, q))
    return 0.5 * (p - q).abs().sum(-1)


Y_GAUSS = torch.tensor([0.9, 1.4, 0.2, 1.1, 0.7], dtype=torch.float64)
PRIOR_SD, NOISE_SD = 1.0, 0.5


def gaussian_mean(y):
    """mu ~ N(0, 1), y_t ~ N(mu, 0.5^2): a continuous latent with a conjugate closed form."""
    mu = pyro.sample("mu", dist.Normal(torch.tensor(0.0, dtype=torch.float64), PRIOR_SD))
    for t in range(len(y)):
        pyro.sample(f"y_{t}", dist.Normal(mu, NOISE_SD), obs=y[t])


def gaussian_closed_form(y):
    n = len(y)
    precision = 1 / PRIOR_SD**2 + n / NOISE_SD**2
    mean = (y.sum() / NOISE_SD**2) / precision
    cov = PRIOR_SD**2 * torch.ones(n, n, dtype=torch.float64)
    cov = cov + NOISE_SD**2 * torch.eye(n, dtype=torch.float64)
    log_ev = dist.MultivariateNormal(torch.zeros(n, dtype=torch.float64), cov).log_prob(y)
    return float(mean), precision ** -0.5, float(log_ev)


MUS = torch.tensor([-1.0, 0.0, 1.5], dtype=torch.float64)
Y_PLATE = torch.tensor([1.2, -0.4, 2.3, 0.9], dtype=torch.float64)


def plated(y):
    """A global class k and, in a plate over data points, a per-point offset z_i."""
    k = pyro.sample("k", dist.Categorical(torch.tensor([0.5, 0.3, 0.2], dtype=torch.float64)))
    with pyro.plate("data", len(y)):
        z = pyro.sample("z", dist.Bernoulli(torch.tensor(0.3, dtype=torch.float64)))
        pyro.sample("y", dist.Normal(MUS[k] + z, 0.7), obs=y)


def plated_brute_force(y):
    """Marginals of k (3,) and z (4, 2) and log evidence over all 3 * 2^4 joint values."""
    joint = {}
    for k in range(3):
        for z in itertools.product([0, 1], repeat=len(y)):
            zt = torch.tensor(z, dtype=torch.float64)
            lp = math.log([0.5, 0.3, 0.2][k]) + dist.Bernoulli(torch.tensor(0.3)).log_prob(zt.float()).sum()
            lp = lp + dist.Normal(MUS[k] + zt, 0.7).log_prob(y).sum()
            joint[(k, z)] = float(lp)
    lps = torch.tensor(list(joint.values()), dtype=torch.float64)
    w = torch.softmax(lps, 0)
    pk = torch.zeros(3, dtype=torch.float64)
    pz = torch.zeros(len(y), 2, dtype=torch.float64)
    for wi, (k, z) in zip(w, joint):
        pk[k] += wi
        for i, zi in enumerate(z):
            pz[i, zi] += wi
    return pk, pz, float(lps.logsumexp(0))


A = torch.tensor([[0.8, 0.2], [0.3, 0.7]], dtype=torch.float64)
B = torch.tensor([[0.9, 0.1], [0.2, 0.8]], dtype=torch.float64)
Y_HMM = torch.tensor([0, 0, 1, 1, 1, 0, 1, 1])


def hmm(ys):
    """A two-state hidden Markov chain: latents between the steps."""
    z = pyro.sample("z_0", dist.Categorical(torch.tensor([0.5, 0.5], dtype=torch.float64)))
    for t in pyro.markov(range(len(ys))):
        if t > 0:
            z = pyro.sample(f"z_{t}", dist.Categorical(A[z]))
        pyro.sample(f"y_{t}", dist.Categorical(B[z]), obs=ys[t])


def hmm_brute_force(ys):
    """Marginals (T, 2) of every z_t, and the (T,) log evidence of each prefix, over all 2^T paths."""
    T = len(ys)
    paths = torch.tensor(list(itertools.product([0, 1], repeat=T)))
    lp = torch.full((len(paths),), math.log(0.5), dtype=torch.float64)
    prefix = []
    for t in range(T):
        if t > 0:
            lp = lp + A[paths[:, t - 1], paths[:, t]].log()
        lp = lp + B[paths[:, t], ys[t]].log()
        prefix.append(lp.clone())
    w = torch.softmax(lp, 0)
    marg = torch.stack([torch.stack([w[paths[:, t] == v].sum() for v in (0, 1)]) for t in range(T)])
    # the evidence of y_0..t sums each path's first t+1 factors over distinct prefixes only
    ev = []
    for t in range(T):
        keys = paths[:, : t + 1]
        seen, tot = set(), []
        for i, key in enumerate(map(tuple, keys.tolist())):
            if key not in seen:
                seen.add(key)
                tot.append(prefix[t][i])
        ev.append(torch.stack(tot).logsumexp(0))
    return marg, torch.stack(ev)


