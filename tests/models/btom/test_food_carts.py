"""BToM Experiment 2 (food carts): the reachable-belief planner and the observer program.

Checked against a POMDP solved by hand, brute-force Bayes over explicit belief vectors, a
brute-force observer written without Pyro, and the authors' reference predictions.
"""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np
import pytest
import torch

import ppl_ige as ige
from ppl_ige.inference import enumerate_posterior
from ppl_ige.models.btom import food_carts as fc
from ppl_ige.models.btom.data import DataNotFound, load_exp2
from ppl_ige.models.btom.lesions import lesion
from ppl_ige.planning.reachable_beliefs import (
    DeterministicPOMDP,
    reachable_belief_value_iteration,
    reachable_beliefs,
)
from ppl_ige.threads import torch_threads


@pytest.fixture(autouse=True, scope="module")
def _one_thread():
    """Small tensors: one intra-op thread is several times faster on a shared machine."""
    with torch_threads(1):
        yield


# --------------------------------------------------------------------------- a POMDP solved by hand


def _two_doors(gamma=0.9):
    """Cells L(0) - C(1) - R(2), terminal T(3); the prize (10) is at L in world 0, at R in world 1.
    Actions: left, right, grab (at the prize: -> T with reward; elsewhere: no-op). Each action
    costs 1. The agent sees whether the prize is in its cell at L and R, nothing at C."""
    S, A, W = 4, 3, 2
    ns = torch.empty(S, A, W, dtype=torch.long)
    reward = torch.full((S, A, W), -1.0, dtype=torch.float64)
    for w in range(W):
        for s in range(3):
            ns[s, 0, w], ns[s, 1, w], ns[s, 2, w] = max(s - 1, 0), min(s + 1, 2), s
        ns[3, :, w] = 3
    prize = {0: 0, 1: 2}
    for w, cell in prize.items():
        ns[cell, 2, w] = 3
        reward[cell, 2, w] += 10.0
    reward[3] = 0.0
    percept = torch.tensor([[0, 1], [2, 2], [1, 0], [2, 2]])   # 0 prize here, 1 not here, 2 nothing
    return DeterministicPOMDP(next_state=ns, percept=percept, reward=reward,
                              terminal=torch.tensor([False, False, False, True]), discount=gamma)


def test_value_iteration_matches_hand_solution():
    g = 0.9
    pomdp = _two_doors(g)
    priors = torch.tensor([[0.5, 0.5], [0.8, 0.2]], dtype=torch.float64)
    beliefs = reachable_beliefs(pomdp, priors)
    plan = reachable_belief_value_iteration(pomdp, beliefs)
    uniform, skewed = int(beliefs.initial[0]), int(beliefs.initial[1])
    knows0 = beliefs.index_of(0, [True, False])
    knows1 = beliefs.index_of(0, [False, True])
    # knowing the world: grab at the prize 9; one step away -1 + 0.9 * 9; two steps -1 + 0.9 * 7.1
    V = plan.values
    assert V[knows0, 0] == pytest.approx(9.0)
    assert V[knows0, 1] == pytest.approx(7.1)
    assert V[knows0, 2] == pytest.approx(5.39)
    assert V[knows1, 2] == pytest.approx(9.0)
    # uniform at C: walk to a door, look; 1/2 grab there (9), 1/2 walk across (5.39)
    assert plan.q[uniform, 1, 0] == pytest.approx(-1 + g * (0.5 * 9 + 0.5 * 5.39))
    assert plan.q[uniform, 1, 1] == pytest.approx(-1 + g * (0.5 * 9 + 0.5 * 5.39))
    assert V[uniform, 1] == pytest.approx(5.4755)
    assert plan.q[uniform, 1, 2] == pytest.approx(-1 + g * 5.4755)      # grab at C: a wasted step
    # 0.8 on world 0: left is worth more than right
    assert plan.q[skewed, 1, 0] == pytest.approx(-1 + g * (0.8 * 9 + 0.2 * 5.39))
    assert plan.q[skewed, 1, 1] == pytest.approx(-1 + g * (0.2 * 9 + 0.8 * 5.39))
    assert plan.residual <= 1e-9


def test_planner_rejects_a_transition_the_percept_hides():
    pomdp = _two_doors()
    hidden = pomdp.next_state.clone()
    hidden[1, 2, 0] = 3                                   # grabbing at C works only in world 0
    bad = DeterministicPOMDP(next_state=hidden, percept=pomdp.percept, reward=pomdp.reward,
                             terminal=pomdp.terminal, discount=0.9)
    with pytest.raises(ValueError, match="does not"):
        reachable_beliefs(bad, torch.tensor([[0.5, 0.5]]))
    with pytest.raises(ValueError, match="probability vector"):
        reachable_beliefs(pomdp, torch.tensor([[0.7, 0.7]]))
    with pytest.raises(ValueError, match="shape"):
        reachable_beliefs(pomdp, torch.tensor([[1.0, 0.0, 0.0]]))


# --------------------------------------------------------------------------- the food-cart world


@pytest.fixture(scope="module")
def data():
    return load_exp2()


@pytest.fixture(scope="module")
def scene(data):
    return fc.CartScene.from_data(data)


@pytest.fixture(scope="module")
def plan(scene, plans):
    with ige.handlers.cache(store=plans):
        return ige.plan(scene.world, scene.task)


@pytest.fixture
def posteriors(data, plans):
    """``posteriors(beta, model, ids=None, online=False)``: Experiment 2's (S, 6) arrangement
    posteriors (or the whole result with ``online``), plans from the session's store."""
    def run(beta, model="btom", ids=None, online=False):
        result = fc.run_experiment2(beta, model, ids, data=data, store=plans, online=online)
        return result if online else np.array([s["arrangements"] for s in result.scenarios])

    return run


def _bayes_closure(percept: np.ndarray, prior: np.ndarray) -> set:
    """Every belief reachable by explicit Bayes updates b'(w) ∝ b(w) 1[percept[s, w] = o]."""
    key = lambda b: tuple(np.round(b, 12))
    seen, queue = {key(prior): prior}, [prior]
    while queue:
        b = queue.pop()
        for s in range(percept.shape[0]):
            for o in np.unique(percept[s][b > 0]):
                nb = b * (percept[s] == o)
                nb = nb / nb.sum()
                if key(nb) not in seen:
                    seen[key(nb)] = nb
                    queue.append(nb)
    return set(seen)


def test_reachable_beliefs_equal_brute_force_bayes(scene, plan):
    percept = scene.world.percept.numpy()
    beliefs = plan.beliefs
    for k in [0, 3, 13, 22, 32, 38]:
        mine = {tuple(np.round(b, 12)) for b in beliefs.beliefs[beliefs.prior_index == k].numpy()}
        assert mine == _bayes_closure(percept, scene.task.priors[k].numpy())


def test_successor_table_is_bayes_along_real_paths(scene, plan):
    """Walk every action sequence of length 5 from limbo in three worlds: the belief tables
    (percept successor and per-action next belief) must equal explicit Bayes at every step."""
    world, beliefs = scene.world, plan.beliefs
    limbo = world.state_index(fc.LIMBO_ID)
    for k, w in [(1, 0), (13, 9), (21, 22)]:
        for seq in itertools.product(range(6), repeat=4):
            s, b_idx = limbo, int(beliefs.initial[k])
            b = scene.task.priors[k].clone()
            for a in (fc.ENTER,) + seq:
                via_action = int(plan.next_belief[b_idx, s, a, w])
                s = int(world.next_state[s, a, w])
                o = int(world.percept[s, w])
                b = b * (world.percept[s] == o)
                b = b / b.sum()
                b_idx = int(beliefs.successor[b_idx, s, o])
                assert via_action == b_idx
            assert torch.allclose(beliefs.beliefs[b_idx], b)


def test_values_satisfy_bellman_and_reach_the_best_cart(scene, plan):
    pomdp = scene.world.pomdp(scene.task)
    q = plan.q
    assert torch.allclose(q.max(-1).values[:, ~pomdp.terminal], plan.values[:, ~pomdp.terminal], atol=1e-9)
    # an agent that knows A is open at the middle spot (world 1) walks 4 -> 10 -> 16 and eats:
    # V(entry) = -1 - 0.9999 + 0.9999^2 (300 - 1 - 0.9999)
    k = 3                                         # prior "A open at 16"
    b = plan.beliefs.index_of(k, torch.arange(24) == 0)
    g = 0.9999
    entry = scene.world.state_index(4)
    assert plan.values[b, entry] == pytest.approx(-1 - g + g**2 * (300 - 1 - g), rel=1e-12)


# --------------------------------------------------------------------------- the observer


def _brute_force_observer(scene, plan, scenario, beta, model):
    """The observer written out by hand: explicit belief vectors, explicit one-step lookahead
    Q(a) = Σ_w b(w) [r + γ V(b', s')] with V looked up by belief value, explicit sums."""
    task = dataclasses.replace(scene.task, cost=0.0) if model == "no-cost" else scene.task
    pomdp = scene.world.pomdp(task)
    percept, next_state = scene.world.percept.numpy(), scene.world.next_state.numpy()
    reward, gamma = pomdp.reward.numpy(), pomdp.discount
    values, priors = plan.values.numpy(), scene.task.priors.numpy()
    table = {}
    for i, b in enumerate(plan.beliefs.beliefs.numpy()):
        table.setdefault(tuple(np.round(b, 12)), i)
    rows = scene.prior_rows(scenario.phase).tolist()
    w_prior = scene.world_prior(scenario.phase).numpy()
    log_joint = np.full((len(rows), 24), -np.inf)
    arrangement = scene.world.arrangement.numpy()
    for ki, k in enumerate(rows):
        for w in np.nonzero(w_prior)[0]:
            if model == "true-belief":
                group = "true-train" if scenario.phase == "train" else "true-test"
                k = int(scene.prior_rows(group)[arrangement[w]])
            b = priors[k].copy()
            lp = 0.0
            for s, a in zip(scenario.states, scenario.actions):
                b = b * (percept[s] == percept[s, w])
                b = b / b.sum()
                q = np.zeros(6)
                for act in range(6):
                    for w2 in np.nonzero(b)[0]:
                        s2 = next_state[s, act, w2]
                        b2 = b * (percept[s2] == percept[s2, w2])
                        v2 = values[table[tuple(np.round(b2 / b2.sum(), 12))], s2]
                        q[act] += b[w2] * (reward[s, act, w2] + gamma * v2)
                z = beta * q
                lp += z[a] - z.max() - math.log(np.exp(z - z.max()).sum())
            log_joint[ki, w] = lp + math.log(w_prior[w])
    post = np.exp(log_joint - log_joint.max())
    post = post.sum(0) / post.sum()
    return fc.arrangement_probs(scene, torch.tensor(post))


@pytest.mark.parametrize("model,ids", [("btom", [2, 13]), ("true-belief", [5]), ("no-cost", [14])])
def test_enumeration_equals_brute_force_observer(data, scene, plans, model, ids):
    beta = 1.5
    out = fc.run_experiment2(beta, model, scenario_ids=ids, data=data, store=plans)
    with ige.handlers.cache(store=plans), lesion(model, 2):
        plan = ige.plan(scene.world, scene.task)
    assert [s["id"] for s in out.scenarios] == ids
    for entry in out.scenarios:
        expected = _brute_force_observer(scene, plan, scene.scenario(entry["id"]), beta, model)
        assert torch.allclose(torch.tensor(entry["arrangements"], dtype=torch.float64), expected, atol=1e-9)


@pytest.fixture
def _pearson(data, posteriors):
    def run(model, beta):
        mine = posteriors(beta, model)
        ref = np.array(data.reference_predictions(model, beta))
        return mine, ref, np.corrcoef(mine.ravel(), ref.ravel())[0, 1]

    return run


def test_reproduces_reference_predictions_at_beta_1_5(data, plans, _pearson):
    mine, ref, r = _pearson("btom", 1.5)
    assert mine.shape == (19, 6)
    assert np.allclose(mine.sum(-1), 1.0)
    assert r >= 0.95, r
    assert np.abs(mine - ref).max() < 0.02
    _, _, r_true = _pearson("true-belief", 1.5)
    assert r_true >= 0.95, r_true
    result = fc.run_experiment2(1.5, "btom", data=data, store=plans)
    assert result.experiment == 2 and result.model == "btom" and result.beta == 1.5
    assert result.correlation["n"] == 19
    assert result.correlation["arrangements"] == pytest.approx(r, abs=1e-12)
    max_diff = np.abs(mine - ref).max()
    assert result.correlation["arrangements_max_abs_diff"] == pytest.approx(max_diff, abs=1e-12)


def test_no_cost_matches_reference_on_test_scenarios(_pearson):
    """NoCost: the test scenarios match; the authors' NoCost *training* run (run_nocost_train.m)
    used an observer prior over all 24 worlds instead of the 6 open ones, so scenarios 1-3
    differ from it by design (see benchmarks/results_food_carts.md)."""
    mine, ref, _ = _pearson("no-cost", 1.5)
    r_test = np.corrcoef(mine[3:].ravel(), ref[3:].ravel())[0, 1]
    assert r_test >= 0.95, r_test


def test_online_posterior_ends_at_the_final_one(scene, posteriors):
    online = posteriors(1.5, "btom", [7], online=True).scenarios[0]
    final = posteriors(1.5, "btom", [7])[0]
    steps = np.array(online["online"]["arrangements"])
    assert online["online"]["actions"] == list(scene.scenario(7).action_labels)
    assert steps.shape == (len(scene.scenario(7).actions), 6)
    assert np.allclose(steps[-1], final, atol=1e-12)
    assert np.allclose(online["arrangements"], final, atol=1e-12)
    assert np.allclose(steps.sum(-1), 1.0)


def test_symmetric_paths_give_symmetric_posteriors(posteriors):
    """Scenario 4 enters and walks straight down the middle hallway: the agent never saw the
    side spots, so swapping what stands left and right changes nothing it saw (w1 = w2, as
    in the authors' model), and A at the middle spot is the best guess."""
    arr = posteriors(1.5, "btom", [4])[0]
    assert arr[0] == pytest.approx(arr[1], abs=1e-12)
    assert arr[0] > 0.4                                    # A at the middle spot


def test_custom_path_equals_the_stimulus(scene):
    mine = fc.make_scenario(scene, [4, 5, 6, 12])
    assert mine.actions == scene.scenario(5).actions and mine.states == scene.scenario(5).states
    with pytest.raises(ValueError, match="not one step"):
        fc.make_scenario(scene, [4, 5, 10])
    with pytest.raises(ValueError, match="not a free cell"):
        fc.make_scenario(scene, [4, 5, 11])
    with pytest.raises(ValueError, match="entry cell"):
        fc.make_scenario(scene, [5, 6])


def test_program_runs_under_enumerate_with_one_step_per_action(scene, plans):
    sc = scene.scenario(15)
    with ige.handlers.cache(store=plans):
        post = enumerate_posterior(fc.observer, scene, sc, 2.0)
    assert post.step_names == [f"action_{t}" for t in range(len(sc.actions))]
    assert post.probs("agent_prior").shape == (22,)
    assert post.step_probs("world").shape == (len(sc.actions), 24)


@pytest.mark.parametrize("beta", [0, -1.0, float("nan"), float("inf"), "abc", None])
def test_bad_beta_is_rejected(data, beta):
    with pytest.raises(ValueError, match="beta must be a positive number"):
        fc.run_experiment2(beta, data=data)


def test_bad_scenario_and_model_are_rejected(data):
    with pytest.raises(ValueError, match=r"unknown Experiment 2 scenario id 25; known ids are 1\.\.19"):
        fc.run_experiment2(1.5, scenario_ids=[25], data=data)
    with pytest.raises(ValueError, match="unknown Experiment 2 scenario id 'x'"):
        fc.run_experiment2(1.5, scenario_ids=["x"], data=data)
    with pytest.raises(ValueError, match="unknown model"):
        fc.run_experiment2(1.5, model="oracle", data=data)


def test_missing_data_dir_is_reported(tmp_path):
    with pytest.raises(DataNotFound):
        fc.run_experiment2(1.5, data_dir=tmp_path)
