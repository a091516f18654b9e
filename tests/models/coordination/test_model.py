"""Coordinated reaching: two arms infer each other's object and replan until they take different ones."""

import numpy as np
import pytest

from ppl_ige.models import coordination as cr
from ppl_ige.models.cli import main as cli_main


@pytest.fixture(scope="module")
def scene():
    return cr.CoordinationScene()


@pytest.fixture(scope="module")
def conflict_run(scene):
    return cr.coordinate(scene, seed=0)


def test_frames_are_a_half_turn_about_the_table(scene):
    p = np.array([[0.1, 0.2, 0.8], [0.5, -0.1, 0.7]])
    np.testing.assert_allclose(scene.to_world(1, scene.to_arm(1, p)), p)
    np.testing.assert_allclose(scene.to_arm(0, p), p)
    c = np.r_[scene.table_centre, 0.0]
    np.testing.assert_allclose(scene.to_arm(1, p), c + (p - c) * [-1, -1, 1])


def test_the_default_scene_is_a_conflict(conflict_run):
    c = conflict_run.initial_costs                 # (arm, object) iLQG costs from the start
    assert (c[:, 0] < c[:, 1]).all()               # both arms are nearer (cheaper at) object 0
    assert conflict_run.targets[0].tolist() == [0, 0]


def test_arms_end_on_different_objects_after_a_replan(scene, conflict_run):
    run = conflict_run
    assert run.final_targets[0] != run.final_targets[1]
    assert run.replans                              # not empty in the conflict scene
    assert all(f % scene.replan_every == 0 for f in run.replans)
    # the arm with the smaller cost advantage at the start is the one that yields
    adv = run.initial_costs[:, 1] - run.initial_costs[:, 0]
    yielder = int(np.argmin(adv))
    assert [e["arm"] for e in run.events] == [yielder]
    assert run.final_targets[yielder] == 1
    hands = run.hands[:, -1]
    for i in range(2):                              # each hand ends on its object
        assert np.linalg.norm(hands[i] - scene.objects[run.final_targets[i]]) < 0.02


def test_inferred_intention_converges_to_the_others_final_target(conflict_run):
    run = conflict_run
    other_final = [run.final_targets[1], run.final_targets[0]]
    assert (run.intentions[-15:] == other_final).all()
    for i in range(2):
        assert run.beliefs[-1, i, other_final[i]] > 0.95
    assert np.allclose(run.beliefs.sum(-1), 1.0)
    assert np.allclose(run.beliefs[0], 0.5)         # frame 0: nothing seen yet


def test_no_conflict_no_replan():
    """Objects each nearer a different arm: both keep their first choice."""
    near0, near1 = [0.26, 0.30, 0.78], [0.46, 0.06, 0.78]   # near1 is near0 turned about the table's centre
    scene = cr.CoordinationScene(objects=[near0, near1])
    run = cr.coordinate(scene, seed=1)
    assert run.targets[0].tolist() == [0, 1]
    assert run.replans == []
    assert run.final_targets == [0, 1]
    assert (run.intentions[-10:] == [1, 0]).all()


def test_json_and_bad_input(conflict_run, capsys):
    j = conflict_run.to_json()
    assert set(j) >= {"final_targets", "intentions", "replans"}
    assert len(j["intentions"]) == len(conflict_run.beliefs) and all(len(r) == 2 for r in j["intentions"])
    with pytest.raises(ValueError, match="replan_every"):
        cr.CoordinationScene(replan_every=0)
    with pytest.raises(ValueError, match="objects"):
        cr.CoordinationScene(objects=[[0, 0, 0]])
    assert cli_main(["coordinate-reach", "--replan-every", "0"]) == 2
    assert "replan-every" in capsys.readouterr().err
