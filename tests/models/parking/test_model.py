"""The parking domain: the car body, its task, iLQG parks, and goal inference over spots."""

import json

import mujoco
import numpy as np
import pytest
import torch

import ppl_ige as ige
from ppl_ige import goals as G
from ppl_ige.models import parking
from ppl_ige.models.cli import main as cli_main
from ppl_ige.physics.car import CarDescription, car_spec


@pytest.fixture(scope="module")
def scene():
    return parking.ParkingScene.default()


@pytest.fixture(scope="module")
def plans(scene):
    return G.plan_all_goals(scene)


@pytest.fixture(scope="module")
def drives(scene, plans):
    """Two noisy drives to every spot and their posteriors (fast path), {(spot, seed): (y, probs)}."""
    out = {}
    for spot in range(scene.n_spots):
        for seed in range(2):
            y = G.synthetic_observations(scene, spot, seed, plans=plans)
            out[spot, seed] = y, G.online_posterior(scene, y, plans).numpy()
    return out


def test_car_is_a_kinematic_bicycle():
    """Steady cornering: yaw rate = v_rear tan(δ) / L and no lateral slip at the rear axle (Rajamani §2.2)."""
    car = CarDescription()
    model = car_spec(car).compile()
    assert model.nq == model.nv == 4 and model.nu == 4
    data = mujoco.MjData(model)
    for _ in range(60):
        data.ctrl[:2] = [2.5, 0.35]
        mujoco.mj_step(model, data)
    x, y, yaw, steer = data.qpos
    vx, vy, w, _ = data.qvel
    v_long = vx * np.cos(yaw) + vy * np.sin(yaw)
    rear_lat = -vx * np.sin(yaw) + vy * np.cos(yaw) - w * car.wheelbase / 2   # lateral velocity, rear axle
    assert steer == pytest.approx(0.35, abs=0.01)
    assert v_long == pytest.approx(2.5, rel=0.02)
    assert w == pytest.approx(v_long * np.tan(steer) / car.wheelbase, rel=0.05)
    assert abs(rear_lat) < 0.05 * v_long


def test_task_derivatives_match_finite_differences(scene):
    body, task = scene.body, scene.task(torch.arange(scene.n_spots))
    rng = np.random.default_rng(0)
    N, T = scene.n_spots, 5
    X = rng.normal(size=(N, T + 1, body.nx))
    X[..., 0] += np.linspace(-4, 14, T + 1)
    U = rng.normal(size=(N, T, body.nu))
    idx = np.arange(N)
    lx, lu, lxx, luu, lux = task.derivatives(body, X, U, idx)
    eps = 1e-6
    for t, i in [(0, 0), (1, 1), (2, 0), (T, 0), (T, 1), (T, 2), (T, 4), (T, 6)]:
        E = np.zeros_like(X)
        E[:, t, i] = eps
        fd = (task.cost(body, X + E, U, idx) - task.cost(body, X - E, U, idx)) / (2 * eps)
        np.testing.assert_allclose(lx[:, t, i], fd, rtol=1e-5, atol=1e-5)
    for t, i in [(0, 0), (3, 1), (4, 2)]:
        E = np.zeros_like(U)
        E[:, t, i] = eps
        fd = (task.cost(body, X, U + E, idx) - task.cost(body, X, U - E, idx)) / (2 * eps)
        np.testing.assert_allclose(lu[:, t, i], fd, rtol=1e-5, atol=1e-5)
    assert (np.linalg.eigvalsh(lxx) > -1e-9).all() and (np.linalg.eigvalsh(luu) > 0).all()


def test_ilqg_parks_in_every_spot(scene, plans):
    xT = plans.states[:, -1]
    idx = np.arange(scene.n_spots)
    task = scene.task(torch.arange(scene.n_spots))
    assert plans.converged.all()
    assert (task.error(scene.body, xT, idx) < 0.05).all()                # centre within 5 cm of the spot's
    assert (task.heading_error(xT, idx) < 0.06).all()                     # heading within 3.5 degrees
    assert (np.linalg.norm(xT[:, 4:6], axis=-1) < 0.1).all()              # at rest
    # until the first turning point every plan keeps to the aisle's line
    first_turn = scene.spots[:, 0].min() - scene.costs.turn_distance
    in_aisle = plans.states[:, :, 0] < first_turn - 1.0
    assert np.abs(plans.states[:, :, 1][in_aisle]).max() < 0.3


def test_posteriors_are_distributions_and_recover_the_spot(scene, drives):
    correct = 0
    for (spot, _), (_, probs) in drives.items():
        assert probs.shape == (scene.frames, scene.n_spots)
        assert (probs >= 0).all()
        np.testing.assert_allclose(probs.sum(-1), 1.0, atol=1e-9)
        correct += int(probs[-1].argmax() == spot)
    assert correct == len(drives)                                         # 12 of 12 drives (measured: all)


def test_early_frames_ambiguous_late_frames_resolved(scene, drives):
    H = np.array([G.entropy(p) for _, p in drives.values()])       # (drives, frames)
    h_max = np.log(scene.n_spots)
    assert (H[:, 3] > 0.9 * h_max).all()                                  # frame 3: still nearly uniform
    assert (H[:, -1] < 0.05).all()                                        # last frame: resolved
    settle = {k: G.settling_frame(p, k[0]) for k, (_, p) in drives.items()}
    near = np.mean([settle[k] for k in settle if k[0] in (0, 3)])
    far = np.mean([settle[k] for k in settle if k[0] in (2, 5)])
    # far spots resolve later: a drive fits them until it passes the near ones
    assert far > near + 5


def test_enumeration_equals_the_fast_path_and_cache(scene, plans, drives):
    y, probs = drives[4, 0]
    with ige.handlers.cache():
        enum = G.enumerated_posterior(scene, y[:40]).numpy()
    np.testing.assert_allclose(enum, probs[:40], atol=1e-8)


def test_scene_round_trip_and_bad_input(scene, tmp_path):
    path = tmp_path / "lot.json"
    scene.save(path)
    again = parking.ParkingScene.load(path)
    assert again.to_dict() == scene.to_dict()
    with pytest.raises(ValueError, match="spot indices"):
        scene.task(torch.tensor(scene.n_spots))
    bad = scene.to_dict()
    bad["wheels"] = 3
    path.write_text(json.dumps(bad))
    with pytest.raises(ValueError,
                       match=r"lot.json: unknown key 'wheels'; the known keys are \['aisle_half_width'"):
        parking.ParkingScene.load(path)
    path.write_text("{not json")
    with pytest.raises(ValueError, match="not valid JSON"):
        parking.ParkingScene.load(path)
    with pytest.raises(ValueError, match="car_start"):
        parking.ParkingScene.from_dict({**scene.to_dict(), "car_start": [0, 0]})
    with pytest.raises(ValueError, match="CarDescription"):
        CarDescription(wheelbase=-1.0)


def test_cli_bad_input_exits_2(tmp_path, capsys):
    assert cli_main(["park", "--spot", "6"]) == 2
    assert "out of range" in capsys.readouterr().err
    (tmp_path / "bad.json").write_text("[1, 2]")
    assert cli_main(["park", "--scene", str(tmp_path / "bad.json")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert "bad.json: (the file): expected a parking-lot scene, got a list of 2" in err
