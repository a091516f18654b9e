"""A person reaching for items at a table, as a recording shows it: the goal-inference scene.

:class:`PersonScene` is a :class:`~ppl_ige.protocols.GoalScene` of the timed goal model
(:mod:`ppl_ige.goals.timing`) whose body is the hand-space point mass of
:mod:`ppl_ige.physics.point_hand` (Todorov 2005), placed from the recording itself:

- **the start** is where the recording's hand rests first (:meth:`PersonScene.placed`: the
  mean of its first seen frames, at most three, among the first five);
- **the goals** are the items (a CSV ``x,y,z``, optionally with a ``name`` column), in the
  recording's own frame and units;
- **units and frame rate** are the scene's (``units``: ``m``, ``cm`` or ``mm``, converted to
  metres on reading; ``rate_hz``: one control step a frame);
- **up** is the table's normal, estimated from the items (:func:`table_normal`: the plane
  through them, oriented toward the camera at the frame's origin) or given; the recording's
  axes are a camera's, so no axis is assumed to be up. The point mass has no gravity (the arm
  holds the hand), so ``up`` is used for figures (the table seen from above) and for
  ``path_bend`` only.

The timed model's grid (:meth:`PersonScene.timing_grid`): durations geometrically spaced from
``durations_s[0]`` to ``durations_s[1]``, onsets every 0.1 s up to ``max_onset_s``, and the
duration prior log-normal around Fitts' law (``fitts``: a, b, width, log_std), the quantities
``ppl-ige fit reach`` fits.

**Curved paths.** A person's hand does not travel the straight line to an item: it lifts off
the table and swings out first. With ``path_offset`` set (``fit reach`` estimates it from the
demonstrations, :mod:`.person_path`) every item's plan passes, half way through the movement,
at that offset from its straight line (:class:`~ppl_ige.planning.tasks.via.ViaOffsetReachTask`,
a via-point after Flash & Hogan 1985); ``None`` plans straight reaches. ``path_bend`` gives
the via-point in each reach's own frame instead, as shares of its length above its line (toward
``up``) and to its side (``ĝ × û``, the reach's direction crossed with up), so that reaches to
items in every direction and at every distance curve alike, the same shape scaled (the default
of ``fit reach``; one of the two is set, never both). A scene file is the
JSON of :meth:`PersonScene.to_dict` with a ``"person"`` key (the hand's mechanics).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
import torch

from ppl_ige.distributions import MotionNoise, Sensor
from ppl_ige.goals import DiscreteGoals
from ppl_ige.models.common.scene_files import JsonScene
from ppl_ige.physics.point_hand import PointHandDescription, build_point_hand
from ppl_ige.planning.tasks import ReachTask, ViaOffsetReachTask

from .person_schema import PERSON_SCENE_SCHEMA

__all__ = ["PersonScene", "UNITS", "table_normal", "is_person_scene", "MAX_PERSON_FRAMES"]

UNITS = {"m": 1.0, "cm": 0.01, "mm": 0.001}
"""Metres per unit of a recording."""
MAX_PERSON_FRAMES = 300
"""The most frames a person's recording may have (5 s at 60 Hz, 30 s at 10 Hz)."""
RATE_RANGE_HZ = (10.0, 60.0)
"""Frame rates of the recordings the scene reads (a Kinect's 15-30 Hz, motion capture's 60 Hz)."""
START_FRAMES = 3
"""The start is the mean of this many first seen frames (among the first five)."""


def is_person_scene(d: dict) -> bool:
    """Whether a scene file's JSON object is a person's scene (its ``"person"`` key)."""
    return isinstance(d, dict) and "person" in d


def table_normal(points, toward=(0.0, 0.0, 0.0)) -> np.ndarray:
    """The unit normal of the plane through ``points`` (least squares: the right singular vector
    of the centred points with the smallest singular value), pointing toward ``toward`` (the
    camera, at the recording frame's origin).

    :param points: (K, 3) the items, K >= 3.
    :raises ValueError: fewer than 3 points, or points on a line (no plane).
    """
    p = np.asarray(points, dtype=float)
    if p.ndim != 2 or p.shape[1] != 3 or len(p) < 3:
        raise ValueError("up: estimating the table's plane needs at least 3 items; give --up")
    c = p - p.mean(0)
    _, s, vt = np.linalg.svd(c, full_matrices=False)
    if s[1] < 1e-3 * max(s[0], 1e-12):
        raise ValueError("up: the items lie on a line, so they do not define the table's plane; give --up")
    n = vt[-1]
    if np.dot(np.asarray(toward, dtype=float) - p.mean(0), n) < 0:
        n = -n
    return n / np.linalg.norm(n)


@dataclass
class PersonScene(DiscreteGoals, JsonScene):
    """A person's reaches to K items (module docstring).

    :param targets: (K, 3) the items, metres, in the recording's frame.
    :param rate_hz: the recording's frames per second (10-60).
    :param units: the recordings' units (``m``, ``cm``, ``mm``): :meth:`metres` converts.
    :param up: (3,) the table's unit normal in the recording's frame.
    :param up_source: how ``up`` was found: ``"items"`` (the items' plane) or ``"given"``.
    :param target_names: the items' names, or None.
    :param hand: the point mass's mechanics.
    :param start: (3,) the hand's start, metres; None until :meth:`placed` on a recording.
    :param observation_noise: the sensor's std per coordinate, metres (a Kinect: 1-3 cm).
    :param control_noise: std of the noise on each normalized muscle command (fraction of
        the peak force) that the observer's filter assumes.
    :param effort: the cost's effort weight (``ReachTask.control_weight``) against accuracy
        (``position_weight`` 100): the effort-accuracy trade-off.
    :param fitts: the duration prior ``{"a": s, "b": s/bit, "width": m, "log_std"}``.
    :param durations_s: the shortest and longest durations of the grid, seconds.
    :param n_durations: durations on the grid.
    :param max_onset_s: the latest onset on the grid, seconds.
    :param horizon_s: the fixed-timing lesion's duration, seconds (on the grid).
    :param path_offset: (3,) metres in the recording's frame: where the hand passes, half way,
        off each reach's straight line (module docstring), or None (straight reaches).
    :param path_bend: ``(up, side)``, the via-point as shares of each reach's length in the reach's
        own frame (module docstring; :class:`~ppl_ige.planning.tasks.via.ViaOffsetReachTask`'s
        ``bend``), or None; excludes ``path_offset``.
    :param path_offset_weight: the via-point's weight (scaled as the final position's).
    :param fit: what ``fit reach`` recorded (values, intervals, data), or None.
    :param name: a label.
    """

    targets: np.ndarray
    rate_hz: float
    units: str = "m"
    up: tuple = (0.0, 0.0, 1.0)
    up_source: str = "given"
    target_names: tuple | None = None
    hand: PointHandDescription = field(default_factory=PointHandDescription)
    start: tuple | None = None
    observation_noise: float = 0.02
    control_noise: float = 0.05
    effort: float = 1.0
    fitts: dict = field(default_factory=lambda: {"a": 0.35, "b": 0.12, "width": 0.05, "log_std": 0.5})
    durations_s: tuple = (0.4, 2.0)
    n_durations: int = 7
    max_onset_s: float = 0.8
    horizon_s: float = 1.0
    path_offset: tuple | None = None
    path_bend: tuple | None = None
    path_offset_weight: float = 100.0
    fit: dict | None = None
    name: str = "person"
    _cache: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    schema: ClassVar[dict] = PERSON_SCENE_SCHEMA
    goal_name: ClassVar[str] = "item"
    goal_noun: ClassVar[str] = "item"
    observation_name: ClassVar[str] = "hand"
    miss_tolerance: ClassVar[float] = 0.02
    max_recording_frames: ClassVar[int] = MAX_PERSON_FRAMES
    sites: ClassVar[tuple] = ("hand",)

    def __post_init__(self):
        self.targets = np.asarray(self.targets, dtype=np.float64)
        if self.targets.ndim != 2 or self.targets.shape[1] != 3 or not 1 <= len(self.targets) <= 64:
            raise ValueError(f"scene: targets must be 1..64 rows [x, y, z], got shape {self.targets.shape}")
        if not np.isfinite(self.targets).all():
            raise ValueError("scene: targets must be finite")
        if self.units not in UNITS:
            raise ValueError(f"scene: units must be one of {sorted(UNITS)}, got {self.units!r}")
        r = self.rate_hz
        if (
            isinstance(r, bool)
            or not isinstance(r, (int, float))
            or not RATE_RANGE_HZ[0] <= r <= RATE_RANGE_HZ[1]
        ):
            raise ValueError(
                f"scene: rate_hz must be {RATE_RANGE_HZ[0]:g}-{RATE_RANGE_HZ[1]:g} frames a second, got {r!r}"
            )
        self.rate_hz = float(r)
        up = np.asarray(self.up, dtype=float).reshape(-1)
        if up.shape != (3,) or not np.isfinite(up).all() or np.linalg.norm(up) < 1e-9:
            raise ValueError(f"scene: up must be a non-zero [x, y, z], got {self.up!r}")
        self.up = tuple(float(v) for v in up / np.linalg.norm(up))
        if self.target_names is not None:
            self.target_names = tuple(str(n) for n in self.target_names)
            if len(self.target_names) != len(self.targets):
                raise ValueError(
                    f"scene: {len(self.target_names)} target names for {len(self.targets)} targets"
                )
        if isinstance(self.hand, dict):
            self.hand = PointHandDescription.from_dict(self.hand)
        if self.start is not None:
            s = np.asarray(self.start, dtype=float).reshape(-1)
            if s.shape != (3,) or not np.isfinite(s).all():
                raise ValueError(f"scene: start must be [x, y, z] metres, got {self.start!r}")
            self.start = tuple(float(v) for v in s)
        if self.path_offset is not None:
            o = np.asarray(self.path_offset, dtype=float).reshape(-1)
            if o.shape != (3,) or not np.isfinite(o).all() or np.linalg.norm(o) > 1.0:
                raise ValueError(
                    f"scene: path_offset must be [x, y, z] metres within 1 m, got {self.path_offset!r}"
                )
            self.path_offset = tuple(float(v) for v in o)
        if self.path_bend is not None:
            b = np.asarray(self.path_bend, dtype=float).reshape(-1)
            if b.shape != (2,) or not np.isfinite(b).all() or np.abs(b).max() > 1.0:
                raise ValueError(
                    "scene: path_bend must be [up, side] shares of a reach's length within 1, got "
                    f"{self.path_bend!r}"
                )
            if self.path_offset is not None:
                raise ValueError("scene: path_offset and path_bend exclude each other (the via-point is one "
                                 "of them)")
            self.path_bend = tuple(float(v) for v in b)
        for k in ("observation_noise", "control_noise", "effort", "max_onset_s", "horizon_s",
                  "path_offset_weight"):
            v = getattr(self, k)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v) or v < 0:
                raise ValueError(f"scene: {k} must be a finite number >= 0, got {v!r}")
            setattr(self, k, float(v))
        if not (self.observation_noise > 0 and self.effort > 0 and self.horizon_s > 0):
            raise ValueError("scene: observation_noise, effort and horizon_s must be > 0")
        lo, hi = (float(v) for v in self.durations_s)
        if not 0 < lo < hi <= 10:
            raise ValueError(
                f"scene: durations_s must be [shortest, longest] seconds, 0 < shortest < longest "
                f"<= 10, got {list(self.durations_s)}"
            )
        self.durations_s = (lo, hi)
        if not lo <= self.horizon_s <= hi:
            raise ValueError(
                f"scene: horizon_s {self.horizon_s:g} must lie within durations_s [{lo:g}, {hi:g}]"
            )
        from ppl_ige.goals.timing import FittsPrior

        FittsPrior(**self.fitts)  # checks the keys and values
        self.fitts = {k: float(v) for k, v in self.fitts.items()}

    # --- placing and converting ----------------------------------------------------------------

    @property
    def metres_per_unit(self) -> float:
        return UNITS[self.units]

    def metres(self, recording) -> np.ndarray:
        """A recording (n, 3) in the scene's ``units`` as metres."""
        return np.asarray(recording, dtype=float) * self.metres_per_unit

    def placed(self, observed_m) -> "PersonScene":
        """This scene with its start at the recording's first rest (metres, (n, 3), NaN rows lost)."""
        y = np.asarray(observed_m, dtype=float)
        seen = np.flatnonzero(np.isfinite(y).all(-1))
        first = seen[seen < 5][:START_FRAMES]
        if len(first) == 0:
            raise ValueError("the recording has no seen frame among its first five: the start is unknown")
        return dataclasses.replace(self, start=tuple(y[first].mean(0)))

    # --- files -------------------------------------------------------------------------------------

    def to_dict(self) -> dict:
        d = {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.init}
        d["person"] = {"hand": self.hand.to_dict()}
        del d["hand"]
        d["targets"] = self.targets.tolist()
        for k in ("up", "durations_s", "start", "target_names", "path_offset", "path_bend"):
            d[k] = None if d[k] is None else list(d[k])
        d["fitts"] = dict(self.fitts)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "PersonScene":
        from ppl_ige.descriptions import check_known_keys
        from ppl_ige.validation import check_document

        check_document(d, PERSON_SCENE_SCHEMA, "scene")
        d = dict(d)
        person = d.pop("person")
        check_known_keys(cls, d, "scene")
        try:
            return cls(**d, hand=PointHandDescription.from_dict(person.get("hand", {})))
        except TypeError as e:
            raise ValueError(f"scene: a value has the wrong type ({e})") from None

    # --- the model's ingredients ---------------------------------------------------------------

    @property
    def dt(self) -> float:
        return 1.0 / self.rate_hz

    @property
    def horizon(self) -> int:
        """The fixed-timing lesion's plan steps, ``round(horizon_s * rate)``."""
        return max(1, int(round(self.horizon_s * self.rate_hz)))

    @property
    def frames(self) -> int:
        return self.horizon + 1

    @property
    def body(self):
        """The point-mass hand at :attr:`start` (built once per scene)."""
        if self.start is None:
            raise ValueError("scene: the hand's start is unknown until the scene is placed on a recording")
        if "body" not in self._cache:
            self._cache["body"] = build_point_hand(
                self.hand, self.start, self.rate_hz, self.horizon, name=self.name
            )
        return self._cache["body"]

    @property
    def goal_probs(self) -> torch.Tensor:
        k = len(self.targets)
        return torch.full((k,), 1.0 / k, dtype=torch.float64)

    def _checked(self, goal) -> np.ndarray:
        goal = torch.as_tensor(goal).long()
        if ((goal < 0) | (goal >= len(self.targets))).any():
            raise ValueError(f"task: item indices are 0..{len(self.targets) - 1}")
        return goal.numpy()

    def task(self, goal) -> ReachTask:
        """Reach item(s) ``goal`` with the hand and stop there, effort against accuracy ``effort``;
        through the via-point ``path_offset`` or ``path_bend`` off the straight line when one is set."""
        targets = self.targets[self._checked(goal)]
        if self.path_offset is None and self.path_bend is None:
            return ReachTask("hand", targets, control_weight=self.effort)
        return ViaOffsetReachTask("hand", targets, control_weight=self.effort, offset=self.path_offset,
                                  bend=self.path_bend, up=self.up if self.path_bend is not None else None,
                                  via_weight=self.path_offset_weight)

    @property
    def curved(self) -> bool:
        """Whether the plans pass a via-point (``path_offset`` or ``path_bend`` set)."""
        return self.path_offset is not None or self.path_bend is not None

    def straight(self) -> "PersonScene":
        """This scene with straight plans: the curved-path lesion (every other value kept)."""
        return dataclasses.replace(self, path_offset=None, path_bend=None)

    timed_task = task

    @property
    def sensor(self) -> Sensor:
        if "sensor" not in self._cache:
            self._cache["sensor"] = Sensor(self.body, ("hand",), self.observation_noise)
        return self._cache["sensor"]

    @property
    def motion_noise(self) -> MotionNoise:
        return MotionNoise(control_std=self.control_noise)

    @property
    def control_noise_std(self) -> float:
        return self.control_noise

    def hand_start(self) -> np.ndarray:
        return np.asarray(self.start, dtype=float)

    def timing_grid(self):
        """The timed model's grid (module docstring): durations ``durations_s`` in
        ``n_durations`` geometric steps (the lesion's ``horizon_s`` on it), onsets every 0.1 s
        to ``max_onset_s``, the duration prior log-normal around Fitts' law for each item's
        distance from the start."""
        from ppl_ige.goals.timing import FittsPrior, TimingGrid

        if "grid" not in self._cache:
            distance = np.linalg.norm(self.targets - self.hand_start(), axis=-1)
            self._cache["grid"] = TimingGrid.build(
                distance,
                self.dt,
                self.horizon,
                FittsPrior(**self.fitts),
                min_duration_s=self.durations_s[0],
                max_duration_s=self.durations_s[1],
                n_durations=self.n_durations,
                max_onset_s=self.max_onset_s,
                onset_step=max(1, int(round(0.1 * self.rate_hz))),
            )
        return self._cache["grid"]
