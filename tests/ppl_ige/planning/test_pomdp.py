"""Belief grid, belief update and belief-space value iteration against brute force and hand solutions."""

import itertools

import pytest
import torch

from ppl_ige.agents import BeliefPlan, BeliefSupport, GridBeliefAgent
from ppl_ige.planning.belief_grid import BeliefGrid
from ppl_ige.planning.pomdp import GridPOMDP, belief_grid_value_iteration, belief_rewards, belief_transitions


def test_grid_points_and_barycentric_weights():
    grid = BeliefGrid(3, 6)
    pts = grid.points
    assert pts.shape == (28, 3)
    torch.testing.assert_close(pts.sum(-1), torch.ones(28, dtype=torch.float64))
    b = torch.distributions.Dirichlet(torch.ones(3, dtype=torch.float64)).sample((500,))
    index, w = grid.barycentric(b)
    assert (w >= 0).all()
    torch.testing.assert_close(w.sum(-1), torch.ones(500, dtype=torch.float64))
    torch.testing.assert_close((w[..., None] * pts[index]).sum(-2), b)       # linear precision
    assert ((pts[index] - b[:, None]).abs().amax(-1) <= 1 / 6 + 1e-12).all()  # vertices are neighbours
    index, w = grid.barycentric(pts)
    torch.testing.assert_close(index[torch.arange(28), w.argmax(-1)], torch.arange(28))
    torch.testing.assert_close(w.amax(-1), torch.ones(28, dtype=torch.float64))
    with pytest.raises(ValueError):
        grid.barycentric(torch.ones(2, 2))
    with pytest.raises(ValueError):
        BeliefGrid(1, 3)


def test_freudenthal_simplex_contains_the_belief():
    """The three vertices' convex hull is one of the 36 cells of the 6-grid: the vertices
    differ pairwise by at most one grid step, and interpolation of a function on the grid
    is linear inside each cell (checked on a quadratic: exact at vertices, bounded between)."""
    grid = BeliefGrid(3, 6)
    b = torch.tensor([[0.31, 0.52, 0.17], [0.9, 0.05, 0.05], [1 / 3, 1 / 3, 1 / 3]], dtype=torch.float64)
    index, w = grid.barycentric(b)
    lj = grid.lovejoy_points[index]                                           # (3, n, n)
    steps = (lj[:, :, None] - lj[:, None, :]).abs().sum(-1)
    assert steps.max() <= 2
    f = (grid.points ** 2).sum(-1)
    interp = (w * f[index]).sum(-1)
    assert (interp >= (b ** 2).sum(-1) - 1e-12).all()                        # a convex f is over-estimated


def _tiny_pomdp():
    """Two worlds; cells 0 (start), 1 (the spot), 2 (finished); actions stay, move (0<->1), eat.
    At cell 1 the agent sees the world; eating there finishes in world 0 only."""
    W, C, A = 2, 3, 3
    nxt = torch.empty(1, W, C, A, dtype=torch.long)
    for w, c in itertools.product(range(W), range(C)):
        nxt[0, w, c] = torch.tensor([c, {0: 1, 1: 0, 2: 2}[c], 2 if (c == 1 and w == 0) or c == 2 else c])
    percepts = torch.zeros(1, C, W, 3)
    percepts[0, 0, :, 2] = 1.0
    percepts[0, 2, :, 2] = 1.0
    percepts[0, 1, 0, 0] = 1.0
    percepts[0, 1, 1, 1] = 1.0
    reward = torch.zeros(1, 1, C, W, A, dtype=torch.float64)
    reward[..., 1] = -1.0
    reward[..., 2] = -1.0
    reward[0, 0, 1, 0, 2] += 10.0
    return GridPOMDP(nxt, percepts), reward


def test_value_iteration_matches_a_hand_solution():
    pomdp, reward = _tiny_pomdp()
    grid = BeliefGrid(2, 2)                                                   # points (1,0), (.5,.5), (0,1)
    pts = grid.points
    g_half = int(((pts - 0.5).abs().sum(-1) < 1e-12).nonzero())
    g_w0 = int((pts[:, 0] == 1).nonzero())
    T = belief_transitions(pomdp, grid)
    R = belief_rewards(reward, grid)
    gamma = 0.9
    Q1 = belief_grid_value_iteration(T, R, discount=gamma, iterations=1)[0, 0]
    torch.testing.assert_close(Q1.double(), R[0, 0], atol=1e-6, rtol=0)
    Q2 = belief_grid_value_iteration(T, R, discount=gamma, iterations=2)[0, 0].double()
    # by hand: V1(b, 1) = max(0, 10 p - 1), V1(b, 0) = 0; moving 0 -> 1 reveals the world.
    assert Q2[g_half, 0, 1] == pytest.approx(-1 + gamma * 0.5 * 9, abs=1e-5)
    assert Q2[g_half, 0, 0] == pytest.approx(0.0, abs=1e-6)
    assert Q2[g_w0, 1, 2] == pytest.approx(9.0, abs=1e-5)
    assert Q2[g_w0, 1, 0] == pytest.approx(gamma * 9, abs=1e-5)
    assert Q2[g_half, 1, 2] == pytest.approx(4.0, abs=1e-5)                # -1 + 10 * 0.5, then unfinished
    Q3 = belief_grid_value_iteration(T, R, discount=gamma, iterations=3)[0, 0].double()
    # from cell 0: move (-1), then in world 0 eat (9) -> -1 + gamma * 0.5 * 9 = 3.05; V2(b,0) = 3.05
    assert Q3[g_half, 0, 0] == pytest.approx(gamma * 3.05, abs=1e-5)


def test_belief_transitions_are_bayes_then_barycentric():
    """Brute force: for each (belief point, cell, action) the expected successor belief equals
    Σ_{c', o} P(c', o) · Bayes posterior, and the successor cells carry P(c')."""
    torch.manual_seed(0)
    W, C, A, O = 3, 4, 2, 3
    nxt = torch.randint(0, C, (1, W, C, A))
    percepts = torch.distributions.Dirichlet(torch.ones(O, dtype=torch.float64)).sample((1, C, W))
    grid = BeliefGrid(W, 4)
    dense = belief_transitions(GridPOMDP(nxt, percepts), grid).dense()[0, :, :, :, 0]   # (G, C, A, G', C')
    pts = grid.points
    for g, c, a in itertools.product(range(grid.num_points), range(C), range(A)):
        b = pts[g]
        expect_mean = torch.zeros(C, W, dtype=torch.float64)
        expect_cell = torch.zeros(C, dtype=torch.float64)
        for c2 in range(C):
            for o in range(O):
                joint = torch.tensor([b[w] * (nxt[0, w, c, a] == c2) * percepts[0, c2, w, o]
                                      for w in range(W)])
                z = joint.sum()
                if z > 0:
                    expect_mean[c2] += joint          # = z * posterior
                    expect_cell[c2] += z
        row = dense[g, c, a]                           # (G', C')
        torch.testing.assert_close(row.sum(0), expect_cell, atol=1e-12, rtol=0)
        torch.testing.assert_close(row.T @ pts, expect_mean, atol=1e-12, rtol=0)


def _agent(percepts, W=3, resolution=4, initial=None, beta=1.0, q=None, next_cell=None):
    grid = BeliefGrid(W, resolution)
    C, A = percepts.shape[0], 2
    q = torch.zeros(1, 1, grid.num_points, C, A) if q is None else q
    next_cell = torch.zeros(1, W, C, A, dtype=torch.long) + torch.arange(C)[None, None, :, None] \
        if next_cell is None else next_cell
    plan = BeliefPlan(q=q, grid=grid, next_cell=next_cell, percepts=percepts[None])
    initial = grid.points[:3] * 0.9 + 0.1 / W if initial is None else initial
    support = BeliefSupport(grid, initial)
    return GridBeliefAgent(plan, 0, torch.tensor(0), support, beta), support


def test_agent_belief_update_against_brute_force_bayes():
    torch.manual_seed(1)
    W, C, O = 3, 2, 3
    percepts = torch.distributions.Dirichlet(torch.ones(O, dtype=torch.float64)).sample((C, W))
    agent, support = _agent(percepts)
    for b, c, world in itertools.product(range(len(support)), range(C), range(W)):
        nxt = agent.belief_transition(torch.tensor(b), c, world).probs
        prior = support.points[b]
        expected = torch.zeros(W, dtype=torch.float64)
        for o in range(O):
            post = prior * percepts[c, :, o]
            if post.sum() > 0:
                expected += percepts[c, world, o] * post / post.sum()
            else:
                expected += percepts[c, world, o] * prior
        torch.testing.assert_close(nxt @ support.points, expected, atol=1e-12, rtol=0)
        torch.testing.assert_close(nxt.sum(), torch.tensor(1.0, dtype=torch.float64))
    torch.testing.assert_close(agent.percept_distribution(1, 2).probs, percepts[1, 2])


def test_agent_keeps_exact_beliefs_when_they_are_support_points():
    """Food-truck percepts: "not seen" keeps the belief index, "seen" goes to the certain corner."""
    W, C = 3, 2
    percepts = torch.zeros(C, W, 4, dtype=torch.float64)
    percepts[0, :, 3] = 1.0                                  # cell 0 sees nothing
    for w, symbol in enumerate((1, 2, 0)):                   # cell 1 sees the spot 40% of the time
        percepts[1, w, symbol] = 0.4
        percepts[1, w, 3] = 0.6
    agent, support = _agent(percepts)
    p = agent.belief_transition(torch.tensor(0), 0, 1).probs
    assert p[0] == 1.0
    p = agent.belief_transition(torch.tensor(1), 1, 1).probs
    corner = support.index_of_world(1)
    assert p[1] == pytest.approx(0.6) and p[corner] == pytest.approx(0.4) and p.sum() == pytest.approx(1.0)


def test_policy_is_the_interpolated_softmax_folded_into_observed_moves():
    W, C, A = 3, 2, 2
    grid = BeliefGrid(W, 4)
    q = torch.randn(1, 1, grid.num_points, C, A)
    percepts = torch.zeros(C, W, 1, dtype=torch.float64) + 1.0
    nxt = torch.zeros(1, W, C, A, dtype=torch.long)
    nxt[0, :, 0, 1] = 1                                      # action 1 moves 0 -> 1
    nxt[0, :, 1, 1] = 1                                      # ... and is blocked in cell 1
    nxt[0, :, 1, 0] = 1
    agent, support = _agent(percepts, q=q, next_cell=nxt, beta=2.0)
    b = 1
    lam = support.interpolation[b]
    for cell in range(C):
        qb = (lam[:, None] * q[0, 0, :, cell].double()).sum(0)
        pi = torch.softmax(2.0 * qb, -1)
        got = agent.policy(torch.tensor(b), cell, 0).probs.double()
        want = pi if cell == 0 else torch.tensor([1.0, 0.0], dtype=torch.float64)
        torch.testing.assert_close(got, want, atol=1e-6, rtol=0)
    with pytest.raises(ValueError):
        GridBeliefAgent(agent.plan, 0, torch.tensor(0), support, beta=0.0)
