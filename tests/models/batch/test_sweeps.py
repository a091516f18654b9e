"""``ppl-ige sweep``: the grids of betas and seeds parse or fail in one line; a grid-game row is
the match ``ppl-ige grid-game --seed MATCH_SEED`` plays, on a 2-worker Dask cluster as in this
process; a food-trucks row holds the correlations computed directly from the models' predictions
(Baker et al. 2017), and the shared plan store serves the items' plans from the cache."""

from __future__ import annotations

import csv
import json
import os
import pickle
from pathlib import Path

import numpy as np
import pytest

from ppl_ige.models.batch.sweeps import (
    experiment_inputs,
    food_truck_item,
    parse_betas,
    parse_seeds,
    plan_food_trucks_store,
)
from ppl_ige.models.cli import main
from ppl_ige.parallel import item_seed

DATA = Path(os.environ.get("PPL_IGE_DATA", "/nonexistent"))
needs_people = pytest.mark.skipif(not (DATA / "exp2_people.csv").is_file(),
                                  reason="no BToM data with people's judgments at $PPL_IGE_DATA")


def _read(path) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


@pytest.mark.parametrize("text, betas", [
    ("1,2.5,4", [1.0, 2.5, 4.0]),
    ("2", [2.0]),
    ("1:2:0.3", [1.0, 1.3, 1.6, 1.9]),
    ("0.1:0.3:0.1", [0.1, 0.2, 0.3]),
    ("0.25:5:0.25", [0.25 * k for k in range(1, 21)]),
])
def test_betas_parse_as_lists_and_inclusive_ranges(text, betas):
    assert parse_betas(text) == pytest.approx(betas, abs=1e-12)


@pytest.mark.parametrize("text, message", [
    ("", "comma-separated"), ("1,,2", "comma-separated"), ("abc", "not a number"), ("0", "> 0"),
    ("-1,2", "> 0"), ("nan", "> 0"), ("1,inf", "> 0"), ("1:2", "START:STOP:STEP"),
    ("2:1:0.5", "STOP must be >= START"), ("1:2:0", "> 0"), ("1:2:-1", "> 0"), ("1,2,1", "twice"),
    ("0.001:1000:0.001", "at most"),
])
def test_bad_betas_are_one_line_errors(text, message):
    with pytest.raises(ValueError, match=message) as e:
        parse_betas(text)
    assert "\n" not in str(e.value)


@pytest.mark.parametrize("text, seeds", [("0:3", [0, 1, 2]), ("2:5", [2, 3, 4]), ("0,3,7", [0, 3, 7]),
                                         ("4", [4])])
def test_seeds_parse_as_half_open_ranges_and_lists(text, seeds):
    assert parse_seeds(text) == seeds


@pytest.mark.parametrize("text, message", [
    ("", "comma-separated"), ("0:0", "holds no seed"), ("3:1", "holds no seed"), ("-1:3", ">= 0"),
    ("0:1:2", "A:B"), ("1.5", "not an integer"), ("0,3,0", "twice"), ("0,,1", "comma-separated"),
])
def test_bad_seeds_are_one_line_errors(text, message):
    with pytest.raises(ValueError, match=message) as e:
        parse_seeds(text)
    assert "\n" not in str(e.value)


GRID_RUN = ["sweep", "grid-game", "--games", "A,C", "--seeds", "0:3", "--rounds", "6", "--norm-bonus", "0.5",
            "--seed", "11"]


@pytest.fixture(scope="module")
def serial_grid_csv(tmp_path_factory) -> Path:
    """The grid-game sweep run in this process."""
    out = tmp_path_factory.mktemp("grid") / "serial.csv"
    assert main([*GRID_RUN, "--out", str(out), "--workers", "0"]) == 0
    return out


def test_a_grid_game_row_is_the_single_match_at_its_match_seed(serial_grid_csv, capsys):
    rows = _read(serial_grid_csv)
    assert sorted(r["key"] for r in rows) == ["A:0", "A:1", "A:2", "C:0", "C:1", "C:2"]
    capsys.readouterr()
    for row in rows:
        assert int(row["match_seed"]) == item_seed(11, f"{row['game']}:{row['seed']}")
        assert row["error"] == ""
        single = ["grid-game", row["game"], "--seed", row["match_seed"], "--rounds", "6", "--norm-bonus"]
        assert main([*single, "0.5", "--json"]) == 0
        match = json.loads(capsys.readouterr().out)["rounds"]
        assert len(match) == 6
        assert float(row["joint_success_rate"]) == np.mean([r["joint_success"] for r in match])
        scores = np.mean([r["scores"] for r in match], axis=0)
        mean_scores = [float(row["blue_mean_score"]), float(row["yellow_mean_score"])]
        assert mean_scores == pytest.approx(scores, abs=1e-12)
        assert [float(row["blue_p_yellow_cooperates"]), float(row["yellow_p_blue_cooperates"])] \
            == match[-1]["p_cooperative"]


def test_a_two_worker_cluster_writes_the_serial_runs_rows(serial_grid_csv, tmp_path):
    out = tmp_path / "cluster.csv"
    assert main([*GRID_RUN, "--out", str(out), "--workers", "2"]) == 0

    def by_key(path):
        return sorted(_read(path), key=lambda r: r["key"])

    assert by_key(out) == by_key(serial_grid_csv)


def test_resume_runs_only_the_new_seeds(serial_grid_csv, tmp_path, capsys):
    out = tmp_path / "resumed.csv"
    out.write_bytes(serial_grid_csv.read_bytes())
    (tmp_path / "resumed.csv.run.json").write_bytes(Path(f"{serial_grid_csv}.run.json").read_bytes())
    capsys.readouterr()
    run = [*GRID_RUN, "--out", str(out), "--workers", "0", "--resume", "--json"]
    run[run.index("0:3")] = "0:4"
    assert main(run) == 0
    summary = json.loads(capsys.readouterr().out)
    assert (summary["items"], summary["skipped"], summary["ran"]) == (8, 6, 2)
    assert sorted(r["key"] for r in _read(out)) == ["A:0", "A:1", "A:2", "A:3", "C:0", "C:1", "C:2", "C:3"]


@pytest.mark.parametrize("argv, message", [
    (["food-trucks", "--experiment", "2", "--beta", "1", "--model", "nonsense"], "unknown model 'nonsense'"),
    (["food-trucks", "--experiment", "3", "--beta", "1"], "invalid choice"),
    (["food-trucks", "--experiment", "2", "--beta", "0:1:0.5"], "--beta"),
    (["food-trucks", "--experiment", "2", "--beta", "1", "--data", "/nonexistent"], "no BToM data in --data"),
    (["grid-game", "--games", "A,E", "--seeds", "0:2"], "unknown game 'E'"),
    (["grid-game", "--games", "A", "--seeds", "5:5"], "--seeds"),
])
def test_bad_input_exits_2_with_one_line(argv, message, tmp_path, capsys):
    assert main(["sweep", *argv, "--out", str(tmp_path / "x.csv"), "--workers", "0"]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
    assert not (tmp_path / "x.csv").exists()


def _direct_correlations(experiment: int, model: str, beta: float, n_boot: int, seed: int) -> dict:
    """r (and its interval) with people from ``model_predictions`` and ``correlation_with_people``."""
    from ppl_ige.models.btom.data import load_exp1, load_exp2, load_people
    from ppl_ige.models.btom.people.against import analysed_scenarios, correlation_with_people
    from ppl_ige.models.btom.people.comparison import QUANTITIES, model_predictions

    data = (load_exp1 if experiment == 1 else load_exp2)(DATA)
    people = load_people(experiment, DATA)
    predicted = model_predictions(experiment, model, [beta], data)[beta]
    scenarios = analysed_scenarios(people)
    return {q: correlation_with_people(predicted[q], people, q, scenarios, n_boot=n_boot, seed=seed)
            for q in QUANTITIES[experiment]}


@needs_people
def test_food_trucks_rows_hold_the_correlations_computed_directly(tmp_path):
    from ppl_ige.models.btom.carts.experiment import run_experiment2

    out = tmp_path / "exp2.csv"
    assert main(["sweep", "food-trucks", "--experiment", "2", "--beta", "1,3.25", "--model", "btom,no-cost",
                 "--boot", "40", "--seed", "3", "--out", str(out), "--workers", "0"]) == 0
    rows = _read(out)
    assert [r["key"] for r in rows] == ["btom@1", "btom@3.25", "no-cost@1", "no-cost@3.25"]
    for row in rows:
        beta = float(row["beta"])
        direct = _direct_correlations(2, row["model"], beta, 40, item_seed(3, row["key"]))["world"]
        assert float(row["r_world"]) == pytest.approx(direct["r"], abs=1e-12)
        assert [float(row["r_world_lo"]), float(row["r_world_hi"])] == pytest.approx(direct["ci"], abs=1e-12)
        reference = run_experiment2(beta, model=row["model"], data_dir=DATA).correlation
        assert row["reference_r_world"] == ("" if reference is None else repr(reference["arrangements"]))
        assert row["error"] == ""
    assert any(r["reference_r_world"] for r in rows)


@needs_people
def test_a_tiny_experiment_1_sweep_holds_the_direct_correlations(tmp_path):
    out = tmp_path / "exp1.csv"
    assert main(["sweep", "food-trucks", "--experiment", "1", "--beta", "2.5", "--model", "true-belief",
                 "--out", str(out), "--workers", "0"]) == 0
    (row,) = _read(out)
    direct = _direct_correlations(1, "true-belief", 2.5, 0, 0)
    for q in ("desire", "belief"):
        assert float(row[f"r_{q}"]) == pytest.approx(direct[q]["r"], abs=1e-12)
        assert row[f"r_{q}_lo"] == row[f"r_{q}_hi"] == ""
    assert row["reference_r_desire"] != ""


@needs_people
def test_the_shared_plan_store_serves_an_items_plan_from_the_cache():
    """A worker gets the store pickled; the item then plans nothing (a miss would add a key)."""
    plans = pickle.loads(pickle.dumps(plan_food_trucks_store(2, "no-cost", str(DATA))))
    planned = set(plans)
    assert len(planned) == 1
    food_truck_item(2, "no-cost", 1.5, str(DATA), plans, seed=0, n_boot=0)
    assert set(plans) == planned
    assert experiment_inputs.cache_info().hits >= 1
