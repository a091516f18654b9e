"""The mid-path offset and bend (how a person's paths curve) against a closed form: paths built
with a known offset across each line (or a known bend in each reach's frame) give it back
exactly, and the offset's bootstrap interval covers the true offset at about its level when the
paths are noisy."""

from __future__ import annotations

import numpy as np
import pytest

from ppl_ige.models.reaching.person_data import Demonstration
from ppl_ige.models.reaching.person_path import mid_path_bend, mid_path_offset
from ppl_ige.models.reaching.person_scene import PersonScene

ITEMS = np.array([[0.3, 0.0, 0.1], [0.1, 0.0, -0.25], [-0.2, 0.02, 0.05], [-0.1, -0.03, -0.2]])
START = np.array([0.0, 0.0, 0.0])
OFFSET = np.array([-0.015, 0.03, -0.02])


UP = np.array([0.0, 1.0, 0.0])
BEND = np.array([0.12, -0.09])


def _bent(g):
    """The bend's offset for a reach to ``g``, written out in the reach's frame."""
    d = np.linalg.norm(g - START)
    line = (g - START) / d
    u = UP - (UP @ line) * line
    u /= np.linalg.norm(u)
    return d * (BEND[0] * u + BEND[1] * np.cross(line, u))


def _path(item, frames=40, noise=0.0, rng=None, bend=False):
    """``s + λ (g - s) + 4 λ (1 - λ) P_g L``: progress λ along the line, the bump across it
    (``L`` the world offset, or with ``bend`` each reach's own)."""
    g = ITEMS[item]
    line = (g - START) / np.linalg.norm(g - START)
    across = (np.eye(3) - np.outer(line, line)) @ (_bent(g) if bend else OFFSET)
    lam = np.linspace(0, 1, frames) ** 1.3  # uneven progress: the half-way point falls between frames
    y = START + lam[:, None] * (g - START) + (4 * lam * (1 - lam))[:, None] * across
    y[:3] = START  # at rest first: the scene's start is the mean of these frames
    if noise:
        y[3:] += noise * rng.standard_normal(y[3:].shape)
    return y


def _demos(n, noise=0.0, seed=0, bend=False):
    rng = np.random.default_rng(seed)
    return [Demonstration(f"r{i}.csv", i + 2, i % len(ITEMS),
                          _path(i % len(ITEMS), noise=noise, rng=rng, bend=bend)) for i in range(n)]


def _scene():
    return PersonScene(ITEMS, 20.0)


def test_paths_with_a_known_offset_give_it_back():
    est = mid_path_offset(_demos(8), ITEMS, _scene(), bootstrap=50)
    np.testing.assert_allclose(est.value, OFFSET, atol=3e-5)  # interpolation between frames: measured 1e-5
    assert est.used == 8 and est.left_out == 0


def test_the_bootstrap_interval_covers_the_true_offset_near_its_level():
    covered = []
    for seed in range(60):
        est = mid_path_offset(_demos(24, noise=0.004, seed=seed), ITEMS, _scene(), bootstrap=200, seed=seed)
        covered.append((est.interval[0] <= OFFSET) & (OFFSET <= est.interval[1]))
    coverage = np.mean(covered, axis=0)  # per coordinate; 90 % nominal
    assert np.all((coverage >= 0.75) & (coverage <= 0.99)), coverage  # measured 0.87-0.88 over 200 runs


def test_reaches_in_one_direction_only_cannot_say_where_the_paths_bend():
    demos = [d for d in _demos(8) if d.item == 0]
    with pytest.raises(ValueError, match="two directions"):
        mid_path_offset(demos, ITEMS, _scene(), bootstrap=10)


def test_a_reach_that_never_gets_half_way_is_left_out():
    demos = _demos(8)
    demos[0] = Demonstration("short.csv", 2, 0, np.repeat(START[None], 20, axis=0))
    est = mid_path_offset(demos, ITEMS, _scene(), bootstrap=10)
    assert est.left_out == 1 and est.used == 7


def test_paths_with_a_known_bend_give_it_back():
    scene = PersonScene(ITEMS, 20.0, up=tuple(UP))
    est = mid_path_bend(_demos(8, bend=True), ITEMS, scene, bootstrap=50)
    np.testing.assert_allclose(est.value, BEND, atol=2e-4)
    assert est.used == 8 and est.left_out == 0
    assert np.all((est.interval[0] <= BEND + 2e-4) & (BEND - 2e-4 <= est.interval[1]))
    # the world-frame offset cannot say it: each item's paths bend their own way
    world = mid_path_offset(_demos(8, bend=True), ITEMS, scene, bootstrap=0)
    assert not np.allclose([_bent(g) for g in ITEMS], world.value, atol=5e-3)


def test_a_bend_needs_two_reaches_that_get_half_way():
    demos = [Demonstration("short.csv", 2, 0, np.repeat(START[None], 20, axis=0))] + _demos(1, bend=True)
    with pytest.raises(ValueError, match="at least two"):
        mid_path_bend(demos, ITEMS, PersonScene(ITEMS, 20.0, up=tuple(UP)), bootstrap=10)
