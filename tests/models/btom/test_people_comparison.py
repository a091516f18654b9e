"""The models held against people (Baker et al. 2017): the project's own BToM, TrueBelief and
NoCost reproduce the published correlations with people, the lesions fail where the paper says,
the scenario groups reproduce the release's group means, and ``ppl-ige food-trucks
--compare-people`` keeps its JSON and error contract."""

from __future__ import annotations

import csv
import json
import os
from pathlib import Path

import numpy as np
import pytest
import scipy.io

from ppl_ige.models.btom.data import load_exp1, load_exp2, load_motion_heuristic, load_people
from ppl_ige.models.btom.data.fetch import fetch_release
from ppl_ige.models.btom.data.release import STIMULI_MAT
from ppl_ige.models.btom.people.against import correlation_with_people, people_summary
from ppl_ige.models.btom.people.comparison import EXP1_GROUPS, compare_with_people, model_predictions
from ppl_ige.models.cli import main

RELEASE_DIR = Path(os.environ.get("PPL_IGE_BTOM_RELEASE", "/nonexistent"))
pytestmark = pytest.mark.skipif(not (RELEASE_DIR / STIMULI_MAT).is_file(),
                                reason="no BToM release at $PPL_IGE_BTOM_RELEASE")


@pytest.fixture(scope="module")
def converted(tmp_path_factory) -> Path:
    """The release converted as ``ppl-ige data fetch --from`` does."""
    return fetch_release(tmp_path_factory.mktemp("data") / "btom", source=RELEASE_DIR, progress=False)


@pytest.fixture(scope="module")
def exp1_comparison(converted, plans):
    """Experiment 1, the three models and the motion heuristic, on a two-beta grid."""
    data = load_exp1(converted)
    return compare_with_people(1, load_people(1, converted), data, betas=(2.0, 2.5), n_boot=300,
                               motion_heuristic=load_motion_heuristic(1, converted), store=plans)


def test_the_seven_groups_give_the_releases_group_means():
    human = scipy.io.loadmat(RELEASE_DIR / "BeliefDesireInference/data/human_data.mat")
    btom = scipy.io.loadmat(RELEASE_DIR / "BeliefDesireInference/data/btom_results_complete.mat")
    analysed = [s for s in range(1, 79) if s not in (11, 12, 22, 71, 72)]
    assert sorted(s for g in EXP1_GROUPS for s in g) == analysed
    for mean, group_mean in ((human["des_inf_mean"], human["des_inf_group_mean"]),
                             (human["bel_inf_mean_norm"], human["bel_inf_group_mean"]),
                             (btom["desire_model"], btom["desire_model_group"]),
                             (btom["belief_model"], btom["belief_model_group"])):
        ours = np.stack([mean[:, [s - 1 for s in g]].mean(axis=1) for g in EXP1_GROUPS], axis=1)
        assert np.allclose(ours, group_mean, atol=1e-9)


def test_exp1_reproduces_the_published_correlations(exp1_comparison):
    """Baker et al. 2017: BToM r = 0.91 / 0.78 (desires / beliefs) at beta 2.5; TrueBelief
    0.66-0.72 / about 0; NoCost 0.75 / 0.10. Measured here: 0.908 / 0.783, 0.663 / -0.022,
    0.751 / 0.103."""
    stats = exp1_comparison.stats
    assert stats["btom"]["desire"]["r"] == pytest.approx(0.908, abs=0.005)
    assert stats["btom"]["belief"]["r"] == pytest.approx(0.783, abs=0.005)
    assert 0.655 <= stats["true-belief"]["desire"]["r"] <= 0.72
    assert abs(stats["true-belief"]["belief"]["r"]) < 0.05
    assert stats["no-cost"]["desire"]["r"] == pytest.approx(0.751, abs=0.005)
    assert stats["no-cost"]["belief"]["r"] == pytest.approx(0.103, abs=0.01)
    assert exp1_comparison.betas == {"btom": 2.5, "true-belief": 2.5, "no-cost": 2.5,
                                     "motion-heuristic": None}


def test_the_lesions_fail_on_beliefs(exp1_comparison):
    """The paper's point: only the full model explains people's belief judgments; its bootstrap
    interval lies above both lesions' intervals."""
    btom_low = exp1_comparison.stats["btom"]["belief"]["ci"][0]
    for lesion in ("true-belief", "no-cost"):
        assert btom_low > exp1_comparison.stats[lesion]["belief"]["ci"][1] + 0.3
    stats = exp1_comparison.stats
    assert stats["btom"]["desire"]["ci"][0] > stats["true-belief"]["desire"]["ci"][1]


def test_r_is_pearson_of_the_models_predictions_with_peoples_means(exp1_comparison, converted):
    """Recomputed independently: the model's predictions at beta 2.5 over the 73 analysed
    scenarios, people's means straight from the release's ``human_data.mat``."""
    human = scipy.io.loadmat(RELEASE_DIR / "BeliefDesireInference/data/human_data.mat")
    rows = [s - 1 for s in exp1_comparison.scenarios]
    for q, key in (("desire", "des_inf_mean"), ("belief", "bel_inf_mean_norm")):
        people = human[key].T[rows]
        np.testing.assert_allclose(exp1_comparison.people_means[q], people, atol=1e-12)
        r = np.corrcoef(exp1_comparison.predictions["btom"][q].ravel(), people.ravel())[0, 1]
        assert exp1_comparison.stats["btom"][q]["r"] == pytest.approx(r, abs=1e-12)
    mh = scipy.io.loadmat(RELEASE_DIR / "BeliefDesireInference/data/motionheuristic_results_complete.mat")
    r = np.corrcoef(mh["desire_model"].T[rows].ravel(), human["des_inf_mean"].T[rows].ravel())[0, 1]
    assert exp1_comparison.stats["motion-heuristic"]["desire"]["r"] == pytest.approx(r, abs=1e-4)


def test_the_best_beta_is_the_argmax_over_the_grid(exp1_comparison):
    for model in ("btom", "true-belief", "no-cost"):
        for q in ("desire", "belief"):
            st = exp1_comparison.stats[model][q]
            by_beta = st["r_by_beta"]
            assert set(by_beta) == {2.0, 2.5}
            if (model, q) == ("true-belief", "belief"):       # the true world, whatever beta
                assert st["best_beta"] is None and st["best_beta_ci"] is None
                continue
            assert st["best_beta"] == max(by_beta, key=by_beta.get)
            assert st["best_beta_ci"][0] <= st["best_beta"] <= st["best_beta_ci"][1]
            assert by_beta[2.5] == pytest.approx(st["r"], abs=1e-12)


def test_btom_beats_its_lesions_on_held_out_people_and_scenarios(exp1_comparison):
    """Beta fitted on half the subjects and six of the seven groups of scenarios, scored on the
    other half and the seventh group: BToM's beliefs still correlate with people's (median over
    the 20 evaluation halves 0.74), the lesions' do not (|r| < 0.2)."""
    stats = exp1_comparison.stats
    btom = stats["btom"]["belief"]["cv"]["both"]
    assert btom["r"] > 0.65 and btom["range"][0] > 0.5
    for lesion in ("true-belief", "no-cost"):
        held_out = stats[lesion]["belief"]["cv"]["both"]
        assert abs(held_out["r"]) < 0.2 and held_out["range"][1] < btom["range"][0]
    assert stats["btom"]["desire"]["cv"]["both"]["r"] > stats["true-belief"]["desire"]["cv"]["both"]["r"]


def test_exp2_reproduces_the_published_correlation(converted, plans):
    """Baker et al. 2017, Experiment 2: BToM r = 0.91 at beta 1.5."""
    data = load_exp2(converted)
    comparison = compare_with_people(2, load_people(2, converted), data, betas=(1.0, 1.5, 2.0), n_boot=200,
                                     motion_heuristic=load_motion_heuristic(2, converted, data.stimuli),
                                     store=plans)
    assert comparison.stats["btom"]["world"]["r"] == pytest.approx(0.914, abs=0.005)
    assert comparison.stats["btom"]["world"]["r"] > comparison.stats["motion-heuristic"]["world"]["r"] + 0.1
    assert len(comparison.scenarios) == 19 and len(comparison.people.subjects) == 176


def test_no_resamples_no_intervals_anywhere(converted, plans):
    """``n_boot = 0``: every interval None (JSON null), the plots without them."""
    from ppl_ige.models.btom.people.plots import plot_group_bars, plot_scatter

    data = load_exp2(converted)
    comparison = compare_with_people(2, load_people(2, converted), data, betas=(1.5,), n_boot=0, store=plans)
    for row in comparison.stats.values():
        assert row["world"]["ci"] is None and row["world"]["best_beta_ci"] is None
    assert "[" not in plot_scatter(comparison).axes[0].get_title()         # r, and no interval
    assert len(plot_group_bars(comparison).axes) >= 19
    assert all(row["world"]["ci"] is None for row in comparison.to_json()["models"].values())


def _write_people(path: Path, experiment: int, quantity: str, table: np.ndarray, subjects: int) -> None:
    with open(path, "w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(["experiment", "scenario", "quantity", "option", "subject", "rating"])
        for j, row in enumerate(table):
            for k, value in enumerate(row):
                for subject in range(subjects):
                    writer.writerow([experiment, j + 1, quantity, k + 1, f"s{subject}", repr(float(value))])


def test_a_labs_own_csv_is_compared(converted, tmp_path, capsys, plans):
    """People who rate exactly what the project's BToM predicts: r = 1 at that beta."""
    data = load_exp2(converted)
    ours = model_predictions(2, "btom", [1.5], data, store=plans)[1.5]["world"]
    path = tmp_path / "lab.csv"
    _write_people(path, 2, "world", 10 * ours, subjects=3)
    assert main(["food-trucks", "--experiment", "2", "--compare-people", "--people", str(path),
                 "--data", str(converted), "--boot", "50", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["n_subjects"] == 3 and out["n_scenarios"] == 19
    assert out["models"]["btom"]["world"]["r"] == pytest.approx(1.0, abs=1e-9)
    assert out["models"]["btom"]["world"]["ci"] == pytest.approx([1.0, 1.0], abs=1e-9)
    assert out["models"]["btom"]["world"]["reliability"] == pytest.approx(1.0, abs=1e-9)  # no noise


def test_the_json_and_the_plots(converted, tmp_path, capsys):
    plot = tmp_path / "people.png"
    assert main(["food-trucks", "--experiment", "2", "--compare-people", "--data", str(converted),
                 "--boot", "100", "--json", "--plot", str(plot)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) == {"experiment", "n_scenarios", "n_subjects", "models", "timing_s"}
    assert out["experiment"] == 2 and out["n_subjects"] == 176
    assert list(out["models"]) == ["btom", "true-belief", "no-cost", "motion-heuristic"]
    for name, row in out["models"].items():
        assert set(row) == {"world", "beta"}
        assert set(row["world"]) == {"r", "ci", "best_beta", "best_beta_ci", "held_out",
                                     "reliability", "r_corrected", "ci_corrected"}
        assert set(row["world"]["held_out"]) == {"subjects", "scenarios", "both"}
        lo, hi = row["world"]["ci"]
        assert -1 <= lo <= hi <= 1
        # the corrected estimate beside r (issue 27): 176 subjects leave little noise (0.991 measured)
        world = row["world"]
        assert 0.98 < world["reliability"] < 1
        assert world["r_corrected"] == pytest.approx(world["r"] / world["reliability"] ** 0.5)
        lo, hi = world["ci_corrected"]
        assert -1 <= lo <= world["r_corrected"] <= hi <= 1
        if name == "motion-heuristic":
            assert row["beta"] is None and row["world"]["best_beta"] is None
        else:
            assert row["beta"] == 1.5 and 0.25 <= row["world"]["best_beta"] <= 5
    assert set(out["timing_s"]) == {"models", "compare", "total"}
    assert plot.stat().st_size > 10_000 and (tmp_path / "people_bars.png").stat().st_size > 10_000


@pytest.mark.parametrize("args,phrase", [
    (["--compare-people", "--scenario", "3"], "drop --scenario"),
    (["--compare-people", "--model", "no-cost"], "drop --model"),
    (["--people", "x.csv"], "--people goes with --compare-people"),
    (["--compare-people", "--people", "/nonexistent.csv"], "no such file"),
    (["--compare-people", "--boot", "-1"], "--boot"),
])
def test_bad_input_is_one_line(converted, capsys, args, phrase):
    assert main(["food-trucks", "--experiment", "2", "--data", str(converted), *args]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and phrase in err[0], err


def test_people_of_the_other_experiment_or_no_people_file(converted, tmp_path, capsys):
    assert main(["food-trucks", "--experiment", "1", "--compare-people", "--data", str(converted),
                 "--people", str(converted / "exp2_people.csv")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "Experiment 2's judgments, not Experiment 1's" in err[0]
    bare = tmp_path / "bare"
    bare.mkdir()
    for name in ("exp2_stimuli.json", "exp2_reference_predictions.json"):
        (bare / name).write_bytes((converted / name).read_bytes())
    assert main(["food-trucks", "--experiment", "2", "--compare-people", "--data", str(bare)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "ppl-ige data fetch" in err[0] and "--people" in err[0]


def test_people_summary_of_a_custom_csv_matches_the_release(converted):
    """The long CSV the fetch writes carries the release's ratings: the same summaries."""
    people = load_people(1, converted)
    human = scipy.io.loadmat(RELEASE_DIR / "BeliefDesireInference/data/human_data.mat")
    summary = people_summary(people, "desire", range(1, 79))
    np.testing.assert_allclose(summary, human["des_inf_mean"].T, atol=1e-12)
    r = correlation_with_people(human["des_inf_mean"].T, people, "desire", n_boot=10)
    assert r["r"] == pytest.approx(1.0, abs=1e-12)
