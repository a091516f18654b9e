"""Learned local models on the ADROIT pen (issue 17, first step): the same learner as the toy hand,
unchanged, turns the pen towards its target from a few tens of trials.

References: the initial controller's own cost and the pen's start orientation; the learner must
lower the cost and bring the pen's (OBJRx, OBJRy) closer to the target than where it started.
The yaw turns learn fast (yaw- to 0.04 rad of its target in 10 iterations, 55 trials); the pitch
turns do not yet (cost ratios 0.84 and 0.62 after 10 iterations), which is issue 17's open work,
so this test holds the yaw turn to what was measured.
"""

import numpy as np
import pytest

from ppl_ige.models.manipulation.adroit_pen import PEN_TURNS, pen_candidates, pen_task
from ppl_ige.physics.adroit import AdroitBody
from ppl_ige.planning.local_models import LearnedLocalModels


@pytest.fixture(scope="module")
def pen():
    return AdroitBody("pen", horizon=30)


def test_the_learner_turns_the_pen(pen):
    task = pen_task(pen, "yaw+", horizon=30)
    plan = LearnedLocalModels(iterations=4, samples=5, seed=0, init_std=0.1)(pen, task)
    assert plan.costs[-1] < 0.4 * plan.costs[0]                    # measured 0.33 (19.1 -> 6.2)
    rot = [pen.model.jnt_qposadr[pen.model.joint(n).id] for n in ("OBJRx", "OBJRy")]
    target = pen.start[rot] + np.asarray(PEN_TURNS["yaw+"])
    start_error = np.linalg.norm(pen.start[rot] - target)
    final_error = np.linalg.norm(plan.sample_states[:, -1][:, rot] - target, axis=-1)
    assert np.median(final_error) < 0.55 * start_error             # measured 0.45 (0.30 -> 0.135 rad)


def test_bad_pen_tasks(pen):
    assert pen_candidates() == list(PEN_TURNS)
    with pytest.raises(ValueError, match="unknown turn 'spin'"):
        pen_task(pen, "spin")
    with pytest.raises(ValueError, match="finite angles"):
        pen_task(pen, (np.nan, 0.0))
    with pytest.raises(ValueError, match="horizon must be an integer >= 1"):
        pen_task(pen, "yaw+", horizon=0)
