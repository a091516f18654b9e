"""One way to build a body: every ``build_*`` returns a ``Body``, descriptions are named
``...Description``, the old names warn and build the same model, and physics imports no planner."""

from __future__ import annotations

import ast
import importlib.util
import warnings
from pathlib import Path

import numpy as np
import pytest

import ppl_ige.physics as P
from ppl_ige.planning import ILQG, planner_for
from ppl_ige.planning.tasks import ReachTask

HAS_ADROIT = importlib.util.find_spec("gymnasium_robotics") is not None
PHYSICS = Path(P.__file__).parent


def _builders():
    out = {"arm": P.build_arm, "car": P.build_car, "room": P.build_room, "hand": P.build_hand,
           "point_hand": lambda: P.build_point_hand(P.PointHandDescription(), [0.3, 0.0, 0.8], 30.0, 20)}
    if HAS_ADROIT:
        out["adroit"] = P.build_adroit
    return out


@pytest.mark.parametrize("name", sorted(_builders()))
def test_every_builder_returns_a_body(name):
    with warnings.catch_warnings():
        warnings.simplefilter("error", DeprecationWarning)   # the new names never warn
        body = _builders()[name]()
    assert isinstance(body, P.Body)
    assert body.start.shape == (body.nx,) and body.horizon >= 1 and body.tracked_sites
    assert body.default_planner is None          # none named: the planning layer picks


def test_the_package_exports_every_builder_and_description():
    builders = sorted(n for n in P.__all__ if n.startswith("build_"))
    assert builders == ["build_adroit", "build_arm", "build_car", "build_hand", "build_point_hand",
                        "build_room"]
    descriptions = sorted(n for n in P.__all__ if n.endswith("Description"))
    assert descriptions == ["ArmDescription", "CarDescription", "HandDescription", "PointHandDescription",
                            "RoomDescription"]
    assert all(hasattr(P, n) for n in P.__all__)


def _deprecated_calls():
    from ppl_ige.physics import adroit, car, hand, room

    calls = [
        ("car_body", lambda: car.car_body(), "build_car", P.build_car),
        ("room_body", lambda: room.room_body(horizon=30, dt=0.04), "build_room",
         lambda: P.build_room(P.RoomDescription(dt=0.04), horizon=30)),
        ("ManipulationBody()", lambda: hand.ManipulationBody(horizon=20), "build_hand",
         lambda: P.build_hand(horizon=20)),
    ]
    if HAS_ADROIT:
        calls += [
            ("adroit_body", lambda: adroit.adroit_body("pen", horizon=10), "build_adroit",
             lambda: P.build_adroit("pen", horizon=10)),
            ("AdroitBody('pen')", lambda: adroit.AdroitBody("pen", horizon=10), "build_adroit",
             lambda: P.build_adroit("pen", horizon=10)),
        ]
    return calls


@pytest.mark.parametrize("old, call, new, build", _deprecated_calls(),
                         ids=[c[0] for c in _deprecated_calls()])
def test_old_names_warn_with_the_new_name_and_build_the_same_body(old, call, new, build):
    with pytest.warns(DeprecationWarning, match=new):
        body = call()
    again = build()
    assert type(body) is type(again)
    assert body.cache_key() == again.cache_key()        # the compiled model's digest, start and timing
    np.testing.assert_array_equal(body.start, again.start)


def test_hand_scene_is_hand_description_with_a_warning():
    from ppl_ige.physics import hand

    with pytest.warns(DeprecationWarning, match="HandDescription"):
        old = hand.HandScene
    assert old is P.HandDescription
    with pytest.warns(DeprecationWarning, match="HandDescription"):
        assert P.HandScene is P.HandDescription


def test_build_car_returns_the_body_and_car_spec_the_spec():
    import mujoco

    body = P.build_car(P.CarDescription(), start=np.zeros(8), horizon=12)
    assert body.horizon == 12 and body.tracked_sites == ("centre", "front")
    assert isinstance(P.car.car_spec(P.CarDescription()), mujoco.MjSpec)


def test_the_planning_layer_picks_the_planner():
    """iLQG for a MuJoCo body that names none, the body's own when it names one, and a one-line
    TypeError for an object that is neither."""
    body = P.build_room(horizon=10)
    assert planner_for(body) == ILQG()
    own = ILQG(max_iterations=3)
    assert planner_for(P.build_room(horizon=10, planner=own)) is own

    class Grid:
        pass

    with pytest.raises(TypeError, match="pass planner="):
        planner_for(Grid())
    import ppl_ige as ige

    plan = ige.plan(body, ReachTask("puck", np.array([0.0, 0.5, 0.0]), control_weight=0.01))
    direct = ILQG()(body, ReachTask("puck", np.array([0.0, 0.5, 0.0]), control_weight=0.01))
    np.testing.assert_array_equal(np.asarray(plan.states), np.asarray(direct.states))


def test_physics_imports_no_planner():
    """No module of ppl_ige/physics imports ppl_ige.planning (or anything above physics), at the top
    or inside a function: the arrows point down (docs/architecture.md, Layers)."""
    above = ("planning", "goals", "handlers", "primitives", "inference", "models", "agents")
    found = []
    for path in sorted(PHYSICS.glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom):
                names = [node.module or ""] if node.level == 0 else [f"{'.' * node.level}{node.module or ''}"]
                names = [n for n in names if node.level >= 2 or n.startswith("ppl_ige")]
            elif isinstance(node, ast.Import):
                names = [a.name for a in node.names if a.name.startswith("ppl_ige")]
            else:
                continue
            for n in names:
                parts = n.lstrip(".").split(".")
                parts = parts[1:] if parts[0] == "ppl_ige" else parts
                if parts and parts[0] in above:
                    found.append(f"{path.name}:{node.lineno} {n}")
    assert not found, f"physics imports from above: {found}"
