"""Goal inference from reaching: the report's first thrust (Figs. 1-5).

A humanoid's 6-DoF left arm reaches for one of 16 targets on a table; an observer sees
the hand, frame by frame (a Kinect's skeleton track), and infers the target. The
generative program is the report's Eq. 1, written as a Pyro model::

    goal = pyro.sample("goal", dist.Categorical(logits=scene.goal_prior_tensor.log()))
    plan = ige.plan(scene.body, scene.reach_task(goal))            # iLQG, memoized by cache()
    track = TrajectoryLikelihood(plan, scene.sensor, scene.motion_noise, frames=scene.frames)
    for t, frame in enumerate(track.steps(observed)):
        with poutine.mask(mask=frame.seen):                          # a lost frame scores 0
            pyro.sample(f"hand_{t}", frame.predictive, obs=frame.y)

and ``ppl_ige.inference.enumerate`` inverts it: the posterior over the 16 targets after
every frame.

Target numbering: index = row * 4 + col, 0-based; row 0 is nearest the body, column 0 on
the left hand's side (columns 0-1 are the "left" side of the report's ANOVA). The report
numbers its targets 1..16 down each column (1-based), so its number is ``col * 4 + row +
1``: its targets 5 and 8 (rows 1 and 4 of column 2) are our indices 1 and 13.

Frames: frame t observes the plan's state x_t, t = 0 .. frames-1, so a scene with 120
frames plans 119 steps of ``dt`` seconds from the start pose.
"""

from __future__ import annotations

import dataclasses
import functools
import json
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, ClassVar

import numpy as np
import pyro
import pyro.distributions as dist
import torch
from pyro import poutine
from tqdm import tqdm

import ppl_ige as ige
from ppl_ige.distributions import MotionNoise, Sensor, TrajectoryLikelihood, as_observations
from ppl_ige.inference import enumerate as enumerate_posterior
from ppl_ige.models.common.scene_files import JsonScene
from ppl_ige.physics.arm import ArmDescription, build_arm
from ppl_ige.planning.tasks import ReachTask

if TYPE_CHECKING:
    import pandas as pd

__all__ = [
    "ReachingScene",
    "reaching_model",
    "target_index",
    "target_row_col",
    "report_number",
    "plan_all_targets",
    "synthetic_reach",
    "infer_online",
    "infer_enumerate",
    "settling_frame",
    "run_experiment",
    "anova_row_side",
    "REPORT_ANOVA",
]

N_ROWS = N_COLS = 4
N_TARGETS = N_ROWS * N_COLS
REPORT_ANOVA = {"row": {"F": 12.53, "df": (3, 79), "p": "< 0.00001"},
                "side": {"F": 4.44, "df": (1, 79), "p": "< 0.05"}}
"""The report's two-way ANOVA of the settling frame on row and side (its denominators as printed)."""


def target_index(row: int, col: int) -> int:
    """Our 0-based target index ``row * 4 + col`` (row 0 nearest, column 0 on the left hand's side)."""
    if not (0 <= row < N_ROWS and 0 <= col < N_COLS):
        raise ValueError(f"target ({row},{col}) is off the 4x4 grid: rows and columns are 0..3")
    return row * N_COLS + col


def target_row_col(index: int) -> tuple[int, int]:
    """(row, col) of a 0-based target index."""
    if not 0 <= index < N_TARGETS:
        raise ValueError(f"target index {index} is off the grid: 0..15")
    return divmod(int(index), N_COLS)


def report_number(index: int) -> int:
    """The report's 1-based target number (counted down each column) of our index: 1 -> 5, 13 -> 8."""
    row, col = target_row_col(index)
    return col * N_ROWS + row + 1


@dataclass
class ReachingScene(JsonScene):
    """A reaching scene: data that defines a model (the report takes it from a Kinect).

    :param table_height: height of the table top above the floor, metres.
    :param targets: (16, 3) target positions in the world frame, metres, in index order
        (row * 4 + col; row 0 nearest the body, column 0 on the left hand's side).
    :param arm: the arm's segment lengths, joint limits and actuators
        (``ppl_ige.physics.arm.ArmDescription``).
    :param start_pose: the arm's joint angles (qpos, radians, ``JOINT_NAMES`` order) at
        frame 0; it starts at rest. Overrides ``arm.start_qpos``.
    :param frames: number of observed frames (frame t sees state x_t; the plan has
        ``frames - 1`` steps of ``arm.timestep * arm.frame_skip`` seconds). Overrides
        ``arm.frames``.
    :param observation_noise: std of the sensor's noise on each hand coordinate, metres
        (default 0.015: a Kinect tracks a hand to about 1-2 cm).
    :param control_noise: std of the Gaussian noise on each control of a synthetic reach, in
        the actuators' normalized ctrl units (torque = gear * u, gear = the motor's peak
        torque; default 0.01, i.e. 1% of each motor's peak torque per frame, about half the
        largest planned control); the observer's filter assumes the same unless
        ``filter_control_noise`` says otherwise.
    :param state_noise: std of additive noise on each state coordinate per step (default 0).
    :param filter_control_noise: control noise the observer's EKF assumes (None: the
        generative ``control_noise``).
    :param goal_prior: (16,) prior over targets (None: uniform).
    :param sites: the tracked points (default the hand).
    :param name: a label.
    :param movement_time: None (default): every reach lasts the whole plan and arrives at its
        final frame. Or ``{"a": s, "b": s/bit, "width": m}``: Fitts' law, the movement time
        to a target at distance D (metres, straight line from the hand's start position) is
        ``MT = a + b log2(2 D / width)`` seconds (Fitts 1954, the original form), and the
        plan arrives by frame ``round(MT / dt)`` and holds the hand at the target to the end
        (``ReachTask``'s ``arrival_frames``). Every target's frame must lie in
        1 .. frames - 1. See :meth:`arrival_frames`. Left out of :meth:`to_dict` when None,
        so a scene without it writes the same JSON (and cache key) as before the option.
    """

    builtin: ClassVar[str] = "reaching_default.json"

    table_height: float
    targets: np.ndarray
    arm: ArmDescription
    start_pose: tuple
    frames: int = 120
    observation_noise: float = 0.015
    control_noise: float = 0.01
    state_noise: float = 0.0
    filter_control_noise: float | None = None
    goal_prior: tuple | None = None
    sites: tuple = ("hand",)
    name: str = "reaching"
    movement_time: dict | None = None
    _cache: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self):
        self.targets = np.asarray(self.targets, dtype=np.float64)
        if self.targets.shape != (N_TARGETS, 3) or not np.isfinite(self.targets).all():
            raise ValueError(f"scene: targets must be 16 finite [x, y, z] rows, "
                             f"got shape {self.targets.shape}")
        self.table_height = float(self.table_height)
        if not np.isfinite(self.table_height):
            raise ValueError("scene: table_height must be finite")
        self.start_pose = tuple(float(v) for v in self.start_pose)
        if len(self.start_pose) != len(self.arm.start_qpos):
            raise ValueError(f"scene: start_pose needs {len(self.arm.start_qpos)} joint angles, "
                             f"got {len(self.start_pose)}")
        self.sites = tuple(str(s) for s in self.sites)
        if not self.sites:
            raise ValueError("scene: sites must name at least one tracked point")
        if int(self.frames) != self.frames or self.frames < 2:
            raise ValueError(f"scene: frames must be an integer >= 2, got {self.frames}")
        self.frames = int(self.frames)
        for k in ("observation_noise", "control_noise", "state_noise", "filter_control_noise"):
            v = getattr(self, k)
            if v is None and k == "filter_control_noise":
                continue
            v = float(v)
            setattr(self, k, v)
            if not np.isfinite(v) or v < 0:
                raise ValueError(f"scene: {k} must be finite and >= 0, got {v}")
        if self.observation_noise <= 0:
            raise ValueError("scene: observation_noise must be > 0")
        if self.goal_prior is not None:
            p = np.asarray(self.goal_prior, dtype=np.float64)
            if p.shape != (N_TARGETS,) or (p < 0).any() or not np.isclose(p.sum(), 1.0):
                raise ValueError("scene: goal_prior must be 16 non-negative numbers summing to 1")
            self.goal_prior = tuple(float(v) for v in p)
        if self.movement_time is not None:
            self.movement_time = _check_movement_time(self.movement_time)
            self.arrival_frames()  # every target's arrival frame must fit the scene's frames

    # --- construction and files ---------------------------------------------------------------

    def to_dict(self) -> dict:
        d = {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.init}
        d["targets"] = self.targets.tolist()
        d["arm"] = self.arm.to_dict()
        d["start_pose"] = list(self.start_pose)
        d["sites"] = list(self.sites)
        d["goal_prior"] = None if self.goal_prior is None else list(self.goal_prior)
        if self.movement_time is None:
            del d["movement_time"]  # the default scene's JSON is as before the option existed
        else:
            d["movement_time"] = dict(self.movement_time)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "ReachingScene":
        if not isinstance(d, dict):
            raise ValueError("scene: expected a JSON object")
        known = {f.name for f in dataclasses.fields(cls) if f.init}
        unknown = sorted(set(d) - known)
        if unknown:
            raise ValueError(f"scene: unknown keys {unknown}; known keys are {sorted(known)}")
        missing = sorted(k for k in ("table_height", "targets", "arm", "start_pose") if k not in d)
        if missing:
            raise ValueError(f"scene: missing keys {missing}")
        d = dict(d)
        try:
            d["arm"] = ArmDescription.from_dict(d["arm"])
        except (TypeError, KeyError, ValueError, AttributeError) as e:
            raise ValueError(f"scene: bad arm description: {e}") from None
        try:
            return cls(**d)
        except TypeError as e:
            raise ValueError(f"scene: a value has the wrong type ({e})") from None

    def cache_key(self):
        return json.dumps(self.to_dict(), sort_keys=True)

    # --- the model's ingredients --------------------------------------------------------------

    @property
    def body(self):
        """The MuJoCo arm, table and targets (built once per scene, with ``build_arm``)."""
        if "body" not in self._cache:
            desc = dataclasses.replace(self.arm, start_qpos=self.start_pose, frames=self.frames)
            self._cache["body"] = build_arm(desc, table_height=self.table_height, targets=self.targets)
        return self._cache["body"]

    @property
    def start(self) -> np.ndarray:
        """The start state x_0 = [start_pose, 0]."""
        return np.concatenate([np.asarray(self.start_pose), np.zeros(len(self.start_pose))])

    @property
    def horizon(self) -> int:
        """Plan steps: frames - 1."""
        return self.frames - 1

    def movement_times(self) -> np.ndarray | None:
        """Fitts' law movement time to each target, seconds, (16,); None without ``movement_time``.

        ``MT = a + b log2(2 D / width)``, D the straight-line distance from the hand's start
        position to the target.
        """
        if self.movement_time is None:
            return None
        mt = self.movement_time
        D = np.linalg.norm(self.targets - self.hand_start(), axis=-1)
        return mt["a"] + mt["b"] * np.log2(2.0 * D / mt["width"])

    def arrival_frames(self) -> np.ndarray | None:
        """The frame by which the plan to each target arrives, ``round(MT / dt)``, (16,) ints.

        None without ``movement_time`` (every plan arrives at its final frame).
        """
        mt = self.movement_times()
        if mt is None:
            return None
        dt = self.arm.timestep * self.arm.frame_skip
        frames = np.rint(mt / dt).astype(np.int64)
        bad = np.flatnonzero((frames < 1) | (frames > self.horizon))
        if len(bad):
            raise ValueError(
                f"scene: movement_time gives targets {bad.tolist()} arrival times "
                f"{np.round(mt[bad], 3).tolist()} s; each must lie in {dt:g} .. {self.horizon * dt:g} s "
                f"(frames 1 .. {self.horizon} of {dt:g} s)"
            )
        return frames

    def reach_task(self, goal) -> ReachTask:
        """The iLQG task of reaching target(s) ``goal`` (an index tensor of any shape) with the hand.

        With ``movement_time`` the task carries each target's arrival frame (arrive, then hold).
        """
        goal = torch.as_tensor(goal).long()
        if ((goal < 0) | (goal >= N_TARGETS)).any():
            raise ValueError("reach_task: target indices are 0..15")
        arrival = self.arrival_frames()
        if arrival is None:
            return ReachTask(self.sites[0], self.targets[goal.numpy()])
        return ReachTask(self.sites[0], self.targets[goal.numpy()], arrival_frames=arrival[goal.numpy()])

    @property
    def sensor(self) -> Sensor:
        """The observer's sensor: the tracked sites with ``observation_noise``."""
        if "sensor" not in self._cache:
            self._cache["sensor"] = Sensor(self.body, self.sites, self.observation_noise)
        return self._cache["sensor"]

    @property
    def motion_noise(self) -> MotionNoise:
        """The motion noise the observer's EKF assumes."""
        u = self.control_noise if self.filter_control_noise is None else self.filter_control_noise
        return MotionNoise(control_std=u, state_std=self.state_noise)

    @property
    def goal_prior_tensor(self) -> torch.Tensor:
        p = np.full(N_TARGETS, 1.0 / N_TARGETS) if self.goal_prior is None else np.asarray(self.goal_prior)
        return torch.as_tensor(p, dtype=torch.float64)

    def hand_start(self) -> np.ndarray:
        """The hand's position at the start pose, (3,)."""
        return self.sensor.observe(torch.as_tensor(self.start)).numpy()[:3]


def _check_movement_time(mt) -> dict:
    """``movement_time`` as ``{"a": float, "b": float, "width": float}``, or a clear ValueError."""
    if not isinstance(mt, dict):
        raise ValueError(f"scene: movement_time must be null or an object "
                         f'{{"a": s, "b": s/bit, "width": m}}, got {mt!r}')
    keys = {"a", "b", "width"}
    if set(mt) != keys:
        raise ValueError(f"scene: movement_time needs exactly the keys ['a', 'b', 'width'], got {sorted(mt)}")
    out = {}
    for k in ("a", "b", "width"):
        v = mt[k]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v):
            raise ValueError(f"scene: movement_time[{k!r}] must be a finite number, got {v!r}")
        out[k] = float(v)
    if out["b"] < 0:
        raise ValueError(f"scene: movement_time['b'] (seconds per bit) must be >= 0, got {out['b']}")
    if out["width"] <= 0:
        raise ValueError(f"scene: movement_time['width'] (target width, metres) must be > 0, "
                         f"got {out['width']}")
    return out


# --- the generative program -----------------------------------------------------------------------


def reaching_model(scene: ReachingScene, observed):
    """The report's Eq. 1 as a Pyro model: a target, its plan, the EKF score of each observed frame.

    :param observed: (n, 3) observed hand positions (n <= scene.frames; NaN rows: lost).
    """
    goal = pyro.sample("goal", dist.Categorical(logits=scene.goal_prior_tensor.log()))
    plan = ige.plan(scene.body, scene.reach_task(goal))
    track = TrajectoryLikelihood(plan, scene.sensor, scene.motion_noise, frames=scene.frames)
    for t, frame in enumerate(track.steps(observed)):
        with poutine.mask(mask=frame.seen):
            pyro.sample(f"hand_{t}", frame.predictive, obs=frame.y)


def plan_all_targets(scene: ReachingScene):
    """The plans to all 16 targets, one batched ``ige.plan`` call (what enumeration asks for)."""
    return ige.plan(scene.body, scene.reach_task(torch.arange(N_TARGETS)))


def infer_enumerate(scene: ReachingScene, observed) -> torch.Tensor:
    """P(target | frames 0..t) for every observed frame t by ``ppl_ige.inference.enumerate``, (n, 16)."""
    post = enumerate_posterior(reaching_model, scene, observed, max_plate_nesting=0)
    return post.step_probs("goal")


def infer_online(scene: ReachingScene, observed, plans=None) -> torch.Tensor:
    """The same posterior as :func:`infer_enumerate` by the fast path, (n, 16).

    One EKF pass over the 16 plans gives every frame's predictive log-likelihood;
    the posterior after frame t is softmax(log prior + their cumulative sum). Tests hold it
    equal to enumeration of :func:`reaching_model`.
    """
    plans = plan_all_targets(scene) if plans is None else plans
    track = TrajectoryLikelihood(plans, scene.sensor, scene.motion_noise, frames=scene.frames)
    ll = track.log_likelihoods(observed)                              # (16, n)
    return torch.softmax(torch.log(scene.goal_prior_tensor)[:, None] + ll.cumsum(-1), 0).T


# --- synthetic reaches and the experiment --------------------------------------------------------


def synthetic_reach(scene: ReachingScene, goal: int, seed: int, n: int | None = None, plans=None):
    """Noisy reaches as the report makes them: the plan to ``goal`` rolled out closed-loop
    with Gaussian noise on the controls, then seen with Gaussian noise on the hand.

    :returns: observed hand positions (frames, 3), or (n, frames, 3) when ``n`` is given.
    """
    rng = np.random.default_rng(seed)
    plan = ige.plan(scene.body, scene.reach_task(torch.tensor(goal))) if plans is None else plans[goal]
    X = ige.simulate(scene.body, plan, control_noise=scene.control_noise, n=1 if n is None else n,
                     seed=int(rng.integers(2**31)))
    X = np.asarray(X)[..., : scene.frames, :]
    hand = scene.sensor.observe(torch.as_tensor(X)).numpy()
    y = hand + scene.observation_noise * rng.standard_normal(hand.shape)
    return y[0] if n is None else y


def settling_frame(probs, true_target: int) -> int:
    """The first frame from which ``true_target`` stays the MAP to the end; len(probs) if it never does."""
    probs = np.asarray(probs)
    wrong = np.nonzero(probs.argmax(-1) != true_target)[0]
    return 0 if len(wrong) == 0 else int(wrong[-1]) + 1


def run_experiment(scene: ReachingScene, reaches_per_target: int = 5, seed: int = 0,
                   method: str = "enumerate", targets=None,
                   progress: bool = True) -> tuple[pd.DataFrame, dict]:
    """The report's experiment: noisy reaches to each target, inferred frame by frame.

    :returns: a DataFrame (one row per trial: target, row, col, side, seed, settling frame,
        final P(true), final MAP correct) and the per-trial posteriors {(target, rep): (n, 16)}.
    """
    import pandas as pd

    if method not in ("enumerate", "online"):
        raise ValueError(f"run_experiment: method must be 'enumerate' or 'online', got {method!r}")
    targets = range(N_TARGETS) if targets is None else targets
    rows, posteriors = [], {}
    with ige.handlers.cache():
        plans = plan_all_targets(scene)
        trials = [(g, r) for g in targets for r in range(reaches_per_target)]
        for g, r in tqdm(trials, desc="reaches", disable=not progress):
            trial_seed = seed * 100003 + g * 101 + r
            y = synthetic_reach(scene, g, trial_seed, plans=plans)
            probs = infer_enumerate(scene, y) if method == "enumerate" else infer_online(scene, y, plans)
            probs = probs.numpy()
            posteriors[(g, r)] = probs
            row, col = target_row_col(g)
            rows.append(dict(target=g, report_number=report_number(g), row=row, col=col,
                             side="left" if col < 2 else "right", rep=r, seed=trial_seed,
                             settling_frame=settling_frame(probs, g), final_p_true=float(probs[-1, g]),
                             final_correct=bool(probs[-1].argmax() == g)))
    return pd.DataFrame(rows), posteriors


def anova_row_side(trials: pd.DataFrame) -> pd.DataFrame:
    """Two-way ANOVA (type II, main effects) of the settling frame on row and side (statsmodels)."""
    import statsmodels.api as sm
    from statsmodels.formula.api import ols

    fit = ols("settling_frame ~ C(row) + C(side)", data=trials).fit()
    return sm.stats.anova_lm(fit, typ=2)


@functools.lru_cache(maxsize=1)
def default_scene() -> ReachingScene:
    """The built-in scene, loaded once."""
    return ReachingScene.default()


def observations_from(observed, frames: int) -> tuple[torch.Tensor, torch.Tensor]:
    """Validate observed hand positions against a scene's frame count: (y, seen)."""
    y, seen = as_observations(observed, 3)
    if y.shape[0] > frames:
        raise ValueError(f"{y.shape[0]} observed frames, more than the scene's {frames}")
    if not bool(seen.any()):
        raise ValueError("no usable frame: every observed frame is lost")
    return y, seen
