"""People's judgments (models/btom/people.py) and the models held against them
(models/btom/people/against.py), checked against the authors' release and the published numbers
of Baker, Jara-Ettinger, Saxe & Tenenbaum (2017), Nature Human Behaviour 1:0064.

The release (clbaker/BToM, data files only) is read from ``$PPL_IGE_BTOM_RELEASE``, the
project's JSON data from ``$PPL_IGE_DATA`` (tests/conftest.py sets both); tests needing a
missing folder are skipped.
"""

import os
import shutil
from pathlib import Path

import numpy as np
import pytest

from ppl_ige.models.btom.data import load_exp1, load_exp2
from ppl_ige.models.btom.data.judgments import (
    CSV_COLUMNS,
    People,
    load_exp1_people,
    load_exp2_people,
    read_people_csv,
    write_people_csv,
)
from ppl_ige.models.btom.people.against import (
    best_beta,
    correlation_with_people,
    exp2_in_release_order,
    people_summary,
)

RELEASE = Path(os.environ.get("PPL_IGE_BTOM_RELEASE", "/nonexistent"))
DATA = Path(os.environ.get("PPL_IGE_DATA", "/nonexistent"))
EXP1_MAT = RELEASE / "BeliefDesireInference" / "data" / "human_data.mat"
EXP2_CSV = RELEASE / "WhatisWhere" / "Data" / "carts.csv"
ROUNDING = 0.015
"""The published correlations are rounded to 2 decimals."""


@pytest.fixture(scope="module")
def release() -> Path:
    if not (EXP1_MAT.is_file() and EXP2_CSV.is_file()):
        pytest.skip(f"the authors' release is not at {RELEASE} (set PPL_IGE_BTOM_RELEASE)")
    return RELEASE


@pytest.fixture(scope="module")
def data_dir() -> Path:
    if not (DATA / "exp1_reference_predictions.json").is_file():
        pytest.skip(f"the project's BToM data are not at {DATA} (set PPL_IGE_DATA)")
    return DATA


@pytest.fixture(scope="module")
def exp1(release) -> People:
    return load_exp1_people(release)


@pytest.fixture(scope="module")
def exp2(release) -> People:
    return load_exp2_people(release)


def test_exp1_loader_matches_the_files_stored_means(exp1):
    from scipy.io import loadmat

    mat = loadmat(EXP1_MAT)
    assert exp1.ratings["desire"].shape == (16, 78, 3) and exp1.ratings["belief"].shape == (16, 78, 3)
    assert np.isnan(exp1.ratings["desire"]).sum() == 69
    np.testing.assert_allclose(exp1.mean("desire"), mat["des_inf_mean"].T, atol=1e-12)
    np.testing.assert_allclose(people_summary(exp1, "belief", exp1.scenarios), mat["bel_inf_mean_norm"].T,
                               atol=1e-12)
    assert exp1.ratings["desire"][0, 0].tolist() == mat["des_inf"][:, 0, 0].tolist()


def test_exp1_loader_rejects_a_file_whose_means_disagree(release, tmp_path):
    from scipy.io import loadmat, savemat

    mat = {k: v for k, v in loadmat(EXP1_MAT).items() if not k.startswith("__")}
    mat["des_inf"] = mat["des_inf"].copy()
    mat["des_inf"][0, 5, 3] = 7 if mat["des_inf"][0, 5, 3] != 7 else 1
    target = tmp_path / "BeliefDesireInference" / "data"
    target.mkdir(parents=True)
    savemat(target / "human_data.mat", mat)
    with pytest.raises(ValueError, match="desire means computed from the ratings differ"):
        load_exp1_people(tmp_path)


def test_exp2_loader_matches_carts_mean(exp2):
    import pandas as pd

    stored = pd.read_csv(RELEASE / "WhatisWhere" / "Data" / "carts-mean.csv").to_numpy(float)
    assert exp2.ratings["world"].shape == (176, 19, 6)
    np.testing.assert_allclose(exp2.mean("world"), stored, atol=1e-4)
    first = pd.read_csv(EXP2_CSV).iloc[19 + 4]
    assert exp2.ratings["world"][1, 4].tolist() == first[["w1", "w2", "w3", "w4", "w5", "w6"]].tolist()


def test_exp2_loader_rejects_a_wrong_mean_file(release, tmp_path):
    folder = tmp_path / "WhatisWhere" / "Data"
    folder.mkdir(parents=True)
    shutil.copy(EXP2_CSV, folder / "carts.csv")
    lines = (RELEASE / "WhatisWhere" / "Data" / "carts-mean.csv").read_text().splitlines()
    lines[1], lines[2] = lines[2], lines[1]
    (folder / "carts-mean.csv").write_text("\n".join(lines) + "\n")
    with pytest.raises(ValueError, match="differ from the file's stored means"):
        load_exp2_people(tmp_path)


@pytest.mark.parametrize("which", ["exp1", "exp2"])
def test_long_csv_round_trip_is_exact(which, request, tmp_path):
    people = request.getfixturevalue(which)
    path = tmp_path / "people.csv"
    write_people_csv(people, path)
    back = read_people_csv(path)
    assert (back.experiment, back.scenarios, back.subjects, back.options) == \
        (people.experiment, people.scenarios, people.subjects, people.options)
    for quantity, array in people.ratings.items():
        np.testing.assert_array_equal(back.ratings[quantity], array)


def test_long_csv_keeps_fractional_ratings_exactly(tmp_path):
    ratings = np.array([[[0.1, 1 / 3, 2.0]], [[np.nan, 7.25, 1e-17]]])
    people = People(experiment=1, ratings={"desire": ratings}, scenarios=(5,),
                    options={"desire": ("K", "L", "M")}, subjects=("a", "b"))
    write_people_csv(people, tmp_path / "p.csv")
    back = read_people_csv(tmp_path / "p.csv")
    np.testing.assert_array_equal(back.ratings["desire"], ratings)
    assert back.scenarios == (5,) and back.subjects == ("a", "b")


GOOD = ["1,1,desire,1,s1,4", "1,1,desire,2,s1,5", "1,1,desire,3,s1,6",
        "1,1,desire,1,s2,1", "1,1,desire,2,s2,2", "1,1,desire,3,s2,3"]


HEADER = ",".join(CSV_COLUMNS)


@pytest.mark.parametrize("header, rows, message", [
    (HEADER.rsplit(",", 1)[0], [r.rsplit(",", 1)[0] for r in GOOD], "missing column.*rating"),
    (HEADER, GOOD[:-1] + ["1,1,desire,3,s2,high"], "line 7: rating 'high' is not a number"),
    (HEADER, GOOD + ["1,1,desire,2,s1,5"], "line 8: duplicate row"),
    (HEADER, GOOD[:-1], "ragged data: subject 's2' has no row for quantity desire, scenario 1, option 3"),
    (HEADER, GOOD[:-1] + ["1,1,desire,4,s2,3"], "option 1..3"),
    (HEADER, GOOD[:-1] + ["1,1,world,3,s2,3"], "quantity 'world' is not one of desire, belief"),
    (HEADER, GOOD[:-1] + ["2,1,world,3,s2,3"], "one experiment per file"),
    (HEADER, [], "no ratings"),
])
def test_bad_long_csv_is_a_one_line_value_error(header, rows, message, tmp_path):
    path = tmp_path / "bad.csv"
    path.write_text("\n".join([header] + rows) + "\n")
    with pytest.raises(ValueError, match=message) as error:
        read_people_csv(path)
    assert "\n" not in str(error.value)


def test_good_small_csv_reads(tmp_path):
    path = tmp_path / "good.csv"
    path.write_text("\n".join([",".join(CSV_COLUMNS)] + GOOD) + "\n")
    people = read_people_csv(path)
    assert people.ratings["desire"].tolist() == [[[4, 5, 6]], [[1, 2, 3]]]
    np.testing.assert_array_equal(people.mean("desire"), [[2.5, 3.5, 4.5]])


PUBLISHED_EXP1 = [("btom", "desire", 0.91), ("btom", "belief", 0.78),
                  ("no-cost", "desire", 0.75), ("no-cost", "belief", 0.10)]


@pytest.mark.parametrize("model, quantity, published", PUBLISHED_EXP1)
def test_exp1_published_correlations(model, quantity, published, exp1, data_dir):
    predictions = load_exp1(data_dir).reference_predictions(model, 2.5)[quantity]
    out = correlation_with_people(predictions, exp1, quantity, n_boot=200)
    assert abs(out["r"] - published) <= ROUNDING, out
    assert out["ci"][0] <= out["r"] <= out["ci"][1]
    assert out["n"] == 73 * 3


def test_exp1_true_belief_desire_in_published_range(exp1, data_dir):
    predictions = load_exp1(data_dir).reference_predictions("true-belief", 2.5)["desire"]
    r = correlation_with_people(predictions, exp1, "desire", n_boot=10)["r"]
    assert 0.66 - ROUNDING <= r <= 0.72 + ROUNDING


def test_exp1_true_belief_beliefs_about_zero(exp1, data_dir):
    """The paper reports TrueBelief's beliefs as uncorrelated with people's (about 0); the release's
    predictions give r = -0.022, so "about 0" is taken as |r| < 0.05."""
    predictions = load_exp1(data_dir).reference_predictions("true-belief", 2.5)["belief"]
    out = correlation_with_people(predictions, exp1, "belief", n_boot=200)
    assert abs(out["r"]) < 0.05, out
    assert out["ci"][0] < 0 < out["ci"][1]


def test_exp2_published_correlation(exp2, data_dir):
    data = load_exp2(data_dir)
    predictions = exp2_in_release_order(data.reference_predictions("btom", 1.5), data.stimuli)
    out = correlation_with_people(predictions, exp2, "world", n_boot=200)
    assert abs(out["r"] - 0.91) <= ROUNDING, out
    assert out["n"] == 19 * 6


def test_bootstrap_matches_a_plain_loop_over_resampled_subjects(exp1, data_dir):
    """The subjects-only percentile interval (the method before issue 27, still available) on the
    real ratings, with a missing answer; tests/models/btom/test_people_intervals.py checks the
    default, subjects and scenarios resampled, basic interval."""
    predictions = np.asarray(load_exp1(data_dir).reference_predictions("btom", 2.5)["belief"])
    scenarios = [s for s in exp1.scenarios if s not in (11, 12, 22, 71, 72)]
    out = correlation_with_people(predictions, exp1, "belief", scenarios, n_boot=50, seed=3,
                                  resample=("subjects",), method="percentile")
    rng = np.random.default_rng(3)
    draws = rng.integers(0, 16, size=(50, 16))
    rs = []
    for draw in draws:
        ratings = exp1.ratings["belief"][draw][:, np.array(scenarios) - 1]
        means = np.nanmean(ratings, axis=0) - 1
        means = means / means.sum(axis=1, keepdims=True)
        rs.append(np.corrcoef(means.ravel(), predictions[np.array(scenarios) - 1].ravel())[0, 1])
    np.testing.assert_allclose(out["ci"], np.percentile(rs, [2.5, 97.5]), rtol=1e-12)
    assert out == correlation_with_people(predictions, exp1, "belief", scenarios, n_boot=50, seed=3,
                                          resample=("subjects",), method="percentile")


def test_the_published_r_sits_inside_its_basic_interval_not_at_its_top(exp1, data_dir):
    """The issue's finding: with subjects resampled, Experiment 1's r sat at the 74th-80th
    percentile of its bootstrap and the percentile interval hugged its upper end. The basic
    interval reflects that: r is below its interval's midpoint (the population's r, with every
    person, is higher than 16 people's)."""
    for quantity in ("desire", "belief"):
        predictions = load_exp1(data_dir).reference_predictions("btom", 2.5)[quantity]
        out = correlation_with_people(predictions, exp1, quantity, n_boot=1000)
        lo, hi = out["ci"]
        assert lo < out["r"] < (lo + hi) / 2 and out["boot_rank"] > 0.6, out


def test_best_beta_over_the_reference_grid(exp1, data_dir):
    data = load_exp1(data_dir)
    grid = {b: data.reference_predictions("btom", b)["belief"] for b in data.reference["beta_values"]}
    out = best_beta(grid, exp1, "belief", n_boot=200)
    assert out["r"] == max(out["r_by_beta"].values())
    assert out["r_by_beta"][out["beta"]] == out["r"]
    assert out["ci"][0] <= out["beta"] <= out["ci"][1]
    assert abs(out["r_by_beta"][2.5] - 0.78) <= ROUNDING
