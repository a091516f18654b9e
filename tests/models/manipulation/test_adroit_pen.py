"""Learned local models and goal reading on the ADROIT pen (issue 17), on CI's small settings.

References: the initial controller's own cost and the pen's start orientation (the learner must
lower the cost and bring the pen closer to its target than where it started); iLQG on the true
model, a controller the observer never has, as the demonstrator whose goal is read; the chance
rate of the goal reading. The full runs (20 iterations, three seeds) are benchmarks/bench_adroit.py.
"""

import json

import numpy as np
import pytest

import ppl_ige as ige
from ppl_ige.models.manipulation.adroit_pen import (
    LEARNER_OPTIONS,
    PEN_TURNS,
    PEN_TWIRLS,
    _joint_indices,
    adroit_goal_tasks,
    pen_candidates,
    pen_task,
    pen_twirl_task,
)
from ppl_ige.models.manipulation.goal_reading import goal_reading, ilqg_demonstrations
from ppl_ige.physics.adroit import build_adroit
from ppl_ige.planning.local_models import LearnedLocalModels
from tests.models.manipulation.test_model import run_cli


@pytest.fixture(scope="module")
def pen():
    return build_adroit("pen", horizon=30)


def test_the_learner_turns_the_pen(pen):
    task = pen_task(pen, "yaw+", horizon=30)
    plan = LearnedLocalModels(iterations=4, samples=5, seed=0, **LEARNER_OPTIONS)(pen, task)
    assert plan.costs[-1] < 0.4 * plan.costs[0]  # measured 0.35 (19.1 -> 6.7)
    rot = _joint_indices(pen, ("OBJRx", "OBJRy"))
    target = pen.start[rot] + np.asarray(PEN_TURNS["yaw+"])
    start_error = np.linalg.norm(pen.start[rot] - target)
    final_error = np.linalg.norm(plan.sample_states[:, -1][:, rot] - target, axis=-1)
    assert np.median(final_error) < 0.55 * start_error  # measured 0.45 (0.30 -> 0.135 rad)
    # every iteration's controller is kept, and the first is the initial one
    assert len(plan.history) == 5 and np.allclose(plan.history[0].controller.k, pen.u_rest)


def test_the_learner_twirls_the_pen_about_its_own_axis(pen):
    """The twirl's spin (OBJRz) must move towards +0.5 rad while the pen's axis stays put."""
    task = pen_twirl_task(pen, "twirl-", horizon=30)
    plan = LearnedLocalModels(iterations=4, samples=5, seed=0, **LEARNER_OPTIONS)(pen, task)
    assert plan.costs[-1] < 0.55 * plan.costs[0]  # measured 0.45 (49.3 -> 22.4)
    spin = _joint_indices(pen, ("OBJRz",))[0]
    turned = np.median(plan.sample_states[:, -1, spin] - pen.start[spin])
    assert turned < 0.5 * PEN_TWIRLS["twirl-"]  # measured -0.40 of -0.5 rad


def test_goal_reading_of_ilqg_demonstrations_on_the_pen(pen):
    """Reading which way iLQG spun the pen, through the fingertips and the pen's ends only.

    The observer's two twirl skills: 6 iterations x 5 rollouts each; its filter assumes the motion
    noise its own local models measured (``motion_noise="learned"``). Demonstrations: 6 per goal by
    iLQG on the true model (every step's derivatives), closed loop with its gains and servo noise.
    Measured over four draws of the sensor noise: 11/12 right and a mean posterior of 0.92 on the
    true goal at 2 mm; 0.51-0.56 at 30 cm (chance 0.5). The four reorientations' iLQG plans take
    90 s here, so they are read in benchmarks/bench_adroit.py."""
    names, tasks = adroit_goal_tasks(pen, "twirl", horizon=30)
    planner = LearnedLocalModels(iterations=6, samples=5, seed=0, **LEARNER_OPTIONS)
    with ige.handlers.cache():
        demos = ilqg_demonstrations(pen, tasks, per_goal=6, seed=1000)
        near, far = goal_reading(pen, tasks, planner, demos, [0.002, 0.3], motion_noise="learned")
    assert len(demos) == 12
    spin = _joint_indices(pen, ("OBJRz",))[0]
    for d in demos:  # each demonstration spins the pen its goal's way, at least the goal's angle
        assert (d.states[-1, spin] - pen.start[spin]) / PEN_TWIRLS[names[d.goal]] > 1.0
    truth = [d.goal for d in demos]
    assert near.rate >= 10 / 12 and np.mean(near.posterior[np.arange(12), truth]) >= 0.85
    assert np.mean(far.posterior[np.arange(12), truth]) <= 0.7
    assert near.posterior.shape == (12, 2) and np.allclose(near.posterior.sum(1), 1.0)


def test_manipulate_adroit_json_contract():
    status, out, err = run_cli(
        "manipulate", "--hand", "adroit", "--task", "twirl", "--direction", "cw",
        "--iterations", "1", "--samples", "3", "--horizon", "10", "--json",
    )  # fmt: skip
    assert status == 0, err
    res = json.loads(out)
    assert res["hand"] == "adroit" and res["task"] == "twirl" and res["horizon"] == 10
    assert len(res["costs"]) == 2 and res["trials"] == [3, 6]
    assert res["ilqg_cost"] > 0 and res["ilqg_cost"] < res["costs"][0]
    gi = res["goal_inference"]
    assert gi["candidates"][gi["true"]] == {"direction": "cw", "angle": 0.5}
    assert len(gi["posterior"]) == 2 and abs(sum(gi["posterior"]) - 1) < 1e-9
    per_frame = np.asarray(gi["posterior_per_frame"])
    assert per_frame.shape == (11, 2) and np.allclose(per_frame[-1], gi["posterior"])
    assert "S_thtip" in gi["observed_sites"] and gi["demonstrator"]["planner"].startswith("iLQG")
    for argv in (
        ["--hand", "adroit", "--task", "hold"],
        ["--hand", "adroit", "--turn", "roll+"],
        ["--hand", "adroit", "--angle", "0.4"],
        ["--hand", "adroit", "--task", "twirl", "--turn", "yaw+"],
        ["--hand", "adroit", "--horizon", "500"],
    ):
        status, out, err = run_cli("manipulate", *argv)
        assert status == 2 and out == "" and len(err.strip().splitlines()) == 1, (argv, err)


def test_bad_pen_tasks(pen):
    assert pen_candidates() == list(PEN_TURNS) and pen_candidates("twirl") == list(PEN_TWIRLS)
    with pytest.raises(ValueError, match="unknown turn 'spin'"):
        pen_task(pen, "spin")
    with pytest.raises(ValueError, match="finite angles"):
        pen_task(pen, (np.nan, 0.0))
    with pytest.raises(ValueError, match="horizon must be an integer >= 1"):
        pen_task(pen, "yaw+", horizon=0)
    with pytest.raises(ValueError, match="unknown twirl"):
        pen_twirl_task(pen, "twirl")
    with pytest.raises(ValueError, match="nonzero and at most pi"):
        pen_twirl_task(pen, 0.0)
    with pytest.raises(ValueError, match="nonzero and at most pi"):
        pen_twirl_task(pen, 4.0)
    with pytest.raises(ValueError, match="spin_weight"):
        pen_twirl_task(pen, "twirl+", spin_weight=-1.0)
    with pytest.raises(ValueError, match="unknown ADROIT skill"):
        adroit_goal_tasks(pen, "juggle")
