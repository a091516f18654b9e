"""The reaching scene: a seated adult's left arm over a table with a 4x4 grid of targets (report Figs. 1-5).

A scene is data (the report measures it with a Kinect: table height, target positions, the
actor's size), loadable from JSON, and a :class:`~ppl_ige.protocols.GoalScene` of the
goal-inference program :func:`ppl_ige.goals.goal_model`: its goals are the 16 targets, its
body the MuJoCo arm, its sensor the tracked hand.

Target numbering: index = row * 4 + col, 0-based; row 0 is nearest the body, column 0 on
the left hand's side (columns 0-1 are the "left" side of the report's ANOVA). The report
numbers its targets 1..16 down each column (1-based), so its number is ``col * 4 + row +
1``: its targets 5 and 8 (rows 1 and 4 of column 2) are our indices 1 and 13.

Frames: frame t observes the plan's state x_t, t = 0 .. frames-1, so a scene with 120
frames plans a horizon of 119 steps of ``dt`` seconds from the start pose.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
import torch

from ppl_ige.distributions import MotionNoise, Sensor
from ppl_ige.goals import DiscreteGoals
from ppl_ige.models.common.scene_files import JsonScene, checked_frames
from ppl_ige.models.reaching.scene_schema import REACHING_SCENE_SCHEMA
from ppl_ige.physics.arm import ArmDescription, build_arm
from ppl_ige.planning.tasks import ReachTask

__all__ = ["ReachingScene", "target_index", "target_row_col", "report_number", "N_ROWS", "N_COLS",
           "N_TARGETS"]


N_ROWS = N_COLS = 4
N_TARGETS = N_ROWS * N_COLS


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
class ReachingScene(DiscreteGoals, JsonScene):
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
    schema: ClassVar[dict] = REACHING_SCENE_SCHEMA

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
        self.frames = checked_frames(self.frames)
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
        problems = self.physical_problems()
        if problems:
            raise ValueError("scene: " + "; ".join(problems))

    def physical_problems(self) -> list[str]:
        """What makes the scene physically impossible, one reason each (empty if nothing):

        - a table top at or below the floor;
        - targets inside the table (below its top, over its footprint);
        - a start pose outside the joints' ranges;
        - a start pose that puts an arm segment more than 5 mm into the table (MuJoCo's
          ``mj_geomDistance`` between each arm capsule and the table box at the start pose;
          contacts are disabled in the simulation, so nothing else would notice).
        """
        import mujoco

        out = []
        if not self.table_height > 0:
            out.append(f"the table top must be above the floor (table_height > 0), got "
                       f"{self.table_height:g} m")
            return out
        m = self.body.model
        d = mujoco.MjData(m)
        table = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "table")
        lo = m.geom_pos[table] - m.geom_size[table]
        hi = m.geom_pos[table] + m.geom_size[table]
        inside = ((self.targets[:, :2] >= lo[:2]) & (self.targets[:, :2] <= hi[:2])).all(1)
        below = np.flatnonzero(inside & (self.targets[:, 2] < self.table_height - 1e-6))
        if len(below):
            out.append(f"targets {below.tolist()} lie inside the table (below its top at "
                       f"{self.table_height:g} m)")
        ranges = np.asarray(self.arm.joint_ranges)
        q = np.asarray(self.start_pose)
        off = np.flatnonzero((q < ranges[:, 0] - 1e-9) | (q > ranges[:, 1] + 1e-9))
        if len(off):
            out.append(f"start_pose joints {off.tolist()} lie outside their ranges {ranges[off].tolist()}")
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        arm_geoms = [g for g in range(m.ngeom) if m.geom_bodyid[g] != 0]
        depth = min(mujoco.mj_geomDistance(m, d, g, table, 0.1, None) for g in arm_geoms)
        if depth < -0.005:
            out.append(f"the start pose puts the arm {-100 * depth:.1f} cm into the table")
        return out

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
        d = cls.checked_fields(d, required=("table_height", "targets", "arm", "start_pose"))
        try:
            d["arm"] = ArmDescription.from_dict(d["arm"])
        except (TypeError, KeyError, ValueError, AttributeError) as e:
            raise ValueError(f"scene: bad arm description: {e}") from None
        try:
            return cls(**d)
        except TypeError as e:
            raise ValueError(f"scene: a value has the wrong type ({e})") from None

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

    goal_name: ClassVar[str] = "goal"
    goal_noun: ClassVar[str] = "target"
    miss_tolerance: ClassVar[float] = 0.02
    """Metres: a plan that stops farther than this from its target has not reached it (iLQG's
    own tolerance is 1 cm; the built-in scene's plans end within 0.35 cm)."""
    observation_name: ClassVar[str] = "hand"

    def task(self, goal) -> ReachTask:
        """The iLQG task of reaching target(s) ``goal`` (an index tensor of any shape) with the hand.

        With ``movement_time`` the task carries each target's arrival frame (arrive, then hold).
        """
        goal = torch.as_tensor(goal).long()
        if ((goal < 0) | (goal >= N_TARGETS)).any():
            raise ValueError("task: target indices are 0..15")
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
    def control_noise_std(self) -> float:
        """The std of the noise on each control of a reach (the generative ``control_noise``)."""
        return self.control_noise

    @property
    def goal_probs(self) -> torch.Tensor:
        """The prior over the 16 targets, (16,) (uniform without ``goal_prior``)."""
        p = np.full(N_TARGETS, 1.0 / N_TARGETS) if self.goal_prior is None else np.asarray(self.goal_prior)
        return torch.as_tensor(p, dtype=torch.float64)

    def timing_grid(self, n_durations: int = 6, onset_step: int = 2):
        """The grid of movement durations and onsets of the timed model
        (:class:`ppl_ige.goals.timing.TimingGrid`): durations 0.35-1.6 s, onsets every
        ``onset_step`` frames (20 ms) from 0 to 0.6 s, the duration prior log-normal around Fitts'
        law (the scene's ``movement_time`` constants where it has them) for each target's distance
        from the hand's start.

        Why 20 ms onsets: an onset off the grid by δ shifts a reach's phase by δ / D, and a reach
        that looks ahead of its plan looks like a reach to a farther target on the same heading. At
        the old 100 ms step (δ up to 50 ms, 14 % of a 0.35 s reach) fast reaches were read only
        after the hand arrived in up to 11 of 16 (minimum-jerk reaches of 0.35-0.4 s); at 20 ms every
        reach of 0.35-1.2 s settled before arrival on reaches the step was not chosen on
        (``benchmarks/results_timing.md``, "Onset resolution"). The price: 31 onsets instead of 7.
        """
        from ppl_ige.goals.timing import FittsPrior, TimingGrid

        prior = FittsPrior() if self.movement_time is None else FittsPrior(**self.movement_time)
        distance = np.linalg.norm(self.targets - self.hand_start(), axis=-1)
        return TimingGrid.build(distance, self.body.dt, self.horizon, prior, n_durations=n_durations,
                                onset_step=onset_step)

    def timed_task(self, goal) -> ReachTask:
        """The task planned at every duration of the timed model: reach ``goal`` and stop, with
        no arrival frame of its own (the duration is the plan's horizon)."""
        goal = torch.as_tensor(goal).long()
        if ((goal < 0) | (goal >= N_TARGETS)).any():
            raise ValueError("task: target indices are 0..15")
        return ReachTask(self.sites[0], self.targets[goal.numpy()])

    def reachability(self):
        """Which targets the tracked site can reach from the start pose with the joints within
        their ranges (:func:`ppl_ige.physics.reachability.reachability`, bounded inverse
        kinematics): ``distance`` (16,) metres beyond reach and ``reachable`` (16,) bool."""
        from ppl_ige.physics.reachability import reachability

        if "reachability" not in self._cache:
            self._cache["reachability"] = reachability(self.body.model, self.sites[0], self.targets,
                                                       np.asarray(self.start_pose))
        return self._cache["reachability"]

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


