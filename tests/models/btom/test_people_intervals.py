"""The intervals and the out-of-sample beta of models against people (issue 27), on synthetic
people whose truth is known: no data needed.

- the crossed bootstrap (subjects and scenarios resampled together, counts as weights) equals a
  literal loop that resamples rows and columns of the ratings;
- its basic interval covers the true r about 95% of the time where the truth is known
  (:mod:`models.btom.people.synthetic`), where the pre-issue interval (subjects only,
  percentile) does not;
- ``n_boot = 0`` means no interval;
- the cross-validated beta is scored on subjects and scenarios it was not fitted to.
"""

import numpy as np
import pytest

from ppl_ige.models.btom.people import synthetic as ps
from ppl_ige.models.btom.people.against import (
    best_beta,
    bootstrap_summaries,
    correlation_with_people,
    weighted_pearson,
)
from ppl_ige.models.btom.people.cv import cross_validated_beta, scenario_folds, subject_halves

DESIRE_LIKE = ps.RatingModel(intercept=1.0, slope=5.0, slope_sd=1.5, subject_sd=0.5, scenario_sd=0.5,
                             noise_sd=1.1)
"""Near the moment estimates from Experiment 1's desires (benchmarks/bench_people.py prints them)."""
BELIEF_LIKE = ps.RatingModel(intercept=2.5, slope=4.0, slope_sd=2.5, subject_sd=0.5, scenario_sd=0.4,
                             noise_sd=1.2)


@pytest.fixture(scope="module")
def pool() -> np.ndarray:
    """60 scenarios' predictions of three options (probability vectors), the model's pool."""
    return np.random.default_rng(0).dirichlet([1.0, 1.0, 1.0], size=60)


def test_weighted_pearson_is_pearson_of_the_repeated_values():
    rng = np.random.default_rng(1)
    x, y = rng.normal(size=12), rng.normal(size=12)
    counts = rng.integers(0, 4, size=12)
    expected = np.corrcoef(np.repeat(x, counts), np.repeat(y, counts))[0, 1]
    assert weighted_pearson(x, y, counts) == pytest.approx(expected, abs=1e-12)
    assert weighted_pearson(x, y) == pytest.approx(np.corrcoef(x, y)[0, 1], abs=1e-12)


def test_the_crossed_bootstrap_is_a_loop_over_resampled_subjects_and_scenarios(pool):
    m = pool[:20]
    people = ps.synthetic_people(m, BELIEF_LIKE, 9, np.random.default_rng(2), quantity="belief")
    out = correlation_with_people(m, people, "belief", people.scenarios, n_boot=40, seed=5, method="basic")
    subjects = np.random.default_rng(5).integers(0, 9, size=(40, 9))
    scenarios = np.random.default_rng([5, 1]).integers(0, 20, size=(40, 20))
    ratings = people.ratings["belief"]

    def r_of(rows, cols):
        means = ratings[rows][:, cols].mean(axis=0) - 1.0
        means = means / means.sum(axis=1, keepdims=True)
        return np.corrcoef(means.ravel(), m[cols].ravel())[0, 1]

    r_hat = r_of(np.arange(9), np.arange(20))
    z = np.arctanh([r_of(rows, cols) for rows, cols in zip(subjects, scenarios)])
    lo, hi = np.tanh(2 * np.arctanh(r_hat) - np.percentile(z, [97.5, 2.5]))
    assert out["r"] == pytest.approx(r_hat, abs=1e-12)
    assert out["ci"] == pytest.approx((lo, hi), abs=1e-10)
    assert out["boot_rank"] == pytest.approx(np.mean(np.tanh(z) < r_hat))


def test_no_resamples_no_interval(pool):
    people = ps.synthetic_people(pool, DESIRE_LIKE, 6, np.random.default_rng(3))
    out = correlation_with_people(pool, people, "desire", people.scenarios, n_boot=0)
    assert out["ci"] is None and out["boot_rank"] is None and -1 <= out["r"] <= 1
    point, boot = bootstrap_summaries(people, "desire", people.scenarios, 0, 0)
    assert boot.shape == (0, 60, 3)
    grid = {b: pool ** (b / 2) for b in (1.0, 2.0, 3.0)}
    fit = best_beta(grid, people, "desire", people.scenarios, n_boot=0)
    assert fit["ci"] is None and fit["beta"] in grid
    with pytest.raises(ValueError, match="n_boot"):
        correlation_with_people(pool, people, "desire", people.scenarios, n_boot=-1)


def test_the_true_r_by_monte_carlo_matches_the_closed_form(pool):
    closed = ps.true_correlation(pool, DESIRE_LIKE, n_mc=0)
    assert ps.true_correlation(pool, DESIRE_LIKE, n_mc=400_000) == pytest.approx(closed, abs=2e-3)
    with pytest.raises(ValueError, match="closed form"):
        ps.true_correlation(pool, BELIEF_LIKE, quantity="belief", n_mc=0)


def test_the_moment_estimates_recover_a_known_rating_model(pool):
    people = ps.synthetic_people(np.tile(pool, (4, 1)), DESIRE_LIKE, 300, np.random.default_rng(4))
    got = ps.noise_levels(people.ratings["desire"], np.tile(pool, (4, 1)))
    for name, want in vars(DESIRE_LIKE).items():
        assert getattr(got, name) == pytest.approx(want, rel=0.12, abs=0.05), name


@pytest.mark.parametrize("params, quantity, experiment, n_subjects", [
    (DESIRE_LIKE, "desire", 1, 16), (BELIEF_LIKE, "belief", 1, 16),
    (ps.RatingModel(2.6, 11.0, 4.2, 0.9, 1.0, 2.3), "world", 2, 100)])
def test_the_basic_interval_covers_the_true_r(pool, params, quantity, experiment, n_subjects):
    """200 synthetic experiments of 16 subjects x 60 scenarios (Experiment 2-like: 100 x 19 of six
    options): the crossed basic interval holds the truth in 90-99% (measured 0.935-0.965 in the
    first two, seeds 0-1); subjects-only percentile intervals, the method before issue 27, far less
    often (0.19-0.25 measured)."""
    if experiment == 2:
        pool = np.random.default_rng(5).dirichlet(np.ones(6), size=19)
    out = ps.coverage(pool, params, n_subjects=n_subjects, n_scenarios=len(pool), n_datasets=200, n_boot=300,
                      experiment=experiment, quantity=quantity,
                      intervals=("two-way basic", "subjects percentile"))
    assert 0.90 <= out["intervals"]["two-way basic"]["coverage"] <= 0.99, out
    assert out["intervals"]["subjects percentile"]["coverage"] < 0.6, out


def test_subject_halves_and_scenario_folds():
    pairs = subject_halves(16, splits=3, seed=0)
    assert len(pairs) == 6
    for tuning, evaluation in pairs:
        assert len(tuning) == len(evaluation) == 8 and not set(tuning) & set(evaluation)
        assert sorted([*tuning, *evaluation]) == list(range(16))
    assert all((a == b).all() for (a, _), (b, _) in zip(pairs, subject_halves(16, splits=3, seed=0)))
    assert scenario_folds([3, 4, 5]) == [[3], [4], [5]]
    with pytest.raises(ValueError, match="partition"):
        scenario_folds([3, 4, 5], [[3], [4]])


def test_the_cross_validated_beta_scores_held_out_people(pool):
    """People generated from the predictions at beta 2: the fits pick 2 or a neighbour, and the
    held-out r of one split is recomputed by hand from the evaluation half's plain means."""
    grid = {b: pool ** b / (pool ** b).sum(axis=1, keepdims=True) for b in (0.5, 1.0, 2.0, 4.0, 8.0)}
    people = ps.synthetic_people(grid[2.0], BELIEF_LIKE, 16, np.random.default_rng(6), quantity="belief")
    cv = cross_validated_beta(grid, people, "belief", people.scenarios, splits=4, fixed=grid[1.0])
    assert np.mean([b in (1.0, 2.0, 4.0) for b in cv["subjects"]["betas"]]) >= 0.9
    assert np.mean([b in (1.0, 2.0, 4.0) for b in cv["both"]["betas"]]) >= 0.9

    tuning, evaluation = subject_halves(16, splits=4)[0]
    ratings = people.ratings["belief"]

    def means(subjects):
        m = ratings[subjects].mean(axis=0) - 1.0
        return (m / m.sum(axis=1, keepdims=True)).ravel()

    fitted = max(grid, key=lambda b: np.corrcoef(grid[b].ravel(), means(tuning))[0, 1])
    first = np.corrcoef(grid[fitted].ravel(), means(evaluation))[0, 1]
    assert cv["subjects"]["betas"][0] == fitted
    values = [np.corrcoef(grid[b].ravel(), means(e))[0, 1]
              for b, (_, e) in zip(cv["subjects"]["betas"], subject_halves(16, splits=4))]
    assert first == pytest.approx(values[0])
    assert cv["subjects"]["r"] == pytest.approx(np.median(values), abs=1e-12)
    assert cv["subjects"]["r_fixed"] == pytest.approx(
        np.median([np.corrcoef(grid[1.0].ravel(), means(e))[0, 1] for _, e in subject_halves(16, splits=4)]))
    assert cv["subjects"]["range"][0] <= cv["subjects"]["r"] <= cv["subjects"]["range"][1]
