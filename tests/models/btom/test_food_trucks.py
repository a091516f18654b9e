"""Food trucks (Baker et al. 2017, Experiment 1): the observer program against the authors'
predictions, enumeration against the fast forward algorithm and importance sampling, the
structural facts, the command line and the plot."""

import dataclasses
import json

import numpy as np
import pytest
import torch

import ppl_ige as ige
from ppl_ige.inference import enumerate_posterior
from ppl_ige.models.btom import food_trucks as ft
from ppl_ige.models.btom.data import load_exp1
from ppl_ige.models.btom.lesions import lesion
from ppl_ige.models.cli import main


@pytest.fixture(scope="module")
def data():
    return load_exp1()


@pytest.fixture(scope="module")
def scene(data):
    return ft.FoodTruckScene.from_data(data)


@pytest.fixture(scope="module")
def runs(data, plans):
    """All 78 scenarios at beta 2.5 under each model (plans cached in the session's store)."""
    return {model: ft.run_experiment1(2.5, model=model, data=data, store=plans) for model in ft.MODELS}


@pytest.fixture(scope="module")
def results(runs):
    return {model: run.scenarios for model, run in runs.items()}


@pytest.fixture
def _filter(plans):
    def run(scene, scenario, beta=2.5, model="btom"):
        with ige.handlers.cache(store=plans), lesion(model, 1):
            return ft.forward_filter(scene, scenario, beta)

    return run


def _prefix(scenario, moves):
    return dataclasses.replace(scenario, cells=scenario.cells[: moves + 1], actions=scenario.actions[:moves])


@pytest.mark.parametrize("model,r_desire,r_belief", [("btom", 0.98, 0.95), ("true-belief", 0.98, 0.95),
                                                     ("no-cost", 0.98, 0.95)])
def test_reproduces_the_authors_model(data, runs, results, model, r_desire, r_belief):
    r = ft.correlation_with_reference(data, results[model], model, 2.5)
    assert runs[model].correlation == r
    assert runs[model].experiment == 1 and runs[model].model == model and runs[model].beta == 2.5
    assert r["n"] == 73
    assert r["desire"] >= r_desire
    if model == "true-belief":     # beliefs are the true world: compare exactly
        assert r["belief_max_abs_diff"] < 1e-9
    else:
        assert r["belief"] >= r_belief
    assert r["desire_max_abs_diff"] < 0.01


def test_scenario_1_is_the_canonical_false_belief(results):
    s1 = next(r for r in results["btom"] if r["id"] == 1)
    k, l, m = s1["desire"]
    bl, bm, bn = s1["belief"]
    assert m > k > l
    assert bm > bl
    np.testing.assert_allclose([k, l, m], [4.02, 2.53, 6.62], atol=0.01)
    np.testing.assert_allclose([bl, bm], [0.24, 0.51], atol=0.01)


def test_structural_symmetries(data, scene, results):
    """A path that never sees the hidden spot, or one whose spot is empty, cannot tell L from M.

    Equal to 1e-5: value iteration runs in float32 (in float64 the two agree to 1e-14)."""
    vis = scene.body.visibility()
    by_id = {r["id"]: r for r in results["btom"]}
    never_look = empty = 0
    for s in data.scenarios:
        sc = ft.stimulus_scenario(scene.body, s)
        looked = max(float(vis[sc.layout, c]) for c in sc.cells)
        if looked == 0 or sc.world == 2:
            never_look += looked == 0
            empty += sc.world == 2
            d, b = by_id[s["id"]]["desire"], by_id[s["id"]]["belief"]
            assert abs(d[1] - d[2]) < 1e-5 and abs(b[0] - b[1]) < 1e-5, s["id"]
    assert never_look >= 10 and empty >= 20


def test_online_posterior_ends_at_the_final_one(results):
    for r in results["btom"][:5]:
        np.testing.assert_allclose(r["online"]["desire"][-1], r["desire"])
        np.testing.assert_allclose(r["online"]["belief"][-1], r["belief"])
        assert all(abs(sum(b) - 1) < 1e-9 for b in r["online"]["belief"])


@pytest.mark.parametrize("model", ft.MODELS)
def test_enumeration_of_the_program_equals_the_forward_algorithm(data, scene, model, plans, _filter):
    scenario = _prefix(ft.stimulus_scenario(scene.body, data.scenario(1)), 4)
    fast = _filter(scene, scenario, model=model)
    with ige.handlers.cache(store=plans), lesion(model, 1):
        post = enumerate_posterior(ft.observer, scene, scenario, 2.5)
    assert post.step_names == [f"action_{t}" for t in range(4)]
    torch.testing.assert_close(post.probs("desire").double(), fast.desire_probs, atol=1e-9, rtol=0)
    torch.testing.assert_close(post.probs("belief_1").double(), fast.start_belief_probs, atol=1e-9, rtol=0)
    torch.testing.assert_close(post.step_log_evidence.double(), fast.log_evidence.double(), atol=1e-4, rtol=0)
    levels = scene.task.desire_levels.double()
    torch.testing.assert_close(post.step_probs("desire").double() @ levels, fast.desire, atol=1e-9, rtol=0)


def test_enumeration_equals_the_forward_algorithm_on_a_whole_path(data, scene, plans, _filter):
    scenario = ft.stimulus_scenario(scene.body, data.scenario(1))
    fast = _filter(scene, scenario)
    with ige.handlers.cache(store=plans):
        post = enumerate_posterior(ft.observer, scene, scenario, 2.5)
    levels = scene.task.desire_levels.double()
    assert len(post.step_names) == len(fast.desire) >= 8
    torch.testing.assert_close(post.step_probs("desire").double() @ levels, fast.desire, atol=1e-9, rtol=0)
    torch.testing.assert_close(post.probs("belief_1").double(), fast.start_belief_probs, atol=1e-9, rtol=0)
    torch.testing.assert_close(post.step_log_evidence.double(), fast.log_evidence.double(), atol=1e-4, rtol=0)


def test_smc_gives_the_posterior_after_every_move(data, scene, plans, _filter):
    from ppl_ige.inference import smc

    scenario = ft.stimulus_scenario(scene.body, data.scenario(1))
    exact = _filter(scene, scenario)
    with ige.handlers.cache(store=plans):
        post = smc(ft.observer, scene, scenario, 2.5, num_particles=5000, seed=0)
    levels = scene.task.desire_levels.double()
    online = post.step_probs("desire").double() @ levels                   # (moves, K/L/M)
    assert online.shape == exact.desire.shape
    np.testing.assert_allclose(online.numpy(), exact.desire.numpy(), atol=0.2)
    assert abs(post.log_evidence - float(exact.log_evidence[-1])) < 4 * post.log_evidence_se + 0.05


def test_several_betas_at_once_equal_one_at_a_time(data, scene, plans, _filter):
    scenario = ft.stimulus_scenario(scene.body, data.scenario(1))
    together = _filter(scene, scenario, beta=[1.0, 2.5])
    for beta, r in zip((1.0, 2.5), together):
        alone = _filter(scene, scenario, beta=beta)
        torch.testing.assert_close(r.desire, alone.desire)
        torch.testing.assert_close(r.log_evidence, alone.log_evidence)


def test_importance_sampling_agrees_with_enumeration(data, scene, plans, _filter):
    from ppl_ige.inference import importance

    scenario = _prefix(ft.stimulus_scenario(scene.body, data.scenario(1)), 5)
    exact = _filter(scene, scenario)
    with ige.handlers.cache(store=plans):
        post = importance(ft.observer, scene, scenario, 2.5, num_samples=20000, seed=1)
    levels = scene.task.desire_levels.double()
    mean = post.mean("desire", fn=lambda v: levels[v])
    np.testing.assert_allclose(mean.numpy(), exact.desire[-1].numpy(), atol=0.15)
    assert abs(post.log_evidence - float(exact.log_evidence[-1])) < 4 * post.log_evidence_se + 0.02


def test_new_path_and_world_override(scene, plans, _filter):
    path = ft.parse_path("2,2 1,2 1,3 1,4 1,4 1,3 1,2 1,1 eat")
    mine = ft.scenario_from_path(scene.body, 0, 0, path)
    r = _filter(scene, mine)
    assert mine.actions == (1, 4, 4, 0, 3, 3, 3, 5)
    np.testing.assert_allclose(r.desire[-1].numpy(), [4.0216, 2.5345, 6.6158], atol=1e-3)
    seen_m = ft.scenario_from_path(scene.body, 0, 1, path)       # same path, M behind the wall
    r_m = _filter(scene, seen_m)
    assert r_m.desire[-1, 1] > r_m.desire[-1, 2]                   # now it is L it must have wanted


@pytest.mark.parametrize("steps,message", [
    ("2,2 2,3 eat", "inside a wall"),
    ("2,2 2,1 0,1", "off the"),
    ("2,2 4,2", "not a single move"),
    ("2,2 3,2 eat", "no truck"),
    ("2,2 1,2 eat 1,1", "last step"),
])
def test_bad_paths_are_rejected(scene, steps, message):
    with pytest.raises(ValueError, match=message):
        ft.scenario_from_path(scene.body, 0, 0, ft.parse_path(steps))


def test_cli_json(capsys, data):
    """The command reads the data where ``data`` (the loaders, $PPL_IGE_DATA) found them."""
    assert main(["food-trucks", "--scenario", "1", "--json", "--data", str(data.directory)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["experiment"] == 1 and out["beta"] == 2.5 and out["model"] == "btom"
    (s,) = out["scenarios"]
    assert s["id"] == 1
    np.testing.assert_allclose(s["desire"], [4.02, 2.53, 6.62], atol=0.01)
    assert abs(sum(s["belief"]) - 1) < 1e-9
    assert set(out["timing_s"]) == {"plan", "infer"}
    argv = ["food-trucks", "--layout", "1", "--world", "none", "--path", "2,2 1,2 1,3 1,4", "--json",
            "--data", str(data.directory)]
    assert main(argv) == 0
    (s,) = json.loads(capsys.readouterr().out)["scenarios"]
    assert abs(s["desire"][1] - s["desire"][2]) < 1e-5


@pytest.mark.parametrize("argv", [
    ["--scenario", "999"],
    ["--beta", "0"],
    ["--beta", "-1"],
    ["--layout", "1", "--world", "L", "--path", "2,2 2,3"],
    ["--layout", "1", "--world", "L", "--path", "2,2 16,2"],
    ["--layout", "1", "--path", "2,2 2,1"],
    ["--data", "/nonexistent/btom"],
])
def test_cli_bad_input(capsys, argv):
    assert main(["food-trucks", *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error:") and "\n" not in err and "Traceback" not in err


def test_plot(tmp_path, capsys, data):
    png = tmp_path / "s1.png"
    assert main(["food-trucks", "--scenario", "1", "--plot", str(png), "--data", str(data.directory)]) == 0
    assert png.stat().st_size > 10_000
    assert "plot saved" in capsys.readouterr().out
