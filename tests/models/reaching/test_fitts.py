"""Reach durations that grow with distance: ReachTask's arrival frames and the scene's Fitts' law option."""

import dataclasses
import json

import numpy as np
import pytest
import torch

import ppl_ige as ige
from ppl_ige import goals as G
from ppl_ige.models import reaching as R
from ppl_ige.planning import ILQG, ReachTask

FITTS = {"a": 0.1, "b": 0.15, "width": 0.02}  # arrivals between 0.69 s and 0.94 s on the built-in scene


@pytest.fixture(scope="module")
def scene():
    return dataclasses.replace(R.ReachingScene.default(), movement_time=dict(FITTS))


def test_arrival_frames_follow_fitts_law_and_grow_with_distance(scene):
    body = scene.body
    hand0 = body.site_positions(scene.start, "hand")[0]  # mj_kinematics at the start pose
    D = np.linalg.norm(scene.targets - hand0, axis=1)
    mt = FITTS["a"] + FITTS["b"] * np.log2(2 * D / FITTS["width"])
    frames = scene.arrival_frames()
    np.testing.assert_array_equal(frames, np.rint(mt / body.dt).astype(int))
    order = np.argsort(D)
    assert np.all(np.diff(frames[order]) >= 0) and frames[order[-1]] - frames[order[0]] >= 20
    assert 1 <= frames.min() and frames.max() <= scene.horizon
    # the task for any batch of goals carries their frames
    task = scene.task(torch.tensor([[3, 0], [15, 12]]))
    np.testing.assert_array_equal(task.arrival_frames, frames[[[3, 0], [15, 12]]])
    assert R.ReachingScene.default().arrival_frames() is None
    assert R.ReachingScene.default().task(torch.tensor(3)).arrival_frames is None


def test_plans_arrive_by_their_frame_and_hold_for_all_16_targets(scene, plans):
    assert plans.converged.all()
    hand = scene.body.site_positions(plans.states, "hand")[..., 0, :]  # (16, T+1, 3)
    err = np.linalg.norm(hand - scene.targets[:, None], axis=-1)
    frames = scene.arrival_frames()
    for g in range(16):
        assert err[g, frames[g]:].max() <= 0.01, f"target {g}"
        assert err[g, frames[g] - 20] > 0.02, f"target {g} should still be on its way 0.2 s before arrival"
    # nearer targets are reached sooner: the frame from which the hand stays within 1 cm grows with it
    within = np.array([np.nonzero(err[g] > 0.01)[0][-1] + 1 for g in range(16)])
    assert np.corrcoef(within, frames)[0, 1] > 0.95


def test_enumeration_sums_to_one_and_equals_the_fast_path(scene, store, plans):
    y = G.synthetic_observations(scene, 6, seed=3, plans=plans)
    with ige.handlers.cache(store=store):
        probs = G.enumerated_posterior(scene, y)
    assert probs.shape == (scene.frames, 16)
    torch.testing.assert_close(probs.sum(-1), torch.ones(scene.frames, dtype=probs.dtype), atol=1e-9, rtol=0)
    torch.testing.assert_close(probs, G.online_posterior(scene, y, plans), atol=1e-8, rtol=1e-6)
    assert int(probs[-1].argmax()) == 6


def test_scene_json_round_trip(tmp_path, scene):
    path = tmp_path / "fitts.json"
    scene.save(path)
    assert json.loads(path.read_text())["movement_time"] == FITTS
    back = R.ReachingScene.load(path)
    assert back.movement_time == FITTS and back.to_dict() == scene.to_dict()
    np.testing.assert_array_equal(back.arrival_frames(), scene.arrival_frames())
    plain = R.ReachingScene.default()
    assert "movement_time" not in plain.to_dict(), "a scene without the option writes the JSON it always did"
    d = plain.to_dict()
    d["movement_time"] = None
    assert R.ReachingScene.from_dict(d).movement_time is None
    assert plain.cache_key() != scene.cache_key()


@pytest.mark.parametrize(
    "value, message",
    [
        (0.5, r"movement_time: expected null or \{\"a\""),
        ({"a": 0.1, "b": 0.15}, "missing key 'width' in movement_time"),
        ({"a": 0.1, "b": 0.15, "width": 0.02, "c": 1}, "unknown key 'c' in movement_time"),
        ({"a": "0.1", "b": 0.15, "width": 0.02}, r"movement_time.a: expected Fitts' a .*, got '0.1'"),
        ({"a": 0.1, "b": float("nan"), "width": 0.02}, "movement_time.b: expected a finite number, got nan"),
        ({"a": 0.1, "b": True, "width": 0.02}, "movement_time.b: expected Fitts' b .*, got True"),
        ({"a": 0.1, "b": -0.1, "width": 0.02},
         "movement_time.b: expected Fitts' b >= 0 and <= 10 s/bit, got -0.1"),
        ({"a": 0.1, "b": 0.15, "width": 0.0},
         "movement_time.width: expected a target width > 0 and <= 1 m, got 0.0"),
        ({"a": 2.0, "b": 0.15, "width": 0.02}, r"arrival times .* each must lie in 0.01 .. 1.19 s"),
        ({"a": -1.0, "b": 0.15, "width": 0.02}, r"movement_time gives targets \[0, 1, "),
    ],
)
def test_bad_movement_times_are_rejected(value, message):
    d = R.ReachingScene.default().to_dict()
    d["movement_time"] = value
    with pytest.raises(ValueError, match=message):
        R.ReachingScene.from_dict(d)


def test_reach_task_arrival_frames_cost_indexing_and_errors():
    body = R.ReachingScene.default().body
    targets = R.ReachingScene.default().targets[:4].reshape(2, 2, 3)
    task = ReachTask("hand", targets, arrival_frames=[[5, 8], [10, 10]], hold_weight=50.0)
    sub = task[1]
    np.testing.assert_array_equal(sub.arrival_frames, [10, 10])
    assert task[0, 1].arrival_frames.shape == () and int(task[0, 1].arrival_frames) == 8
    # a scalar broadcasts over the batch; the plain task's key is unchanged by the option's existence
    seven = ReachTask("hand", targets, arrival_frames=7)
    np.testing.assert_array_equal(seven.arrival_frames, np.full((2, 2), 7))
    plain = ReachTask("hand", targets)
    from ppl_ige.handlers.fingerprint import fingerprint

    assert fingerprint(plain) == fingerprint(ReachTask("hand", targets.copy()))
    assert len({fingerprint(plain), fingerprint(seven), fingerprint(task)}) == 3
    # the cost against a plain loop over frames; arrival at the final frame T adds nothing
    T, rng = 12, np.random.default_rng(0)
    X = np.concatenate([body.start[:6] + 0.3 * rng.standard_normal((4, T + 1, 6)),
                        rng.standard_normal((4, T + 1, 6))], -1)
    U = 0.1 * rng.standard_normal((4, T, 6))
    idx = np.arange(4)
    P = body.site_positions(X, "hand")[..., 0, :]
    g = targets.reshape(4, 3)
    a = np.array([5, 8, 10, 10])
    want = plain.cost(body, X, U, idx)
    for n in range(4):  # the hold's weight is scaled by 1/d^2, d the distance from the start (ReachTask)
        d = max(np.linalg.norm(P[n, 0] - g[n]), 0.01)
        want[n] += sum(50.0 / d**2 * np.sum((P[n, t] - g[n]) ** 2) for t in range(a[n], T))
    np.testing.assert_allclose(task.cost(body, X, U, idx), want, rtol=1e-12)
    at_end = ReachTask("hand", targets, arrival_frames=T)
    np.testing.assert_allclose(at_end.cost(body, X, U, idx), plain.cost(body, X, U, idx), rtol=1e-12)
    for d1, d2 in zip(at_end.derivatives(body, X, U, idx), plain.derivatives(body, X, U, idx)):
        np.testing.assert_allclose(d1, d2, rtol=1e-12, atol=1e-12)
    # bad input
    with pytest.raises(ValueError, match="whole frame numbers"):
        ReachTask("hand", targets, arrival_frames=4.5)
    with pytest.raises(ValueError, match="must be >= 0"):
        ReachTask("hand", targets, arrival_frames=-1)
    with pytest.raises(ValueError, match="integers"):
        ReachTask("hand", targets, arrival_frames=True)
    with pytest.raises(ValueError, match="does not broadcast to the targets' batch shape"):
        ReachTask("hand", targets, arrival_frames=[1, 2, 3])
    with pytest.raises(ValueError, match="hold_weight"):
        ReachTask("hand", targets, arrival_frames=3, hold_weight=-1.0)
    with pytest.raises(ValueError, match="<= the body's horizon of 119 steps"):
        ILQG()(body, ReachTask("hand", targets, arrival_frames=130))
    with pytest.raises(ValueError, match="<= the horizon T=9"):
        task.cost(body, X[:, :10], U[:, :9], idx)
    with pytest.raises(ValueError, match="<= the horizon T=9"):
        task.derivatives(body, X[:, :10], U[:, :9], idx)
