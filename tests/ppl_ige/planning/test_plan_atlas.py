"""The plan atlas against fully planned targets, its bilinear weights, and its files."""

import dataclasses
import json

import numpy as np
import pytest

from ppl_ige.models.reaching.continuous import table_rectangle
from ppl_ige.models.reaching.scene import ReachingScene
from ppl_ige.planning import planner_for
from ppl_ige.planning.plan_atlas import PlanAtlas
from ppl_ige.planning.tasks import ReachTask


@pytest.fixture(scope="module")
def scene():
    return dataclasses.replace(ReachingScene.default(), frames=60)


@pytest.fixture(scope="module")
def atlas(scene):
    lo, hi, h = table_rectangle(scene)
    return PlanAtlas.build(scene.body, lo.numpy(), hi.numpy(), h, spacing=0.06, tolerance=0.01)


def test_nodes_are_their_own_plans_and_weights_are_bilinear(atlas):
    nodes = atlas.arrays["states"]
    gx = atlas.lo[0] + atlas.spacing[0] * np.arange(atlas.shape[0])
    gy = atlas.lo[1] + atlas.spacing[1] * np.arange(atlas.shape[1])
    xy = np.stack(np.meshgrid(gx, gy, indexing="ij"), -1).reshape(-1, 2)
    np.testing.assert_allclose(atlas.plan(xy).states, nodes, atol=1e-12)
    p = atlas.lo + atlas.spacing * np.array([1.25, 2.5])  # a quarter and a half into a cell
    idx, w = atlas.weights(p[None])
    np.testing.assert_allclose(w[0], [0.75 * 0.5, 0.75 * 0.5, 0.25 * 0.5, 0.25 * 0.5])
    ny = atlas.shape[1]
    assert idx[0].tolist() == [1 * ny + 2, 1 * ny + 3, 2 * ny + 2, 2 * ny + 3]
    lin = np.array([0.3, -0.7])  # bilinear blends reproduce linear functions
    np.testing.assert_allclose(atlas.blend(xy @ lin, p[None]), [p @ lin], atol=1e-12)


def test_interpolated_plans_land_near_fully_planned_ones(scene, atlas):
    """Against iLQG on the targets themselves, at random points (not the build's cell centres)."""
    rng = np.random.default_rng(3)
    xy = rng.uniform(atlas.lo, atlas.hi, (6, 2))
    full = planner_for(scene.body)(scene.body, ReachTask("hand", atlas.points(xy)))
    interp = atlas.plan(xy)
    hand = lambda X: scene.body.site_positions(X.reshape(-1, scene.body.nx), "hand")[:, 0].reshape(  # noqa: E731
        len(xy), -1, 3
    )
    final = np.linalg.norm(hand(interp.states)[:, -1] - atlas.points(xy), axis=-1)
    path = np.linalg.norm(hand(interp.states) - hand(np.asarray(full.states)), axis=-1).max(1)
    assert atlas.check["centres"] == (atlas.shape[0] - 1) * (atlas.shape[1] - 1)
    assert atlas.check["final_error_max"] < 0.005 and atlas.check["path_error_max"] < 0.005  # 3.0, 3.5 mm
    assert final.max() < 0.005 and path.max() < 0.005                    # measured 2.7 and 2.7 mm at 6 cm


def test_save_load_round_trip_and_refusals(atlas, tmp_path):
    path = atlas.save(tmp_path / "a")
    back = PlanAtlas.load(path, key=atlas.key)
    for k in atlas.arrays:
        np.testing.assert_array_equal(back.arrays[k], atlas.arrays[k])
    assert back.shape == atlas.shape and back.check == atlas.check
    with pytest.raises(ValueError, match="another scene or planner"):
        PlanAtlas.load(path, key="0" * 32)
    (tmp_path / "b.json").write_text('{"format": "something else"}')
    with pytest.raises(ValueError, match=r"b.json: missing key 'lo' \(and 8 more problems\)"):
        PlanAtlas.load(tmp_path / "b.npz")
    index = json.loads(path.with_suffix(".json").read_text())
    (tmp_path / "b.json").write_text(json.dumps({**index, "format": "something else"}))
    with pytest.raises(ValueError, match=r"b.json: format: expected one of \['ppl_ige.PlanAtlas/1'\]"):
        PlanAtlas.load(tmp_path / "b.npz")
    (tmp_path / "b.json").write_text(json.dumps({**index, "spacing": [0.04, -1]}))
    with pytest.raises(ValueError, match=r"b.json: spacing\[1\]: expected a number > 0 and <= 10, got -1"):
        PlanAtlas.load(tmp_path / "b.npz")
    (tmp_path / "b.npz").write_bytes(path.read_bytes())
    wrong_shape = [index["shape"][0] + 1, index["shape"][1]]
    (tmp_path / "b.json").write_text(json.dumps({**index, "shape": wrong_shape}))
    with pytest.raises(ValueError, match="are not .* finite node plans"):
        PlanAtlas.load(tmp_path / "b.npz")
    with pytest.raises(ValueError, match="outside the atlas"):
        atlas.weights(np.array([[10.0, 0.0]]))
    with pytest.raises(ValueError, match="lo < hi"):
        PlanAtlas.build(None, [0, 0], [0, 1], 0.8)


def test_cached_builds_once_then_loads(scene, tmp_path, monkeypatch):
    lo, hi, h = table_rectangle(scene)
    args = (scene.body, lo.numpy(), hi.numpy(), h)
    first = PlanAtlas.cached(tmp_path, *args, spacing=0.08, tolerance=0.02)
    monkeypatch.setattr(PlanAtlas, "build", classmethod(lambda *a, **k: pytest.fail("built again")))
    again = PlanAtlas.cached(tmp_path, *args, spacing=0.08, tolerance=0.02)
    np.testing.assert_array_equal(again.arrays["gains"], first.arrays["gains"])
    assert len(list(tmp_path.glob("atlas-*.npz"))) == 1
    with pytest.raises(pytest.fail.Exception, match="built again"):   # other settings are another atlas
        PlanAtlas.cached(tmp_path, *args, spacing=0.07, tolerance=0.02)
