"""The basic-t interval's pieces (issue 27: Experiment 2's 19 scenarios): the crossed design's
delete-one jackknife against a literal loop, Satterthwaite's degrees of freedom against closed
forms, the t percentiles against a published table value, and the interval's coverage where the
true r is known. No data needed.
"""

import numpy as np
import pytest

from ppl_ige.models.btom.people import synthetic as ps
from ppl_ige.models.btom.people.against import correlation_with_people
from ppl_ige.models.btom.people.resampling import crossed_jackknife_z, satterthwaite_df, t_percentiles

BELIEF_LIKE = ps.RatingModel(intercept=2.5, slope=4.0, slope_sd=2.5, subject_sd=0.5, scenario_sd=0.4,
                             noise_sd=1.2)


def _belief_people(n_subjects=7, n_scenarios=9, seed=0):
    m = np.random.default_rng(seed).dirichlet(np.ones(3), size=n_scenarios)
    rng = np.random.default_rng(seed + 1)
    people = ps.synthetic_people(m, BELIEF_LIKE, n_subjects, rng, quantity="belief")
    ratings = np.array(people.ratings["belief"])
    ratings[2, 4, 1] = np.nan                                     # a missing answer
    return m, type(people)(**{**vars(people), "ratings": {"belief": ratings}})


def test_the_jackknife_leaves_out_each_subject_and_each_scenario():
    m, people = _belief_people()
    ratings = people.ratings["belief"]

    def z_of(rows, cols):
        means = np.nanmean(ratings[rows][:, cols], axis=0) - 1.0
        means = means / means.sum(axis=1, keepdims=True)
        return np.arctanh(np.corrcoef(means.ravel(), m[cols].ravel())[0, 1])

    everyone, every_scenario = np.arange(7), np.arange(9)
    subjects, scenarios = crossed_jackknife_z(people, "belief", people.scenarios, m.ravel())
    assert subjects == pytest.approx([z_of(np.delete(everyone, i), every_scenario) for i in range(7)],
                                     abs=1e-12)
    assert scenarios == pytest.approx([z_of(everyone, np.delete(every_scenario, j)) for j in range(9)],
                                      abs=1e-12)
    with pytest.raises(ValueError, match="at least 2"):
        crossed_jackknife_z(people, "belief", people.scenarios[:1], m[:1].ravel())


def test_satterthwaite_degrees_of_freedom_closed_forms():
    rng = np.random.default_rng(3)
    x = rng.normal(size=19)
    leave_one_out = (x.sum() - x) / 18
    nu, variance = satterthwaite_df([leave_one_out])
    # the jackknife variance of a mean is the sample variance over n (Efron & Stein 1981), on n - 1 df
    assert variance == pytest.approx(x.var(ddof=1) / 19, rel=1e-12)
    assert nu == pytest.approx(18.0, rel=1e-12)
    # a factor without spread adds nothing; two factors of equal variance and size double the df
    assert satterthwaite_df([leave_one_out, np.full(40, 0.3)])[0] == pytest.approx(18.0, rel=1e-12)
    assert satterthwaite_df([leave_one_out, leave_one_out + 1.0])[0] == pytest.approx(36.0, rel=1e-12)
    assert satterthwaite_df([np.zeros(5), np.zeros(7)])[0] == np.inf


def test_t_percentiles_against_the_table():
    from scipy.stats import norm

    # t_0.975 on 18 df is 2.101 (Fisher & Yates' table); on infinitely many, the normal 1.960
    assert norm.ppf(t_percentiles(18.0)[1] / 100) == pytest.approx(2.101, abs=5e-4)
    assert t_percentiles(np.inf) == pytest.approx([2.5, 97.5], abs=1e-12)
    with pytest.raises(ValueError, match="positive"):
        t_percentiles(0.0)


def test_basic_t_widens_the_basic_interval_by_the_subjects_df():
    m, people = _belief_people(n_subjects=12, n_scenarios=15, seed=4)
    basic = correlation_with_people(m, people, "belief", people.scenarios, n_boot=400, seed=2,
                                    resample=("subjects",), method="basic")
    wide = correlation_with_people(m, people, "belief", people.scenarios, n_boot=400, seed=2,
                                   resample=("subjects",))                 # the default, basic-t
    assert wide["nu"] == pytest.approx(11.0, rel=1e-12)          # one factor of 12 levels
    assert wide["r"] == basic["r"]
    assert wide["ci"][0] < basic["ci"][0] <= basic["ci"][1] < wide["ci"][1]
    (lo, hi), (wide_lo, wide_hi) = basic["ci_corrected"], wide["ci_corrected"]
    assert wide_lo < lo < hi < wide_hi
    both = correlation_with_people(m, people, "belief", people.scenarios, n_boot=400, seed=2,
                                   method="basic-t")
    assert 11.0 <= both["nu"] <= 11.0 + 14.0            # between the smaller factor's df and their sum


def test_basic_t_covers_with_few_scenarios():
    """Experiment 2's design (100 subjects x 19 scenarios of six options), 300 data sets: the
    basic-t intervals hold the true r near 95 % (measured: corrected basic-t 0.953, basic-t 0.943,
    against basic 0.933 and corrected basic 0.943 on the same resamples; Monte-Carlo se 0.013)."""
    pool = np.random.default_rng(5).dirichlet(np.ones(6), size=19)
    out = ps.coverage(pool, ps.RatingModel(2.6, 11.0, 4.2, 0.9, 1.0, 2.3), n_subjects=100, n_scenarios=19,
                      n_datasets=300, n_boot=300, experiment=2, quantity="world",
                      intervals=("two-way basic-t", "two-way corrected basic-t"))
    got = {k: v["coverage"] for k, v in out["intervals"].items()}
    assert 0.925 <= got["two-way corrected basic-t"] <= 0.98, got
    assert 0.915 <= got["two-way basic-t"] <= 0.98, got
