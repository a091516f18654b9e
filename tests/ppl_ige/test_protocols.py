"""Every shipped body, task, planner, plan, sensor, agent and goal scene satisfies its protocol.

``typing.runtime_checkable`` checks only that the attributes exist, so the methods' signatures
are checked too: their leading parameters must be the protocol's, in its order.
"""

from __future__ import annotations

import inspect

import numpy as np
import pytest
import torch

import ppl_ige as ige
from ppl_ige import protocols as P
from ppl_ige.distributions import LinearSensor, MotionNoise, Sensor
from ppl_ige.models.btom.carts_model import CartAgent
from ppl_ige.models.coordination import CoordinationScene, OtherArm
from ppl_ige.models.door_room import DoorRoom
from ppl_ige.models.grid_games.intention import ByIntention
from ppl_ige.models.manipulation import SkillGoals, goal_tasks, tracking_sensor
from ppl_ige.models.parking import ParkingScene
from ppl_ige.models.reaching import ReachingScene, ScaledSensor
from ppl_ige.physics import build_arm, build_car, build_hand, build_room
from ppl_ige.planning import ILQG, JointPlanner, LearnedLocalModels, LevelKPlanner, planner_for
from ppl_ige.planning.markov_game import PlayerTask
from ppl_ige.planning.plan_bank import PlanBank
from ppl_ige.planning.plans import stack_plans
from ppl_ige.planning.reachable_beliefs import reachable_belief_planner
from ppl_ige.planning.tasks import ParkTask, ReachTask


def leading_parameters(fn, n: int) -> list[str]:
    """The names of the first ``n`` parameters of ``fn`` (``self`` dropped for bound methods)."""
    params = [p for p in inspect.signature(fn).parameters.values()
              if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)]
    return [p.name for p in params[:n]]


@pytest.fixture(scope="module")
def room():
    return build_room()


@pytest.fixture(scope="module")
def hand():
    return build_hand()


def test_bodies(room, hand):
    for body in (build_arm(), build_car(), room, hand):
        assert isinstance(body, P.BodyLike), type(body)
        assert body.horizon >= 1 and np.shape(body.start) == (body.nx,)
        assert isinstance(planner_for(body), P.Planner)


def test_tasks(hand):
    targets = np.array([[0.3, 0.0, 0.8], [0.3, 0.1, 0.8]])
    _, quadratic = goal_tasks(hand, "twirl")
    for task in (ReachTask("hand", targets), ParkTask(np.array([[1.0, 3.0, 1.57]])), quadratic[0]):
        assert isinstance(task, P.TrajectoryTask), type(task)
        for method, names in (("cost", ["body", "X", "U", "idx"]), ("derivatives", ["body", "X", "U", "idx"]),
                              ("error", ["body", "xT", "idx"]), ("validate", ["body"])):
            assert leading_parameters(getattr(task, method), len(names)) == names, (type(task), method)
    assert isinstance(PlayerTask(0), P.Task)
    assert not isinstance(PlayerTask(0), P.TrajectoryTask)     # a game task has no cost to differentiate


def test_planners(room):
    from ppl_ige.models.btom.trucks_model import plan_food_trucks

    shipped = [ILQG(), PlanBank(room), LearnedLocalModels(), JointPlanner(), LevelKPlanner(),
               ByIntention(JointPlanner(), LevelKPlanner()), reachable_belief_planner, plan_food_trucks]
    for planner in shipped:
        assert isinstance(planner, P.Planner), planner
        assert leading_parameters(planner, 2) == ["body", "task"], planner


def test_plans(room):
    doors = np.array([[1.0, 2.0, 0.0], [-1.0, 2.0, 0.0]])
    plan = ige.plan(room, ReachTask("puck", doors, control_weight=0.01))
    stacked = stack_plans([plan[0], plan[1]])
    for p in (plan, stacked):
        assert isinstance(p, P.PlanLike), type(p)
        np.testing.assert_array_equal(np.asarray(p[1].states), np.asarray(plan.states)[1])


def test_sensors(room):
    base = Sensor(room, ("puck",), 0.05)
    linear = LinearSensor(torch.eye(4)[:2], covariance=torch.eye(2) * 0.01)
    for sensor in (base, linear, ScaledSensor(base, torch.tensor([1.0, 2.0]))):
        assert isinstance(sensor, P.SensorLike), type(sensor)
        x = torch.zeros(3, room.nx, dtype=torch.float64)
        assert sensor.observe(x).shape[-1] == sensor.dim
        assert sensor.jacobian(x).shape[-2:] == (sensor.dim, room.nx)


@pytest.mark.parametrize("agent", ["GridBeliefAgent", "CartAgent"])
def test_agents(agent):
    from ppl_ige.agents import GridBeliefAgent

    cls = {"GridBeliefAgent": GridBeliefAgent, "CartAgent": CartAgent}[agent]
    for method, names in (("policy", ["belief", "state", "world"]),
                          ("percept_distribution", ["state", "world"]),
                          ("belief_transition", ["belief", "state", "world"])):
        assert leading_parameters(getattr(cls, method), len(names) + 1)[1:] == names, (agent, method)


def test_goal_scenes(room, hand):
    reaching = ReachingScene.default()
    tasks = goal_tasks(hand, "hold")[1]
    scenes = [reaching, ParkingScene.default(), DoorRoom(room),
              OtherArm(CoordinationScene(reaching=reaching), 1, reaching.start, 50, np.array([0.5, 0.5])),
              SkillGoals(hand, tasks, LearnedLocalModels(), tracking_sensor(hand), MotionNoise(0.03))]
    for scene in scenes:
        assert isinstance(scene, P.GoalScene), type(scene)
        prior = scene.goal_distribution()
        assert torch.allclose(prior.probs.sum(), torch.tensor(1.0, dtype=prior.probs.dtype))
        assert isinstance(scene.task(torch.tensor(0)), P.Task)
        assert scene.sensor.dim >= 1 and isinstance(scene.motion_noise, MotionNoise)


def test_the_engine_checks_the_protocols_where_a_users_object_enters(room):
    """A user's object that lacks a protocol's attribute is refused at the boundary with a one-line
    TypeError naming what it lacks (not an AttributeError deep inside)."""
    from ppl_ige.distributions import TrajectoryLikelihood
    from ppl_ige.goals import goal_model

    class NotASensor:
        dim = 2

    plan = ige.plan(room, ReachTask("puck", np.array([[1.0, 2.0, 0.0]]), control_weight=0.01))
    with pytest.raises(TypeError, match=r"TrajectoryLikelihood: a NotASensor is not a SensorLike .*observe"):
        TrajectoryLikelihood(plan, NotASensor())
    with pytest.raises(TypeError, match="goal_model: a DoorRoomLookalike is not a GoalScene"):
        goal_model(type("DoorRoomLookalike", (), {})(), np.zeros((2, 2)))
    with pytest.raises(TypeError, match="ILQG: a object is not a BodyLike"):
        ILQG()(object(), ReachTask("puck", np.array([[1.0, 2.0, 0.0]])))
    with pytest.raises(TypeError, match="act: a str is not a Agent .*policy"):
        ige.act("agent", 0, 0, 0)


def _shared_class_names(packages) -> dict:
    """Public class name -> the modules defining it, for names defined in more than one module of
    ``packages`` (and their subpackages). Deprecated aliases (a module ``__getattr__``'s old names)
    are not in a module's namespace, so they are not counted."""
    import importlib
    import pkgutil

    seen = {}
    for package in packages:
        names = [package] + [i.name for i in pkgutil.walk_packages(importlib.import_module(package).__path__,
                                                                   f"{package}.")]
        for module_name in names:
            module = importlib.import_module(module_name)
            for name, obj in vars(module).items():
                if inspect.isclass(obj) and not name.startswith("_") and obj.__module__ == module_name:
                    seen.setdefault(name, []).append(module_name)
    return {n: m for n, m in seen.items() if len(m) > 1}


def test_no_two_public_classes_of_the_engine_or_the_models_share_a_name():
    """The engine (ppl_ige, ppl_ige.inference) and every model family (ppl_ige.models) together:
    one public class per name (issue 29: ``Demonstration`` and ``FilterResult`` were two each)."""
    shared = _shared_class_names(["ppl_ige", "ppl_ige.inference", "ppl_ige.models"])
    assert not shared, shared


def test_the_name_check_sees_a_shared_name(tmp_path, monkeypatch):
    for sub in ("a", "b"):
        (tmp_path / "twins" / sub).mkdir(parents=True)
        (tmp_path / "twins" / sub / "__init__.py").write_text("class Twin:\n    pass\n")
    (tmp_path / "twins" / "__init__.py").write_text("")
    monkeypatch.syspath_prepend(str(tmp_path))
    assert _shared_class_names(["twins"]) == {"Twin": ["twins.a", "twins.b"]}


def test_the_old_protocol_names_warn_and_name_the_new_ones():
    for old, new in (("Body", "BodyLike"), ("Plan", "PlanLike"), ("Sensor", "SensorLike")):
        with pytest.warns(DeprecationWarning, match=f"protocols.{new}"):
            assert getattr(P, old) is getattr(P, new)
