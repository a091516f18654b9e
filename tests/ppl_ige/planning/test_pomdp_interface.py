"""The one POMDP interface: the food trucks' and the food carts' POMDPs implement it, and the two
belief planners agree on a POMDP both can solve exactly (belief-grid value iteration where every
reachable belief is a grid point, against value iteration over the reachable beliefs)."""

import pytest
import torch

from ppl_ige import protocols as P
from ppl_ige.planning.belief_grid import BeliefGrid
from ppl_ige.planning.markov_game import MarkovGame
from ppl_ige.planning.pomdp import GridPOMDP, belief_grid_value_iteration, belief_rewards, belief_transitions
from ppl_ige.planning.reachable_beliefs import (
    DeterministicPOMDP,
    reachable_belief_value_iteration,
    reachable_beliefs,
)

LEFT, RIGHT, EAT = range(3)


def corridor() -> DeterministicPOMDP:
    """Cells 0..3 and an absorbing state 4; the food is at cell 0 (world 0) or cell 3 (world 1).
    At either end the agent sees whether the food is there (percept 1: food, 2: none); moving
    costs 1, eating where the food is ends the episode with +10, eating elsewhere costs 1."""
    S, A, W, T = 5, 3, 2, 4
    nxt = torch.empty(S, A, W, dtype=torch.long)
    reward = torch.full((S, A, W), -1.0, dtype=torch.float64)
    for s in range(4):
        nxt[s, LEFT], nxt[s, RIGHT], nxt[s, EAT] = max(s - 1, 0), min(s + 1, 3), s
    for w, food in enumerate((0, 3)):
        nxt[food, EAT, w], reward[food, EAT, w] = T, 10.0
    nxt[T], reward[T] = T, 0.0
    percept = torch.zeros(S, W, dtype=torch.long)
    percept[0], percept[3] = torch.tensor([1, 2]), torch.tensor([2, 1])
    terminal = torch.zeros(S, dtype=torch.bool)
    terminal[T] = True
    return DeterministicPOMDP(nxt, percept, reward, terminal, discount=0.9)


def test_both_belief_planners_read_one_interface_and_agree_where_both_are_exact():
    det = corridor()
    grid_pomdp = GridPOMDP.from_pomdp(det)
    for pomdp in (det, grid_pomdp):
        assert isinstance(pomdp, P.POMDP)
        assert (pomdp.num_states, pomdp.num_actions, pomdp.num_worlds, pomdp.num_percepts) == (5, 3, 2, 3)
    assert torch.equal(grid_pomdp.next_state[0], det.next_state)
    assert torch.equal(grid_pomdp.percept_probs[0], det.percept_probs)
    assert torch.equal(det.percept_probs.argmax(-1), det.percept)

    beliefs = reachable_beliefs(det, torch.tensor([[0.5, 0.5]]))
    exact = reachable_belief_value_iteration(det, beliefs, tol=1e-13)
    grid = BeliefGrid(2, 2)  # (1, 0), (.5, .5), (0, 1): every reachable belief
    reward = det.reward.permute(0, 2, 1)[None, None]          # (L, D, C, W, A)
    q = belief_grid_value_iteration(belief_transitions(grid_pomdp, grid), belief_rewards(reward, grid),
                                    discount=det.discount, iterations=400, dtype=torch.float64)[0, 0]
    point = [int(((grid.points - b).abs().amax(-1) < 1e-12).nonzero()) for b in beliefs.beliefs]
    live = ~det.terminal
    torch.testing.assert_close(q[point][:, live], exact.q[:, live], atol=1e-9, rtol=0)
    assert exact.q[0, 1].argmax() in (LEFT, RIGHT) and exact.q[beliefs.index_of(0, [True, False]), 0, EAT] > 9


@pytest.mark.parametrize("experiment", [1, 2])
def test_the_food_trucks_and_the_food_carts_implement_it(experiment):
    if experiment == 1:
        from ppl_ige.models.btom import food_trucks as ft
        from ppl_ige.models.btom.data import load_exp1

        body = ft.FoodTruckScene.from_data(load_exp1()).body
        pomdp = GridPOMDP(body.next_cell(), body.percepts())
        shape = (pomdp.num_layouts, pomdp.num_states, pomdp.num_actions, pomdp.num_worlds)
        assert pomdp.next_state.shape == shape
    else:
        from ppl_ige.models.btom import food_carts as fc
        from ppl_ige.models.btom.data import load_exp2

        scene = fc.CartScene.from_data(load_exp2())
        pomdp = scene.world.pomdp(scene.task)
        assert pomdp.next_state.shape == (pomdp.num_states, pomdp.num_actions, pomdp.num_worlds)
    assert isinstance(pomdp, P.POMDP)
    assert pomdp.percept_probs.shape[-3:] == (pomdp.num_states, pomdp.num_worlds, pomdp.num_percepts)
    torch.testing.assert_close(pomdp.percept_probs.sum(-1), torch.ones(pomdp.percept_probs.shape[:-1],
                                                                       dtype=pomdp.percept_probs.dtype))


def test_the_old_count_names_warn_and_read_the_new_ones():
    grid = BeliefGrid(3, 2)
    transitions = belief_transitions(GridPOMDP.from_pomdp(corridor()), BeliefGrid(2, 2))
    for obj, old, new in ((grid, "n_points", "num_points"), (grid, "n_worlds", "num_worlds"),
                          (transitions, "n_states", "num_states"), (transitions, "n_cells", "num_cells")):
        with pytest.warns(DeprecationWarning, match=f"{type(obj).__name__}.{new}"):
            assert getattr(obj, old) == getattr(obj, new)
    assert MarkovGame.n_states.new == "num_states"
