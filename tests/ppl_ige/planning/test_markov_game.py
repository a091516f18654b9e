"""The grid-game rules (ppl_ige.planning.markov_game), checked against a scalar reference."""

import itertools

import numpy as np
import pytest
import torch

from ppl_ige.models.grid_games import make_game
from ppl_ige.planning.level_k import level_zero_policy
from ppl_ige.planning.markov_game import ACTIONS, MarkovGame, mdp_value_iteration, parse_grid

N, S, E, W, STAY = range(5)
STEP = {N: (-1, 0), S: (1, 0), E: (0, 1), W: (0, -1), STAY: (0, 0)}


def reference_outcomes(game, cells, actions):
    """The rules written out case by case: a list of (probability, final cells)."""
    pos = [game.grid.cells[c] for c in cells]
    open_cells = set(game.grid.cells)
    target = []
    for p, a in zip(pos, actions):
        t = (p[0] + STEP[a][0], p[1] + STEP[a][1])
        target.append(t if t in open_cells else p)
    moving = [target[i] != pos[i] for i in (0, 1)]
    if all(moving) and target[0] == target[1]:                       # contest: a random one gets in
        return [(0.5, (target[0], pos[1])), (0.5, (pos[0], target[1]))]
    if target[0] == pos[1] and target[1] == pos[0]:                   # no swapping
        return [(1.0, (pos[0], pos[1]))]
    final = list(target)
    for i in (0, 1):                                                  # into a square whose occupant stays
        if target[i] == pos[1 - i] and not moving[1 - i]:
            final[i] = pos[i]
    return [(1.0, tuple(final))]


def reference_row(game, state, a0, a1):
    """Expected next-state distribution (S,) and rewards (2,) by the reference rules."""
    index = {c: i for i, c in enumerate(game.grid.cells)}
    cells = game.state_cells[state]
    row, reward = np.zeros(game.num_states), np.zeros(2)
    cost = np.array([a0 != STAY, a1 != STAY], dtype=float)
    for prob, final in reference_outcomes(game, cells, (a0, a1)):
        ends = [index[f] for f in final]
        entered = [ends[i] != cells[i] and ends[i] in game.grid.goals[i] for i in (0, 1)]
        reward += prob * (10.0 * np.array(entered) - cost)
        row[game.terminal if any(entered) else game.state_index(*ends)] += prob
    return row, reward


@pytest.mark.parametrize("name", ["A", "B", "C", "D"])
def test_transition_tensor_matches_reference_rules_everywhere(name):
    game = make_game(name)
    P, R = game.transition.numpy(), game.reward.numpy()
    for s in range(game.num_states - 1):
        for a0, a1 in itertools.product(range(5), range(5)):
            row, reward = reference_row(game, s, a0, a1)
            np.testing.assert_allclose(P[s, a0 * 5 + a1], row, err_msg=f"{name} s={s} a={a0, a1}")
            np.testing.assert_allclose(R[s, a0 * 5 + a1], reward)
    np.testing.assert_allclose(P.sum(-1), 1.0)
    assert P[game.terminal, :, game.terminal].min() == 1.0 and R[game.terminal].max() == 0.0


CORRIDOR = MarkovGame(parse_grid("""
B . b . y . Y
"""), name="corridor")


def cell(game, rc):
    return game.grid.cells.index(rc)


def outcome(game, c0, c1, a0, a1):
    ends, prob = game.outcomes(cell(game, c0), cell(game, c1), a0, a1)
    return [(float(p), tuple(tuple(game.grid.cells[c] for c in e))) for p, e in zip(prob, ends) if p > 0]


def test_both_entering_one_square_a_random_one_gets_in_and_both_pay():
    assert outcome(CORRIDOR, (0, 2), (0, 4), E, W) == [(0.5, ((0, 3), (0, 4))), (0.5, ((0, 2), (0, 3)))]
    s = CORRIDOR.state_index(cell(CORRIDOR, (0, 2)), cell(CORRIDOR, (0, 4)))
    np.testing.assert_allclose(CORRIDOR.reward[s, E * 5 + W].numpy(), [-1.0, -1.0])


def test_swapping_fails_and_costs_both():
    assert outcome(CORRIDOR, (0, 2), (0, 3), E, W) == [(1.0, ((0, 2), (0, 3)))]
    s = CORRIDOR.state_index(cell(CORRIDOR, (0, 2)), cell(CORRIDOR, (0, 3)))
    np.testing.assert_allclose(CORRIDOR.reward[s, E * 5 + W].numpy(), [-1.0, -1.0])


def test_move_into_a_staying_occupant_fails_but_following_a_mover_succeeds():
    assert outcome(CORRIDOR, (0, 2), (0, 3), E, STAY) == [(1.0, ((0, 2), (0, 3)))]
    assert outcome(CORRIDOR, (0, 2), (0, 3), E, E) == [(1.0, ((0, 3), (0, 4)))]
    game = make_game("A")                      # into a player whose own move hits a wall
    assert outcome(game, (2, 0), (2, 1), E, S) == [(1.0, ((2, 0), (2, 1)))]


def test_walls_and_holes_block_moves_and_staying_is_free():
    game = make_game("B")
    assert outcome(game, (1, 1), (1, 3), S, S) == [(1.0, ((1, 1), (1, 3)))]   # holes below b and y
    assert outcome(game, (1, 0), (1, 4), W, E) == [(1.0, ((1, 0), (1, 4)))]   # the grid's edges
    s = game.start_state
    np.testing.assert_allclose(game.reward[s, S * 5 + STAY].numpy(), [-1.0, 0.0])
    assert game.transition[s, STAY * 5 + STAY, s] == 1.0


def test_entering_a_goal_ends_the_round_and_only_simultaneous_entries_both_score():
    c = CORRIDOR
    s = c.state_index(cell(c, (0, 1)), cell(c, (0, 4)))
    assert c.transition[s, W * 5 + E, c.terminal] == 1.0                         # blue enters B
    np.testing.assert_allclose(c.reward[s, W * 5 + E].numpy(), [9.0, -1.0])     # yellow not yet at Y
    s = c.state_index(cell(c, (0, 1)), cell(c, (0, 5)))
    np.testing.assert_allclose(c.reward[s, W * 5 + E].numpy(), [9.0, 9.0])
    game = make_game("C")                                                        # standing on a goal
    assert game.reward[game.start_state, STAY * 5 + STAY].abs().max() == 0       # scores nothing
    d = make_game("D")                                                           # other colour's goal
    s = d.state_index(cell(d, (1, 4)), cell(d, (1, 7)))
    assert d.transition[s, S * 5 + STAY, d.terminal] == 0.0                     # blue into a Y goal


def test_a_round_without_a_goal_ends_after_15_moves():
    from ppl_ige.models.grid_games import play_match

    rounds = play_match("C", rounds=3, seed=0, lesion="only-compete").rounds
    lengths = [len(r.moves) for r in rounds]
    assert max(lengths) <= 15
    for r in rounds:
        assert (len(r.moves) == 15) == (not r.entered.any())
    assert 15 in lengths


def test_mdp_value_iteration_matches_discounted_shortest_paths():
    d = make_game("D")
    P, R = d.solo_transition(0)
    V = mdp_value_iteration(P, R, discount=d.gamma).amax(-1)
    centre = -1 + 0.9 * (-1 + 10)                          # E then N into the centre B goal
    assert V[cell(d, (1, 3))].item() == pytest.approx(centre)
    assert V[cell(d, (1, 2))].item() == pytest.approx(-1 + 0.9 * (-1 + 10))   # W, W: the side goal
    assert V[cell(d, (1, 1))].item() == pytest.approx(9.0)                    # W: the side goal
    side = -1 - 0.9 - 0.81 + 0.81 * 10
    pi0 = level_zero_policy(d, 0, beta=4.0)
    assert pi0[d.start_state, E] > pi0[d.start_state, W]   # alone, blue prefers the centre (8 > 7)
    assert centre > side


def test_mdp_value_iteration_batches_over_leading_dimensions_with_the_action_axis_last():
    d = make_game("D")
    P, R = d.solo_transition(0)                                  # (S, A, S'), (S, A)
    rewards = torch.stack([R, 2.0 * R, R - 1.0])                 # (3, S, A): one P shared
    Q = mdp_value_iteration(P, rewards, discount=d.gamma)
    assert Q.shape == (3,) + R.shape
    for i in range(3):
        torch.testing.assert_close(Q[i], mdp_value_iteration(P, rewards[i], discount=d.gamma))
        torch.testing.assert_close(Q[i], mdp_value_iteration(P.expand(3, *P.shape), rewards,
                                                             discount=d.gamma)[i])
    with pytest.raises(TypeError):
        mdp_value_iteration(P, R, d.gamma)                       # the discount is a keyword


def test_parse_grid_and_game_reject_bad_maps():
    with pytest.raises(ValueError, match="unknown map character"):
        parse_grid("b . x\n")
    with pytest.raises(ValueError, match="two distinct start"):
        MarkovGame(parse_grid("B . b . Y\n"))
    with pytest.raises(ValueError, match="gamma"):
        MarkovGame(parse_grid("B b . y Y\n"), gamma=1.0)
    with pytest.raises(ValueError, match="cannot share"):
        CORRIDOR.state_index(1, 1)
    assert len(ACTIONS) == 5 and torch.is_tensor(CORRIDOR.transition)
