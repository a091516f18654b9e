"""The repeated-play model (models/grid_games/repeated.py): its filter and its Pyro program
against brute-force enumeration over every sequence of intentions of a short match."""

import itertools

import numpy as np
import pytest

from ppl_ige.inference import enumerate_posterior
from ppl_ige.models import grid_games as gg
from ppl_ige.models.grid_games.repeated import Reciprocity, RoundPolicies, filter_match, repeated_play_model


@pytest.fixture(scope="module")
def tables():
    return {name: gg.PolicyTables(gg.make_game(name), 4.0, 1) for name in "AD"}


def short_match(tables, name, intentions, moves=4, seed=0, w=(0.5, 0.3, 0.7, 0.5)):
    """Rounds played with the given intentions (cut to ``moves`` moves), each with its own w."""
    tab = tables[name]
    rng = np.random.default_rng(seed)
    rounds, policies = [], []
    for r, intent in enumerate(intentions):
        pol = RoundPolicies(tab.cooperate(w[r % len(w)]), tab.compete)
        played = gg.play_round(tab.game, rng, pol.cooperate, pol.compete, np.array(intent))
        rounds.append((played.states[:moves], played.moves[:moves]))
        policies.append(pol)
    return rounds, policies


def brute_force(rounds, policies, rule, prior, upto):
    """P(I_j^r = 1 | D_{1..upto}) for every r <= upto by summing over all 4^upto intention
    sequences; each transition's belief c from the same brute force over the shorter prefix."""
    beliefs = np.zeros((upto, 2))
    for k in range(1, upto):
        beliefs[k - 1] = brute_force(rounds, policies, rule, prior, k)[k - 1][::-1]
    total, marg = 0.0, np.zeros((upto, 2))
    for seq in itertools.product((0, 1), repeat=2 * upto):
        intent = np.array(seq).reshape(upto, 2)
        p = 1.0
        for r in range(upto):
            for j in (0, 1):
                if r == 0:
                    q = prior
                else:
                    recip = rule.reciprocate(beliefs[r - 1, j])
                    q = rule.inertia * intent[r - 1, j] + (1 - rule.inertia) * recip
                p *= q if intent[r, j] else 1 - q
                states, moves = rounds[r]
                table = policies[r].cooperate[j] if intent[r, j] else policies[r].compete[j]
                p *= np.prod(table[states, moves[:, j]])
        total += p
        marg += p * intent
    return marg / total


@pytest.mark.parametrize("name, intentions, rule", [
    ("A", [(1, 0), (0, 0), (1, 1)], Reciprocity(lapse=0.1, inertia=0.3)),
    ("D", [(0, 1), (1, 1), (0, 0)], Reciprocity(lapse=0.05, inertia=0.0)),
    ("D", [(1, 1), (0, 1), (1, 0)], Reciprocity(lapse=0.2, inertia=0.6, rule="matching")),
])
def test_the_filter_and_the_pyro_program_equal_brute_force(tables, name, intentions, rule):
    rounds, policies = short_match(tables, name, intentions)
    R = len(rounds)
    f = filter_match(rounds, policies, rule, prior=0.5)
    for r in range(R):
        exact = brute_force(rounds, policies, rule, 0.5, r + 1)
        np.testing.assert_allclose(f.ends[r], exact[r], atol=1e-12)          # filtered
    smoothed = brute_force(rounds, policies, rule, 0.5, R)
    post = enumerate_posterior(repeated_play_model, rounds, policies, rule, f.ends[:, ::-1], 0.5)
    got = np.array([[float(post.probs(f"intent_{j}_{r}")[1]) for j in (0, 1)] for r in range(R)])
    np.testing.assert_allclose(got, smoothed, atol=1e-10)
    # move by move: after each of round r's moves, the program's filtered marginal is the filter's trace
    step = 0
    for r, (states, _) in enumerate(rounds):
        for t in range(len(states)):
            step += 2
            for j in (0, 1):
                p = float(post.step_probs(f"intent_{j}_{r}")[step - 1][1])
                assert p == pytest.approx(f.traces[r][t, j], abs=1e-10)


def test_a_lesion_fixes_every_rounds_intention(tables):
    rounds, policies = short_match(tables, "A", [(0, 1), (1, 0), (0, 0)])
    for prior in (0.0, 1.0):
        f = filter_match(rounds, policies, Reciprocity(lapse=0.1), prior=prior)
        assert (f.ends == prior).all() and (f.priors == prior).all()


def test_bad_rules_are_refused():
    with pytest.raises(ValueError, match="lapse"):
        Reciprocity(lapse=0.7)
    with pytest.raises(ValueError, match="inertia"):
        Reciprocity(inertia=-0.1)
    with pytest.raises(ValueError, match="rule"):
        Reciprocity(rule="tit-for-tat")


@pytest.mark.parametrize("name", "ABCD")
def test_the_players_beliefs_are_the_models_filter_and_an_observer_reproduces_them(name):
    tables = gg.PolicyTables(gg.make_game(name), 4.0, 1)
    match = gg.play_match(name, rounds=12, seed=101, tables=tables)
    result, ws = gg.observe_match(tables, [(r.states, r.moves) for r in match.rounds])
    np.testing.assert_array_equal(ws, [r.w for r in match.rounds])
    for r, rnd in enumerate(match.rounds):
        np.testing.assert_allclose(rnd.p_trace, result.traces[r][:, ::-1], atol=1e-12)
        np.testing.assert_allclose(rnd.prior, result.priors[r], atol=1e-12)


def test_virtual_bargaining_counts_each_round_by_the_posterior_that_both_cooperated(tables):
    tab = tables["A"]
    rounds, _ = short_match(tables, "A", [(1, 1), (0, 1), (1, 1)], moves=6)
    q = np.array([0.9, 0.0, 0.4])
    log_lik = np.stack([tab.log_joint_grid[:, s, tab.game.joint_index(m[:, 0], m[:, 1])].sum(-1)
                        for s, m in rounds])                            # (3 rounds, 21 weights), by hand
    expected = np.exp(q @ log_lik - (q @ log_lik).max())
    np.testing.assert_allclose(gg.weight_posterior(tab, rounds, q), expected / expected.sum(), rtol=1e-12)
    # a round in which someone surely competed says nothing about w
    np.testing.assert_allclose(gg.weight_posterior(tab, rounds, q),
                               gg.weight_posterior(tab, [rounds[0], rounds[2]], q[[0, 2]]), rtol=1e-12)
    with pytest.raises(ValueError, match="weights"):
        gg.weight_posterior(tab, rounds, q[:2])
