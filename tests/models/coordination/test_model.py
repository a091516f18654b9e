"""Coordinated reaching: two arms infer each other's object and replan until they take different ones."""

import numpy as np
import pytest

from ppl_ige.models import coordination as cr
from ppl_ige.models.cli import main as cli_main
from ppl_ige.models.coordination import model as cm
from ppl_ige.models.coordination import observer as co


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
    assert set(j) >= {"final_targets", "intentions", "replans", "final_hand_error_m", "estimate_hand_error_m"}
    assert set(j["estimate_hand_error_m"]) == {"mean", "max", "final"}
    assert len(j["intentions"]) == len(conflict_run.beliefs) and all(len(r) == 2 for r in j["intentions"])
    with pytest.raises(ValueError, match="replan_every"):
        cr.CoordinationScene(replan_every=0)
    with pytest.raises(ValueError, match="objects"):
        cr.CoordinationScene(objects=[[0, 0, 0]])
    assert cli_main(["coordinate-reach", "--replan-every", "0"]) == 2
    assert "replan-every" in capsys.readouterr().err


def test_the_decision_loop_sees_only_estimates_of_the_other(monkeypatch, scene):
    """The other's plans (for inference, for its costs in a conflict, for the filter) start at
    the observer's estimate, never the other's true state; the hand frames are the observed ones."""
    calls = {"infer": [], "plan": [], "estimate": []}

    def spy(name, fn):
        def wrapped(scene, arm, start, horizon, *rest, **kw):
            rest_copy = [np.array(r, copy=True) for r in rest]
            calls[name].append((arm, np.array(start, copy=True), horizon, rest_copy))
            return fn(scene, arm, start, horizon, *rest, **kw)
        return wrapped

    monkeypatch.setattr(co, "infer_other", spy("infer", co.infer_other))
    plan_spy = spy("plan", co.plan_other)
    monkeypatch.setattr(co, "plan_other", plan_spy)       # the filter's plans (estimate_other)
    monkeypatch.setattr(cm, "plan_other", plan_spy)       # the decision loop's
    monkeypatch.setattr(co, "estimate_other", spy("estimate", co.estimate_other))
    run = cm.coordinate(scene, seed=5)
    k, T = scene.replan_every, scene.frames - 1
    points = list(range(0, T, k))
    for name in ("infer", "estimate"):            # per replanning point: observer 0 (sees arm 1), then 1
        assert [(c[0], c[2]) for c in calls[name]] == [(1 - i, T - t0) for t0 in points for i in range(2)]
    assert len(calls["plan"]) == 2 * len(calls["estimate"])   # once in the decision loop, once in the filter
    for c, (t0, i) in zip(calls["infer"], [(t0, i) for t0 in points for i in range(2)]):
        arm, start, _, (prior, y, *_) = c
        np.testing.assert_array_equal(start, run.estimates[t0, i])
        n = min(k, T - t0)
        assert np.isnan(y[0]).all()                          # the replanning point's frame: already used
        np.testing.assert_array_equal(y[1:], run.observed[arm, t0 + 1:t0 + n + 1])
        if t0 == 0:
            np.testing.assert_array_equal(start, scene.start)   # the start pose is common knowledge
        else:
            assert np.abs(start - run.states[arm, t0]).max() > 1e-4   # an estimate, not the truth
    for arm, start, horizon, _ in calls["plan"]:
        t0 = T - horizon
        np.testing.assert_array_equal(start, run.estimates[t0, 1 - arm])


def test_the_estimate_tracks_the_other_hand(conflict_run, scene):
    run = conflict_run
    np.testing.assert_array_equal(run.estimates[0], [scene.start, scene.start])
    err = run.estimate_errors                                # (observer, frames), metres
    # measured on seed 0: mean 7.3 mm and 3.9 mm (5.6 mm over both), max 14.8 mm; the bounds are < 2x
    assert err.mean() < 0.011 and err.max() < 0.025
    raw = np.stack([np.linalg.norm(scene.to_world(j, run.observed[j]) - run.hands[j], axis=-1)
                    for j in (1, 0)])
    assert err.mean() < 0.5 * raw.mean()                     # better than the raw hand (about 24 mm off)
    assert (run.estimate_stds[1:] > 0).any() and np.isfinite(run.estimate_stds).all()


# seeds 0..11 and a few large ones, none tuned on (the model has no parameter fitted to seeds)
SEEDS = list(range(12)) + [4242, 90001]


def test_over_seeds_the_arms_end_on_different_objects(scene):
    """Measured: 35 of 35 seeds (0..29, 1000, 12345, 31337, 99991, 777777) end on different
    objects with the observer that sees only the hand, as with the old one that saw the joint
    state (/work/notes/coord_results.md); 35/35 puts the rate's 95% lower bound at about 0.92
    (rule of three), i.e. 13 of these 14 seeds, the bound asserted."""
    different, errors = 0, []
    for seed in SEEDS:
        run = cr.coordinate(scene, seed=seed)
        different += run.final_targets[0] != run.final_targets[1]
        errors += [np.linalg.norm(run.hands[i, -1] - scene.objects[g])
                   for i, g in enumerate(run.final_targets)]
    assert different >= 13, f"{different} of {len(SEEDS)} seeds end on different objects"
    assert max(errors) < 0.02                                # every hand ends on its object (measured < 1 mm)
