"""The correlation with people corrected for the subjects' noise in people's summaries (issue 27,
:mod:`models.btom.people.attenuation`), on synthetic people: no data needed.

- for a mean without missing answers the reliability is the two-way ANOVA's ICC(C, k);
- the normalized summary's jackknife is a literal delete-one-subject loop (missing answers and
  subjects drawn twice included);
- where the reliability is known in closed form, the estimate finds it and the corrected r finds
  the population's r that the observed r misses;
- the corrected interval covers the population's r about 95% of the time on a belief-like
  design where the observed r's basic interval falls short.
"""

import numpy as np
import pytest

from ppl_ige.models.btom.people import attenuation as at
from ppl_ige.models.btom.people import synthetic as ps
from ppl_ige.models.btom.people.against import correlation_with_people, people_summary, weighted_pearson

BELIEF_LIKE = ps.RatingModel(intercept=2.5, slope=4.0, slope_sd=2.5, subject_sd=0.5, scenario_sd=0.4,
                             noise_sd=1.2)
"""As in test_people_intervals.py: near the moment estimates from Experiment 1's beliefs."""


@pytest.fixture(scope="module")
def pool() -> np.ndarray:
    return np.random.default_rng(0).dirichlet([1.0, 1.0, 1.0], size=60)


def test_the_reliability_of_a_mean_is_the_anova_icc(pool):
    people = ps.synthetic_people(pool, BELIEF_LIKE, 12, np.random.default_rng(1))
    y = people.ratings["desire"].reshape(12, -1)                      # (subjects, cells)
    n, c = y.shape
    resid = y - y.mean(axis=1, keepdims=True) - y.mean(axis=0) + y.mean()
    ms_res = (resid**2).sum() / ((n - 1) * (c - 1))
    ms_cells = n * ((y.mean(axis=0) - y.mean()) ** 2).sum() / (c - 1)
    rel, boot = at.bootstrap_reliability(people, "desire", people.scenarios, 0, 0)
    assert rel == pytest.approx(1 - ms_res / ms_cells, abs=1e-12)
    assert boot.shape == (0,)


def _literal_jackknife(ratings, bottom):
    """Delete-one jackknife variance of the normalized means, by a loop over subjects."""
    n = len(ratings)

    def summary(rows):
        means = np.nanmean(ratings[rows], axis=0) - bottom
        return means / means.sum(axis=-1, keepdims=True)

    leave = np.array([summary([j for j in range(n) if j != i]) for i in range(n)])
    return (n - 1) / n * ((leave - leave.mean(axis=0)) ** 2).sum(axis=0)


def test_the_normalized_jackknife_is_a_loop_over_deleted_subjects(pool):
    ratings = np.array(ps.synthetic_people(pool[:15], BELIEF_LIKE, 7, np.random.default_rng(2),
                                           quantity="belief").ratings["belief"])
    ratings[0, 3, 1] = ratings[4, 9, 2] = np.nan
    draws = np.array([0, 0, 2, 3, 3, 3, 6])                           # a resample: 0 twice, 3 thrice
    weights = np.vstack([np.ones(7), np.bincount(draws, minlength=7)])
    got = at.summary_error_variance(ratings, weights, 1, "belief")
    assert got[0] == pytest.approx(_literal_jackknife(ratings, 1.0), abs=1e-12)
    assert got[1] == pytest.approx(_literal_jackknife(ratings[draws], 1.0), abs=1e-12)


def test_a_known_reliability_and_the_population_r_are_recovered(pool):
    """Ratings c + b m + v + u_i + e (no slope spread): the cells' reliability is
    var(b m + v) / (var(b m + v) + sd_e^2 / n) and the population's r is the closed form of
    :func:`.people.synthetic.true_correlation`; 40 data sets of 10 subjects x 120 scenarios."""
    params = ps.RatingModel(intercept=1.0, slope=3.0, slope_sd=0.0, subject_sd=0.8, scenario_sd=0.4,
                            noise_sd=1.5)
    truth = ps.true_correlation(pool, params, n_mc=0)
    signal = params.slope**2 * pool.var() + params.scenario_sd**2
    known = signal / (signal + params.noise_sd**2 / 10)
    rels, observed, corrected = [], [], []
    for d in range(40):
        rng = np.random.default_rng([3, d])
        m = pool[rng.integers(0, len(pool), 120)]
        people = ps.synthetic_people(m, params, 10, rng)
        r = float(weighted_pearson(people_summary(people, "desire", people.scenarios).ravel(), m.ravel()))
        rel, _ = at.bootstrap_reliability(people, "desire", people.scenarios, 0, 0)
        rels.append(rel)
        observed.append(r)
        corrected.append(float(at.corrected_r(r, rel)))
    assert known == pytest.approx(0.7333, abs=1e-4)
    assert np.mean(rels) == pytest.approx(known, abs=0.008)         # measured 0.7292
    assert np.mean(observed) < truth - 0.1                           # measured 0.734 against 0.861
    assert np.mean(corrected) == pytest.approx(truth, abs=0.005)     # measured 0.8601


def test_correlation_with_people_reports_the_corrected_r_beside_r(pool):
    people = ps.synthetic_people(pool, BELIEF_LIKE, 16, np.random.default_rng(4), quantity="belief")
    out = correlation_with_people(pool, people, "belief", people.scenarios, n_boot=200, seed=1)
    assert out["r_corrected"] == pytest.approx(out["r"] / np.sqrt(out["reliability"]), abs=1e-12)
    assert 0 < out["reliability"] < 1 and out["r_corrected"] > out["r"]
    lo, hi = out["ci_corrected"]
    assert lo < out["r_corrected"] < hi
    none = correlation_with_people(pool, people, "belief", people.scenarios, n_boot=0)
    assert none["ci_corrected"] is None and none["r_corrected"] == pytest.approx(out["r_corrected"])
    assert at.corrected_r(0.5, 0.0) != at.corrected_r(0.5, 0.0)      # NaN where rel <= 0


def test_split_half_agrees_with_the_jackknife(pool):
    people = ps.synthetic_people(pool, BELIEF_LIKE, 16, np.random.default_rng(5), quantity="belief")
    rel, _ = at.bootstrap_reliability(people, "belief", people.scenarios, 0, 0)
    half = at.split_half_reliability(people, "belief", people.scenarios, splits=300)
    assert half["range"][0] < half["reliability"] < half["range"][1]
    assert half["reliability"] == pytest.approx(rel, abs=0.03)


def test_the_corrected_interval_covers_the_population_r(pool):
    """200 belief-like experiments of 16 subjects x 60 scenarios, 300 resamples: the corrected
    basic interval holds the truth in 0.975 of them (seed 0), missing below in 0.015; the observed
    r's basic interval misses below in 0.05 (it sits on an attenuated estimate: mean r 0.900, the
    corrected 0.937, the truth 0.937)."""
    out = ps.coverage(pool, BELIEF_LIKE, n_subjects=16, n_scenarios=60, n_datasets=200, n_boot=300,
                      experiment=1, quantity="belief", intervals=("two-way basic", "two-way corrected basic"))
    cover = out["intervals"]["two-way corrected basic"]["coverage"]
    assert abs(out["mean_r_corrected"] - out["truth"]) < abs(out["mean_r"] - out["truth"]) / 3, out
    assert 0.93 <= cover <= 0.99, out
    assert out["intervals"]["two-way corrected basic"]["low"] < out["intervals"]["two-way basic"]["low"], out
