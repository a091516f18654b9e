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
   other's plan to ``goal`` from its *estimated* state at the last replanning point; the EKF
   (``TrajectoryLikelihood``) scores the other's hand, seen with noise, frame by frame; the
   posterior by ``ppl_ige.inference.enumerate``. At each replanning point the posterior
   becomes the next prior, mixed with a small hazard of a change of mind
   (``prior = (1 - h) posterior + h / 2``), so a switch of the other is picked up.
3. **Track the other's state** (:func:`estimate_other`): the same EKF, over each goal's
   plan, gives the filtered state ``x̂_{t|t}`` (mean and covariance) given the hand seen so
   far (:func:`ppl_ige.distributions.filtered.filtered_states`); the estimate is their
   mixture under the posterior over goals: its mean ``Σ_g P(g | y) x̂_g`` and covariance
   ``Σ_g P(g | y) (P_g + (x̂_g - x̂)(x̂_g - x̂)ᵀ)``. The mixture mean, not the MAP goal's, is
   the least-squares estimate under the observer's own model; while the posterior is still
   split (just after a switch) it does not jump between the plans, and once the posterior
   settles it is the MAP goal's. At the next replanning point the other's plans (for
   inference and for the costs in step 4) start at this mean, and the filter starts with
   the estimate's covariance (its diagonal, ``MotionNoise.initial_std``); the frame at the
   replanning point, already in the estimate, is not scored twice (it counts as lost).
4. **Resolve conflicts.** If it believes (``P > conflict_threshold``) the other heads for
   its own object, it compares cost advantages ``a = C(other object) - C(own object)``
   (iLQG costs-to-go, its own from its own state, the other's from its *estimate* of the
   other's state): the arm whose advantage is smaller yields and replans toward the other
   object (a tie within ``tie_tolerance`` is broken by a seeded coin). Both arms apply the
   same rule, but each to its own estimate of the other, so the two need not agree exactly
   (both may yield, or neither); the conflict then stands at the next replanning point and
   is resolved again.

What an arm observes of the other: only its hand (its tracked point, with the scene's
observation noise), every frame; never its joint state. The start is common knowledge:
both arms start at the scene's start pose (``ReachingScene.start``), so at t = 0 each
arm's estimate of the other is that pose, exactly. An arm knows its own state (it plans
from it). The true states are kept in :class:`CoordinationRun` for plots and diagnostics
only; the decision loop reads the other arm only through ``observed``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from tqdm.auto import tqdm

import ppl_ige as ige

from .observer import OtherArm, estimate_other, infer_other, observe_other, plan_other
from .scene import N_OBJECTS, CoordinationScene, scene_from_dict

__all__ = ["CoordinationScene", "CoordinationRun", "coordinate", "scene_from_dict",
           "OtherArm", "infer_other", "plan_other", "estimate_other"]  # .scene's and .observer's but two


# --- the interaction ----------------------------------------------------------------------------


@dataclass
class CoordinationRun:
    """What a run of :func:`coordinate` produced (frames t = 0 .. frames-1).

    states ``(2, frames, nx)`` each arm's true state in its own frame (diagnostics only: no
    arm reads the other's); hands ``(2, frames, 3)`` the hands in the world frame; observed
    ``(2, frames, 3)`` what the other sees of each hand (arm frame); estimates
    ``(frames, 2, nx)``: ``estimates[t, i]`` is arm i's estimate of the other's state (the
    other's frame) after frame t, ``estimate_stds`` ``(frames, 2, ndx)`` its std;
    estimated_hands ``(2, frames, 3)``: ``estimated_hands[i]`` the other's hand at arm i's
    estimate (world frame, compare with ``hands[1 - i]``); beliefs ``(frames, 2, 2)``:
    ``beliefs[t, i]`` is arm i's posterior over the other's object after frame t; intentions
    ``(frames, 2)`` its MAP; targets ``(frames, 2)`` the object each arm is reaching for;
    replans: frames at which an arm switched object; events: ``{"frame", "arm", "from", "to",
    "advantages"}`` per switch; initial_costs ``(2, 2)`` each arm's iLQG cost to each object at
    the start; objects ``(2, 3)`` (world frame).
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
    estimates: np.ndarray
    estimate_stds: np.ndarray
    estimated_hands: np.ndarray

    @property
    def final_targets(self) -> list:
        return [int(v) for v in self.targets[-1]]

    @property
    def estimate_errors(self) -> np.ndarray:
        """``(2, frames)``: the distance (m) from arm i's estimate of the other's hand to the other's hand."""
        return np.linalg.norm(self.estimated_hands - self.hands[::-1], axis=-1)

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
            "estimate_hand_error_m": {                  # per observer: its estimate of the other's hand
                "mean": self.estimate_errors.mean(-1).tolist(),
                "max": self.estimate_errors.max(-1).tolist(),
                "final": self.estimate_errors[:, -1].tolist(),
            },
        }


def _resolve(i, goal, post, own, other, threshold, tolerance, rng):
    """Does arm ``i`` yield?

    :param goal: the two arms' objects.
    :param post: the two arms' posteriors (2,) over the other's object.
    :param own: arm i's plans to both objects from its own state.
    :param other: arm i's plans of the other to both objects from its estimate of the other's state.
    :returns: (yield, (own advantage, the other's advantage)), or (False, None) without a conflict.
    """
    g = goal[i]
    if post[i][g] <= threshold:
        return False, None
    a_own = float(own.cost[1 - g] - own.cost[g])
    a_other = float(other.cost[1 - g] - other.cost[g])
    if abs(a_own - a_other) <= tolerance * max(abs(a_own), abs(a_other)):
        return bool(rng.random() < 0.5), (a_own, a_other)
    return a_own < a_other, (a_own, a_other)


def _decide(scene, t0, goal, post, own, other, rng, events, replans):
    """At replanning point ``t0`` each arm resolves a conflict it sees (:func:`_resolve`),
    from its own plans and its plans of the other; ``goal``, ``events``, ``replans`` are updated."""
    decisions = [_resolve(i, goal, post, own[i], other[i], scene.conflict_threshold, scene.tie_tolerance, rng)
                 for i in range(2)]
    for i, (yields, adv) in enumerate(decisions):
        if yields:
            events.append({"frame": t0, "arm": i, "from": goal[i], "to": 1 - goal[i],
                           "advantages": [adv[0], adv[1]]})
            goal[i] = 1 - goal[i]
            if t0 not in replans:
                replans.append(t0)


def coordinate(scene: CoordinationScene | None = None, seed: int = 0,
               progress: bool = False) -> CoordinationRun:
    """Run the two arms: reach, infer each other's object and state from the other's hand,
    replan on conflict, until done.

    :param scene: the two arms and objects (default :class:`CoordinationScene`).
    :param seed: the seed of the reaches' noise, the observation noise and tie-breaking coins.
    :param progress: show a progress bar.
    :returns: the :class:`CoordinationRun`.
    """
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
    # arm i's estimate of the other (the start pose is common knowledge: known exactly at t = 0)
    est = [scene.start.copy(), scene.start.copy()]
    est_std = [np.zeros(nx), np.zeros(nx)]
    estimates = np.zeros((T + 1, 2, nx))
    estimate_stds = np.zeros((T + 1, 2, nx))
    estimates[0] = est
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
            own = [scene.plan_both(i, x[i], H) for i in range(2)]
            other = [plan_other(scene, 1 - i, est[i], H) for i in range(2)]
            if t0 == 0:
                goal = [int(np.argmin(own[i].cost)) for i in range(2)]
                initial_costs = np.array([own[i].cost for i in range(2)])
            else:
                _decide(scene, t0, goal, post, own, other, rng, events, replans)
                h = scene.switch_hazard
                prior = [(1 - h) * post[i] + h / N_OBJECTS for i in range(2)]
            targets[t0] = goal
            n = min(k, H)
            for i in range(2):
                X = np.asarray(ige.simulate(body, own[i][goal[i]], seed=int(rng.integers(2**31)),
                                            control_noise=scene.reaching.control_noise))
                states[i, t0 + 1:t0 + n + 1] = X[1:n + 1]
                observed[i, t0 + 1:t0 + n + 1] = see(X[1:n + 1]) + s_obs * rng.standard_normal((n, 3))
            for i in range(2):
                probs, means, stds = observe_other(scene, i, H, prior[i], observed[1 - i, t0:t0 + n + 1],
                                                    est[i], est_std[i])
                beliefs[t0 + 1:t0 + n + 1, i] = probs[1:]
                estimates[t0 + 1:t0 + n + 1, i] = means[1:]
                estimate_stds[t0 + 1:t0 + n + 1, i] = stds[1:]
                post[i], est[i], est_std[i] = probs[-1], means[-1], stds[-1]
            targets[t0 + 1:t0 + n + 1] = goal
            x = [states[i, t0 + n].copy() for i in range(2)]
    hands = np.stack([scene.to_world(i, see(states[i])) for i in range(2)])
    estimated_hands = np.stack([scene.to_world(1 - i, see(estimates[:, i])) for i in range(2)])
    run = CoordinationRun(states=states, hands=hands, observed=observed, beliefs=beliefs,
                          intentions=beliefs.argmax(-1), targets=targets, replans=sorted(replans),
                          events=events, initial_costs=initial_costs, objects=scene.objects,
                          estimates=estimates, estimate_stds=estimate_stds, estimated_hands=estimated_hands)
    return run
