"""Joint intentions in grid games (models/grid_games; Kleiman-Weiner et al. 2016)."""

import json
import subprocess
import sys

import numpy as np
import pytest
import torch

import ppl_ige as ige
import ppl_ige.inference as inference
from ppl_ige.models import grid_games as gg
from ppl_ige.models.grid_games import constants as K
from ppl_ige.planning.joint_planning import JointPlanner, joint_q
from ppl_ige.planning.level_k import LevelKPlanner
from ppl_ige.planning.markov_game import PlayerTask

N, S, E, W, STAY = range(5)
SEEDS = K.EVALUATION_SEEDS[:6]


@pytest.fixture(scope="module")
def tables():
    """Each game's policy tables at beta 4, k 1, built once for this module's tests."""
    return {name: gg.PolicyTables(gg.make_game(name), 4.0, 1) for name in "ABCD"}


def first_move(policy, game):
    return policy.probs[game.start_state]


def cooperative_rounds(tables, name, w=0.5, n=60, seed=0, intentions=(1, 1)):
    game, tab = tables[name].game, tables[name]
    rng = np.random.default_rng(seed)
    coop = tab.cooperate(w)
    return [gg.play_round(game, rng, coop, tab.compete, np.array(intentions))
            for _ in range(n)]


# --- planning facts -----------------------------------------------------------------------------

def test_game_d_cooperative_marginals_take_the_side_goals_together(tables):
    d = gg.make_game("D")
    blue, yellow = (first_move(JointPlanner()(d, PlayerTask(i)), d) for i in (0, 1))
    assert int(blue.argmax()) == W and int(yellow.argmax()) == E          # each heads for its side goal
    assert blue[W] * yellow[E] > blue[E] * yellow[W]                     # both to the side over both centre
    # the side-goal value in closed form: three moves, goal on the third (7 points undiscounted)
    side = -1 - 0.9 - 0.81 + 0.81 * 10
    q = joint_q(d, 0.5)[d.start_state]
    assert float(q[W * 5 + E]) == pytest.approx(side)
    rounds = cooperative_rounds(tables, "D")
    assert np.mean([r.joint_success for r in rounds]) > 0.8


def test_game_d_level_one_players_head_for_the_centre_and_collide(tables):
    d = gg.make_game("D")
    blue, yellow = (first_move(LevelKPlanner(k=1)(d, PlayerTask(i)), d) for i in (0, 1))
    assert blue[E] > 0.95 and yellow[W] > 0.95
    rounds = cooperative_rounds(tables, "D", intentions=(0, 0))
    centre = d.grid.cells.index((1, 4))
    contested = [tuple(r.moves[0]) == (E, W) for r in rounds]
    assert np.mean(contested) > 0.9                                      # both try the centre square
    assert not any(r.joint_success for r in rounds)
    assert all(r.entered.sum() == 1 for r in rounds)                     # the centre's winner scores alone
    assert centre == d.neighbour[d.grid.starts[0], E] == d.neighbour[d.grid.starts[1], W]


def test_game_c_who_goes_around_is_a_tie_at_half_and_the_disfavoured_player_otherwise(tables):
    c = gg.make_game("C")
    around = {}
    for w in (0.3, 0.5, 0.7):
        blue, yellow = (first_move(JointPlanner(w=w)(c, PlayerTask(i)), c) for i in (0, 1))
        around[w] = (float(blue[N]), float(yellow[N]))
    assert around[0.5][0] == pytest.approx(around[0.5][1], abs=1e-12)
    assert around[0.7][1] > 0.8 > 0.1 > around[0.7][0]         # w > 0.5 favours blue: yellow goes round
    assert around[0.3][0] > 0.8 > 0.1 > around[0.3][1]
    rounds = cooperative_rounds(tables, "C", w=0.7)
    went_round = np.array([[(r.moves[:, i] == N).any() for i in (0, 1)] for r in rounds])
    assert went_round[:, 1].mean() > 0.8 > 0.2 > went_round[:, 0].mean()


def test_game_b_is_a_crossing_game_that_cooperators_solve(tables):
    """In B each goal stands over the other player: both must cross, one stepping aside into an
    alcove. The joint plan does this (both score together), the competitors never do."""
    b = gg.make_game("B")
    assert [b.grid.cells[g] for g in b.grid.goals[0]] == [(0, 3)]
    assert [b.grid.cells[g] for g in b.grid.goals[1]] == [(0, 1)]
    together = [gg.play_match("B", rounds=30, seed=s, lesion="only-cooperate",
                             tables=tables["B"]).joint_success.mean()
                for s in SEEDS[:3]]
    apart = [gg.play_match("B", rounds=30, seed=s, lesion="only-compete",
                          tables=tables["B"]).joint_success.mean()
             for s in SEEDS[:3]]
    assert np.mean(together) >= 0.6 and np.mean(apart) <= 0.2


# --- intention inference --------------------------------------------------------------------------

def observed(round_, observer):
    return round_.states, round_.moves[:, 1 - observer]


@pytest.mark.parametrize("name,w,norm", [("D", 0.5, 0.0), ("C", 0.7, 0.0), ("A", 0.5, 0.5)])
def test_enumerate_on_the_program_equals_the_direct_bayes_update(tables, name, w, norm):
    game, tab = tables[name].game, tables[name]
    rng = np.random.default_rng(1)
    counts = np.zeros((game.num_states, 25))
    counts[game.start_state, N * 5 + N] = 2.0
    coop = tab.cooperate(w, counts if norm else None, norm)
    for intentions in [(1, 1), (1, 0), (0, 1)]:
        rnd = gg.play_round(game, rng, coop, tab.compete, np.array(intentions))
        for observer in (0, 1):
            states, moves = observed(rnd, observer)
            post = inference.enumerate_posterior(gg.intention_model, game, observer, states, moves, w=w,
                                       norm_counts=torch.from_numpy(counts) if norm else None,
                                       norm_weight=norm)
            assert post.support("cooperative").tolist() == [0.0, 1.0]
            np.testing.assert_allclose(post.step_probs("cooperative")[:, 1].numpy(), rnd.p_trace[:, observer],
                                       rtol=1e-9, atol=1e-12)
            assert post.step_names == [f"move_{t}" for t in range(len(moves))]


def test_the_intention_latent_picks_the_planner_behind_plan_and_plans_are_cached(tables):
    d = gg.make_game("D")
    rnd = cooperative_rounds(tables, "D", n=1)[0]
    states, moves = observed(rnd, 0)
    with ige.handlers.cache() as c, ige.handlers.record(types=("plan",)) as rec:
        inference.enumerate_posterior(gg.intention_model, d, 0, states, moves)
        inference.enumerate_posterior(gg.intention_model, d, 0, states, moves)
    planners = [type(e["kwargs"]["planner"]).__name__ for e in rec.entries]
    assert planners[:3] == ["LevelKPlanner", "JointPlanner", "ByIntention"]   # nested plans finish first
    assert c.misses == 3 and c.hits == 1                     # the second inference reuses the plans
    policy = rec.values("plan")[2]
    assert policy.probs.shape == (2, d.num_states, 5)          # one plan per enumerated intention
    torch.testing.assert_close(policy.probs[1], JointPlanner()(d, PlayerTask(1)).probs)
    torch.testing.assert_close(policy.probs[0], LevelKPlanner()(d, PlayerTask(1)).probs)


def test_both_scoring_raises_p_cooperative_more_in_the_dilemmas_than_in_a(tables):
    raised = {}
    for name in "ACD":
        both = [r for r in cooperative_rounds(tables, name, n=80) if r.joint_success]
        assert len(both) >= 40
        raised[name] = np.mean([r.p_cooperative for r in both]) - 0.5
    assert min(raised["C"], raised["D"]) > raised["A"] + 0.1
    assert raised["A"] > 0.1


def test_beta_to_zero_leaves_the_posterior_at_the_prior(tables):
    d = gg.make_game("D")
    rnd = cooperative_rounds(tables, "D", n=1)[0]
    for prior in (0.5, 0.3):
        post = inference.enumerate_posterior(gg.intention_model, d, 1, *observed(rnd, 1), beta=0.0,
                                             prior=prior)
        np.testing.assert_allclose(post.step_probs("cooperative")[:, 1].numpy(), prior, atol=1e-12)
    match = gg.play_match("D", rounds=4, seed=0, beta=0.0)
    # moves carry no evidence: every belief stays at its round's prior (which reciprocity moves)
    assert all(np.allclose(r.p_trace, r.prior[::-1]) for r in match.rounds)


def test_a_lesion_is_the_program_with_a_point_mass_prior(tables):
    d = gg.make_game("D")
    rnd = cooperative_rounds(tables, "D", n=1, intentions=(0, 0))[0]       # competitive moves
    post = inference.enumerate_posterior(gg.intention_model, d, 0, *observed(rnd, 0), prior=1.0)
    assert post.probs("cooperative")[1] > 1 - 1e-6
    for lesion, p in [("only-cooperate", 1.0), ("only-compete", 0.0)]:
        match = gg.play_match("A", rounds=5, seed=3, lesion=lesion, tables=tables["A"])
        assert all((r.p_cooperative == p).all() and (r.intentions == p).all() for r in match.rounds)


def test_the_intention_program_runs_under_smc(tables):
    d = gg.make_game("D")
    rnd = cooperative_rounds(tables, "D", n=1, seed=4, intentions=(1, 0))[0]
    states, moves = observed(rnd, 0)
    exact = inference.enumerate_posterior(gg.intention_model, d, 0, states, moves)
    post = inference.smc(gg.intention_model, d, 0, states, moves, num_particles=2000, seed=0)
    np.testing.assert_allclose(post.step_probs("cooperative")[:, 1].numpy(),
                               exact.step_probs("cooperative")[:, 1].numpy(), atol=0.05)
    assert post.log_evidence == pytest.approx(exact.log_evidence, abs=max(0.1, 4 * post.log_evidence_se))


def test_intention_model_rejects_bad_input():
    d = gg.make_game("D")
    with pytest.raises(ValueError, match="observer"):
        inference.enumerate_posterior(gg.intention_model, d, 2, [d.start_state], [0])
    with pytest.raises(ValueError, match="states but"):
        inference.enumerate_posterior(gg.intention_model, d, 0, [d.start_state], [0, 1])
    with pytest.raises(ValueError, match="unknown grid game"):
        gg.make_game("E")
    with pytest.raises(ValueError, match="unknown lesion"):
        gg.play_match("A", lesion="only-dance")
    with pytest.raises(ValueError, match="w must be"):
        JointPlanner(w=1.5)


# --- the norm bonus ---------------------------------------------------------------------------------

def test_norm_bonus_adds_counts_of_past_joint_actions_to_the_joint_q():
    a = gg.make_game("A")
    counts = torch.zeros(a.num_states, 25, dtype=torch.float64)
    counts[a.start_state, N * 5 + W] = 3.0
    plain = JointPlanner()(a, PlayerTask(0)).joint[a.start_state]
    normed = JointPlanner(norm_counts=counts, norm_weight=0.25)(a, PlayerTask(0)).joint[a.start_state]
    ratio = (normed / plain)
    assert float(ratio[N * 5 + W] / ratio[N * 5 + N]) == pytest.approx(np.exp(4.0 * 0.25 * 3.0))
    assert JointPlanner(norm_counts=counts).cache_key() == JointPlanner().cache_key()   # eta = 0: no norm


# --- repeated play --------------------------------------------------------------------------------

def test_repeated_play_is_reproducible_and_its_intentions_follow_the_chains_transition():
    m1, m2 = gg.play_match("C", 8, seed=5), gg.play_match("C", 8, seed=5)
    assert m1.to_json() == m2.to_json()
    # over many rounds, a player does what reciprocity recommends (cooperate iff its belief that
    # the other cooperated is >= 1/2) with probability 1 - lapse
    rule = gg.Reciprocity()
    tables = gg.PolicyTables(gg.make_game("A"), 4.0, 1)
    followed, total = 0, 0
    for seed in range(300, 340):
        rounds = gg.play_match("A", 30, seed=seed, tables=tables).rounds
        for prev, nxt in zip(rounds, rounds[1:]):
            followed += int(((prev.p_cooperative >= 0.5).astype(int) == nxt.intentions).sum())
            total += 2
    rate, se = followed / total, np.sqrt(rule.lapse * (1 - rule.lapse) / total)
    assert abs(rate - (1 - rule.lapse)) < 3 * se                 # 2,320 choices: se 0.0045


def test_matches_with_separate_stores_share_no_state():
    """Two callers, each with its own plan store and tables, get identical matches; the stores
    hold equal keys but separate plans, and nothing is kept in the module between calls."""
    stores = [{}, {}]
    tabs = [gg.PolicyTables(gg.make_game("C"), 4.0, 1, store=store) for store in stores]
    m1, m2 = (gg.play_match("C", 8, seed=2, tables=t) for t in tabs)
    assert m1.to_json() == m2.to_json() == gg.play_match("C", 8, seed=2).to_json()
    assert stores[0] and stores[0].keys() == stores[1].keys()
    assert all(stores[0][key] is not stores[1][key] for key in stores[0])
    assert not any(hasattr(gg, name) for name in ("_PLAN_STORE", "policy_tables"))
    with pytest.raises(ValueError, match="tables are of game"):
        gg.play_match("D", 2, tables=tabs[0])
    with pytest.raises(ValueError, match="tables are of game"):
        gg.play_match("C", 2, beta=2.0, tables=tabs[0])


def test_the_game_planners_follow_the_planner_protocol():
    from ppl_ige.protocols import Planner, Task

    d = gg.make_game("D")
    by_intention = gg.planners()
    for planner in (JointPlanner(), LevelKPlanner(), by_intention):
        assert isinstance(planner, Planner) and planner.cache_key()
    assert isinstance(PlayerTask(1), Task) and PlayerTask(1).batch_shape == ()
    policy = ige.plan(d, PlayerTask(0), planner=by_intention, intention=torch.tensor([0, 1]))
    assert policy.probs.shape == (2, d.num_states, 5)
    with pytest.raises(TypeError):
        by_intention(d, PlayerTask(0), torch.tensor(1))              # the intention is a keyword
    with pytest.raises(TypeError, match="takes no options"):
        ige.plan(d, PlayerTask(0), planner=JointPlanner(), horizon=3)
    with pytest.raises(TypeError, match="takes no options"):
        by_intention(d, PlayerTask(0), intention=1, start=0)


def test_virtual_bargaining_infers_who_was_favoured_and_a_convention_forms_in_c(tables):
    c = gg.make_game("C")
    blue, yellow = c.grid.starts
    top_left, top_right = c.grid.cells.index((0, 0)), c.grid.cells.index((0, 1))
    yellow_round = ([c.start_state, c.state_index(blue, top_right), c.state_index(blue, top_left)],
                    [[STAY, N], [STAY, W], [E, S]])
    blue_round = ([c.start_state, c.state_index(top_left, yellow), c.state_index(top_right, yellow)],
                  [[N, STAY], [E, STAY], [S, W]])
    grid = gg.W_GRID.numpy()
    assert gg.weight_posterior(tables["C"], [yellow_round]) @ grid > 0.6    # yellow went round: blue favoured
    assert gg.weight_posterior(tables["C"], [blue_round]) @ grid < 0.4
    assert gg.weight_posterior(tables["C"], [yellow_round, blue_round]) @ grid == pytest.approx(0.5)
    around = {True: [], False: []}
    for seed in SEEDS:
        for r in gg.play_match("C", 30, seed=seed, lesion="only-cooperate", tables=tables["C"]).rounds:
            if r.w != 0.5:
                around[r.w > 0.5].append([(r.moves[:, i] == N).any() for i in (0, 1)])
    favours_blue, favours_yellow = np.mean(around[True], 0), np.mean(around[False], 0)
    assert favours_blue[1] > 0.8 > 0.3 > favours_blue[0]                # the disfavoured player goes round
    assert favours_yellow[0] > 0.6 > 0.4 > favours_yellow[1]


# --- the command line -------------------------------------------------------------------------------

def cli(*args):
    return subprocess.run([sys.executable, "-m", "ppl_ige.models.cli", "grid-game", *args],
                          capture_output=True, text=True, timeout=120)


def test_cli_json_contract(tables):
    p = cli("D", "--rounds", "3", "--seed", "0", "--json")
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    assert out["game"] == "D" and len(out["rounds"]) == 3
    reference = gg.play_match("D", 3, seed=0, tables=tables["D"]).to_json()
    assert out["rounds"] == json.loads(json.dumps(reference["rounds"]))
    for r in out["rounds"]:
        assert isinstance(r["joint_success"], bool) and len(r["scores"]) == 2
        assert all(len(m) == 2 and set(m) <= {"N", "S", "E", "W", "stay"} for m in r["moves"])
        assert all(0.0 <= p <= 1.0 for p in r["p_cooperative"])


@pytest.mark.parametrize("args", [["E"], ["A", "--rounds", "0"], ["A", "--lesion", "none"],
                                  ["A", "--beta", "-1"], ["A", "--seed", "-3"], ["A", "--beta", "nan"]])
def test_cli_bad_input_exits_2_with_one_line(args, capsys):
    from ppl_ige.models.cli import main

    assert main(["grid-game", *args]) == 2
    out = capsys.readouterr()
    assert len(out.err.strip().splitlines()) == 1 and out.out == ""
