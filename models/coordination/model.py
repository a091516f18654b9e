"""Coordinated reaching: two arms that must take different objects (report thrust 4, Fig. 8a).

Two copies of the reaching arm (:mod:`ppl_ige.models.reaching`'s scene: the same MuJoCo
body, start pose, sensor and noise) sit on opposite sides of a table with two objects. Arm
1's frame is arm 0's turned half a turn about a vertical axis through the table's centre
``c``: a point ``p`` of the world is ``(2 c_x - p_x, 2 c_y - p_y, p_z)`` in arm 1's frame
(the map is its own inverse). So each arm is one :class:`~ppl_ige.physics.world.Body`
in its own frame (they never touch: the arms' workspaces meet only at the objects), and all
the reaching machinery applies to either unchanged.

The program each arm runs, frame by frame (receding horizon, every ``replan_every`` frames):

1. **Plan.** From its current state, plan (iLQG, ``ige.plan``) reaches to both objects over
   the frames left; follow the plan to the object it intends. At the start it intends the
   object that is cheaper for itself (each plans as if alone: the conflict).
2. **Infer the other's target** online with the reaching model: ``goal ~ prior``; the
   other's plan to ``goal`` from its state at the last replanning point; the EKF
   (``TrajectoryLikelihood``) scores the other's hand, seen with noise, frame by frame; the
   posterior by ``ppl_ige.inference.enumerate``. At each replanning point the posterior
   becomes the next prior, mixed with a small hazard of a change of mind
   (``prior = (1 - h) posterior + h / 2``), so a switch of the other is picked up.
3. **Resolve conflicts.** If it believes (``P > conflict_threshold``) the other heads for
   its own object, it compares cost advantages ``a = C(other object) - C(own object)``
   (iLQG costs-to-go from the current states, its own and, from its model of the other, the
   other's): the arm whose advantage is smaller yields and replans toward the other object
   (a tie within ``tie_tolerance`` is broken by a seeded coin). Both arms apply the same
   rule to the same plans, so exactly one yields unless they tie.

The observer sees the other's joint state at each replanning point (a skeleton tracker
reports joint angles) and between them only its hand (with the scene's observation noise).
"""

from __future__ import annotations

import dataclasses
import warnings
from dataclasses import dataclass, field

import numpy as np
import torch
from tqdm.auto import tqdm

import ppl_ige as ige
from ppl_ige.goals import DiscreteGoals, enumerated_posterior
from ppl_ige.models.reaching.scene import ReachingScene
from ppl_ige.planning.tasks import ReachTask

__all__ = ["CoordinationScene", "CoordinationRun", "OtherArm", "infer_other", "coordinate"]

N_OBJECTS = 2


@dataclass
class CoordinationScene:
    """Two arms across a table, two objects.

    :param objects: ``(2, 3)`` object positions in the world (= arm 0's) frame, metres.
        The default puts both nearer (cheaper) for both arms at object 0: the conflict.
    :param table_centre: ``(c_x, c_y)``, the axis arm 1's frame is turned about.
    :param replan_every: frames between replanning points.
    :param switch_hazard: ``h``, the probability an observer gives a change of the other's
        target at each replanning point.
    :param conflict_threshold: posterior that the other heads for one's own object above
        which an arm sees a conflict.
    :param tie_tolerance: advantages within this fraction of each other are a tie.
    :param reaching: the arm, start pose, frames, sensor and noise
        (:class:`~ppl_ige.models.reaching.ReachingScene`; default the built-in scene).
    """

    objects: np.ndarray = field(default_factory=lambda: np.array([[0.37, 0.16, 0.78], [0.44, 0.34, 0.78]]))
    table_centre: tuple = (0.36, 0.18)
    replan_every: int = 10
    switch_hazard: float = 0.05
    conflict_threshold: float = 0.7
    tie_tolerance: float = 0.05
    reaching: ReachingScene = field(default_factory=ReachingScene.default)

    def __post_init__(self):
        self.objects = np.asarray(self.objects, dtype=np.float64)
        if self.objects.shape != (N_OBJECTS, 3) or not np.isfinite(self.objects).all():
            raise ValueError(f"coordination scene: objects must be 2 finite [x, y, z] rows, "
                             f"got shape {self.objects.shape}")
        self.table_centre = tuple(float(v) for v in self.table_centre)
        if len(self.table_centre) != 2:
            raise ValueError("coordination scene: table_centre must be (x, y)")
        if int(self.replan_every) != self.replan_every or self.replan_every < 1:
            raise ValueError(f"coordination scene: replan_every must be an integer >= 1, "
                             f"got {self.replan_every}")
        self.replan_every = int(self.replan_every)
        if not 0 <= self.switch_hazard < 1:
            raise ValueError("coordination scene: switch_hazard must be in [0, 1)")
        if not 0.5 <= self.conflict_threshold < 1:
            raise ValueError("coordination scene: conflict_threshold must be in [0.5, 1)")
        if not self.tie_tolerance >= 0:
            raise ValueError("coordination scene: tie_tolerance must be >= 0")

    # --- frames ---------------------------------------------------------------------------

    def to_arm(self, arm: int, p) -> np.ndarray:
        """World points ``(..., 3)`` in arm ``arm``'s frame (arm 1: half a turn about the table's centre)."""
        p = np.array(p, dtype=np.float64)
        if arm == 1:
            p[..., :2] = 2 * np.asarray(self.table_centre) - p[..., :2]
        return p

    to_world = to_arm
    """Arm-frame points in the world: the half turn is its own inverse."""

    # --- the reaching ingredients, per arm ----------------------------------------------

    @property
    def body(self):
        return self.reaching.body

    @property
    def sensor(self):
        return self.reaching.sensor

    @property
    def motion_noise(self):
        return self.reaching.motion_noise

    @property
    def frames(self) -> int:
        return self.reaching.frames

    @property
    def start(self) -> np.ndarray:
        return self.reaching.start

    def reach_task(self, arm: int, goal) -> ReachTask:
        """Arm ``arm`` reaching object(s) ``goal`` (index tensor of any shape), in the arm's frame."""
        goal = torch.as_tensor(goal).long()
        if ((goal < 0) | (goal >= N_OBJECTS)).any():
            raise ValueError("reach_task: objects are 0 and 1")
        return ReachTask(self.reaching.sites[0], self.to_arm(arm, self.objects)[goal.numpy()])

    def plan_both(self, arm: int, start, horizon: int):
        """Plans of arm ``arm`` to both objects from ``start`` over ``horizon`` steps (batch (2,)).

        Late in a reach the object not intended may be out of reach in the frames left, so
        iLQG's non-convergence warning is silenced here: its cost still ranks the objects.
        """
        task = self.reach_task(arm, torch.arange(N_OBJECTS))
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message="iLQG did not converge", category=RuntimeWarning)
            return ige.plan(self.body, task, start=start, horizon=horizon)


# --- the observer's model of the other arm ------------------------------------------------------


@dataclass
class OtherArm(DiscreteGoals):
    """What one arm's observer knows of the other from a replanning point: a goal scene of
    :func:`ppl_ige.goals.goal_model` whose goals are the two objects.

    ``goal ~ prior``; its plan from ``start`` over ``horizon`` steps; the EKF score of each
    observed hand frame (in the other arm's frame, frame 0 at ``start``).

    :param scene: the two arms and objects.
    :param arm: which arm is observed (0 or 1).
    :param start: (nx,) its state at the replanning point.
    :param horizon: the steps left.
    :param prior: (2,) the prior over its object.
    """

    scene: CoordinationScene
    arm: int
    start: np.ndarray
    horizon: int
    prior: np.ndarray

    observation_name = "hand"
    frames = None

    @property
    def goal_probs(self) -> torch.Tensor:
        return torch.as_tensor(self.prior, dtype=torch.float64)

    @property
    def plan_options(self) -> dict:
        return {"start": self.start, "horizon": self.horizon}

    def task(self, goal) -> ReachTask:
        return self.scene.reach_task(self.arm, goal)

    @property
    def body(self):
        return self.scene.body

    @property
    def sensor(self):
        return self.scene.sensor

    @property
    def motion_noise(self):
        return self.scene.motion_noise

    @property
    def control_noise_std(self) -> float:
        return self.scene.reaching.control_noise


def infer_other(scene: CoordinationScene, arm: int, start, horizon: int, prior, observed) -> np.ndarray:
    """P(other's object | its hand so far since ``start``) after every observed frame, ``(n, 2)``."""
    return enumerated_posterior(OtherArm(scene, arm, start, horizon, prior), observed).numpy()


# --- the interaction ----------------------------------------------------------------------------


@dataclass
class CoordinationRun:
    """What a run of :func:`coordinate` produced (frames t = 0 .. frames-1).

    states ``(2, frames, nx)`` each arm's state in its own frame; hands ``(2, frames, 3)``
    the hands in the world frame; observed ``(2, frames, 3)`` what the other sees of each
    hand (arm frame); beliefs ``(frames, 2, 2)``: ``beliefs[t, i]`` is arm i's posterior
    over the other's object after frame t; intentions ``(frames, 2)`` its MAP; targets
    ``(frames, 2)`` the object each arm is reaching for; replans: frames at which an arm
    switched object; events: ``{"frame", "arm", "from", "to", "advantages"}`` per switch;
    initial_costs ``(2, 2)`` each arm's iLQG cost to each object at the start; objects ``(2, 3)``
    (world frame).
    """

    states: np.ndarray
    hands: np.ndarray
    observed: np.ndarray
    beliefs: np.ndarray
    intentions: np.ndarray
    targets: np.ndarray
    replans: list
    events: list
    initial_costs: np.ndarray
    objects: np.ndarray

    @property
    def final_targets(self) -> list:
        return [int(v) for v in self.targets[-1]]

    def to_json(self) -> dict:
        return {
            "final_targets": self.final_targets,
            "intentions": self.intentions.astype(int).tolist(),
            "replans": [int(f) for f in self.replans],
            "targets": self.targets.astype(int).tolist(),
            "beliefs": np.round(self.beliefs, 6).tolist(),
            "events": self.events,
            "initial_costs": self.initial_costs.tolist(),
            "final_hand_error_m": [float(np.linalg.norm(self.hands[i, -1] - self.objects[g]))
                                   for i, g in enumerate(self.targets[-1])],
        }


def _resolve(i, goal, post, plans, threshold, tolerance, rng):
    """Does arm ``i`` yield? Returns (yield, (own advantage, the other's advantage)) or (False, None)."""
    j, g = 1 - i, goal[i]
    if post[i][g] <= threshold:
        return False, None
    a_own = float(plans[i].cost[1 - g] - plans[i].cost[g])
    a_other = float(plans[j].cost[1 - g] - plans[j].cost[g])
    if abs(a_own - a_other) <= tolerance * max(abs(a_own), abs(a_other)):
        return bool(rng.random() < 0.5), (a_own, a_other)
    return a_own < a_other, (a_own, a_other)


def coordinate(scene: CoordinationScene | None = None, seed: int = 0,
               progress: bool = False) -> CoordinationRun:
    """Run the two arms: reach, infer each other's object, replan on conflict, until done."""
    scene = CoordinationScene() if scene is None else scene
    rng = np.random.default_rng(seed)
    T, k = scene.frames - 1, scene.replan_every
    body, sensor, s_obs = scene.body, scene.sensor, scene.reaching.observation_noise
    x = [scene.start.copy(), scene.start.copy()]
    nx = body.nx
    states = np.zeros((2, T + 1, nx))
    observed = np.zeros((2, T + 1, 3))
    beliefs = np.zeros((T + 1, 2, N_OBJECTS))
    targets = np.zeros((T + 1, 2), dtype=int)
    prior = [np.full(N_OBJECTS, 1.0 / N_OBJECTS) for _ in range(2)]
    post = [p.copy() for p in prior]
    goal = [0, 0]
    replans, events = [], []
    see = lambda X: sensor.observe(torch.as_tensor(X)).numpy()[..., :3]
    for i in range(2):
        states[i, 0] = x[i]
        observed[i, 0] = see(x[i]) + s_obs * rng.standard_normal(3)
    beliefs[0] = np.array(prior)
    with ige.handlers.cache():
        bar = tqdm(range(0, T, k), desc="coordinate", disable=not progress)
        for t0 in bar:
            H = T - t0
            plans = [scene.plan_both(i, x[i], H) for i in range(2)]
            if t0 == 0:
                goal = [int(np.argmin(plans[i].cost)) for i in range(2)]
                initial_costs = np.array([plans[i].cost for i in range(2)])
            else:
                decisions = [_resolve(i, goal, post, plans, scene.conflict_threshold, scene.tie_tolerance,
                                      rng) for i in range(2)]
                for i, (yields, adv) in enumerate(decisions):
                    if yields:
                        events.append({"frame": t0, "arm": i, "from": goal[i], "to": 1 - goal[i],
                                       "advantages": [adv[0], adv[1]]})
                        goal[i] = 1 - goal[i]
                        if t0 not in replans:
                            replans.append(t0)
                h = scene.switch_hazard
                prior = [(1 - h) * post[i] + h / N_OBJECTS for i in range(2)]
            targets[t0] = goal
            n = min(k, H)
            for i in range(2):
                X = np.asarray(ige.simulate(body, plans[i][goal[i]], seed=int(rng.integers(2**31)),
                                            control_noise=scene.reaching.control_noise))
                states[i, t0 + 1:t0 + n + 1] = X[1:n + 1]
                observed[i, t0 + 1:t0 + n + 1] = see(X[1:n + 1]) + s_obs * rng.standard_normal((n, 3))
            for i in range(2):
                j = 1 - i
                probs = infer_other(scene, j, x[j], H, prior[i], observed[j, t0:t0 + n + 1])
                beliefs[t0 + 1:t0 + n + 1, i] = probs[1:]
                post[i] = probs[-1]
            targets[t0 + 1:t0 + n + 1] = goal
            x = [states[i, t0 + n].copy() for i in range(2)]
    hands = np.stack([scene.to_world(i, see(states[i])) for i in range(2)])
    run = CoordinationRun(states=states, hands=hands, observed=observed, beliefs=beliefs,
                          intentions=beliefs.argmax(-1), targets=targets, replans=sorted(replans),
                          events=events, initial_costs=initial_costs, objects=scene.objects)
    return run


def scene_from_dict(d: dict) -> CoordinationScene:
    """A :class:`CoordinationScene` from plain data (the reaching part as ReachingScene's dict)."""
    d = dict(d)
    known = {f.name for f in dataclasses.fields(CoordinationScene)}
    unknown = sorted(set(d) - known)
    if unknown:
        raise ValueError(f"coordination scene: unknown keys {unknown}")
    if "reaching" in d:
        d["reaching"] = ReachingScene.from_dict(d["reaching"])
    return CoordinationScene(**d)
