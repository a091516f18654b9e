"""Line of sight on the grid: against closed forms, Monte Carlo, and the authors' percept file."""

import numpy as np
import pytest
import torch

from ppl_ige.models.btom.data import load_exp1
from ppl_ige.models.btom.trucks.world import TruckWorlds
from ppl_ige.perception import percepts_of_hidden_spot, visibility_map, visible_fraction


def _monte_carlo(viewer, target, walls, n=100000, seed=0):
    """Fraction of uniformly random points of the target whose segment to the viewer misses every
    wall (segment-box test by the slab method, independent of the polar integration)."""
    rng = np.random.default_rng(seed)
    p = np.asarray(viewer, float)
    q = np.asarray(target, float) + rng.uniform(-0.5, 0.5, size=(n, 2))
    d = q - p
    d = np.where(np.abs(d) < 1e-12, 1e-12, d)
    blocked = np.zeros(n, bool)
    for w in np.asarray(walls, float):
        t1, t2 = (w - 0.5 - p) / d, (w + 0.5 - p) / d
        t_in, t_out = np.minimum(t1, t2).max(-1), np.maximum(t1, t2).min(-1)
        blocked |= (t_in < t_out) & (t_out > 0) & (t_in < 1)
    return 1.0 - blocked.mean()


def test_closed_forms():
    assert visible_fraction((1, 1), (5, 3), []) == 1.0
    assert visible_fraction((1, 1), (1, 1), [(1, 2)]) == 1.0                 # standing on it
    assert visible_fraction((1, 1), (1, 3), [(1, 2)]) == 0.0                 # right behind a wall
    # from (14,1) past the wall's corner (14.5, 2.5) the visible part of the cell [14.5,15.5]x[4.5,5.5]
    # is x > 14 + (y - 1) / 3: area = ∫ (1.5 - (y - 1) / 3) dy over [4.5, 5.5] = 1/6
    wall = [(x, 3) for x in range(2, 15)]
    assert visible_fraction((14, 1), (15, 5), wall) == pytest.approx(1 / 6, abs=1e-10)


@pytest.mark.parametrize("viewer,target,walls", [
    ((1, 1), (5, 2), [(3, 2)]),
    ((2, 1), (6, 4), [(4, 3)]),
    ((1, 1), (6, 4), [(3, 3), (5, 4)]),
])
def test_against_monte_carlo(viewer, target, walls):
    exact = visible_fraction(viewer, target, walls)
    assert 0.0 < exact < 1.0
    assert exact == pytest.approx(_monte_carlo(viewer, target, walls), abs=0.01)


def test_percepts_match_the_authors_file():
    data = load_exp1()
    body = TruckWorlds.from_stimuli(data.stimuli)
    ours = body.percepts()                                        # (L, C, W, O)
    theirs = torch.tensor(data.percepts["world_sets"]).permute(0, 2, 3, 1)   # (L, C, W, O)
    assert ours.shape == theirs.shape == (3, 76, 3, 4)
    torch.testing.assert_close(ours, theirs.to(ours.dtype), atol=1e-5, rtol=0)


def test_percept_model_shape_and_normalisation():
    v = visibility_map((4, 3), [(2, 2)], (4, 3))
    assert v.shape == (12,) and v[(2 - 1) + 4 * (2 - 1)] == 0.0
    p = percepts_of_hidden_spot(v, [1, 2, 0], 3)
    assert p.shape == (12, 3, 4)
    np.testing.assert_allclose(p.sum(-1), 1.0)
    np.testing.assert_allclose(p[:, 0, 1], v)                     # world 0 shows symbol 1 when seen
