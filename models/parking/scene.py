"""The parking lot: which spot is the car heading for? (report Fig. 1c)

The same goal-inference program as reaching (:func:`ppl_ige.goals.goal_model`) with another
body: a car (:mod:`ppl_ige.physics.car`, a MuJoCo kinematic-bicycle-like car with speed and
steering actuators), its own task cost (:class:`~ppl_ige.planning.tasks.ParkTask`), and the
same iLQG, trajectory likelihood and enumeration, unchanged. A :class:`ParkingScene` is a
:class:`~ppl_ige.protocols.GoalScene` whose goals are the free spots.

The lot (a :class:`ParkingScene`, data with JSON load/save): an aisle along +x (its centre
line ``y = aisle_y``), free spots in a row on each side (nose-in: a spot's heading points
from the aisle into the spot), the car entering the aisle at its start. Drivers keep to the
aisle until they turn into their spot (the rows are lined with parked cars), so a path fits
every spot further down the aisle until the car slows and turns in; the posterior over
spots starts spread over them and resolves where the path stops fitting the others.

Spots are numbered from 0 in the scene's order (the default lot: 0-2 the left row, near to
far; 3-5 the right row, near to far). Frame t observes the plan's state x_t,
t = 0 .. frames-1.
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
from ppl_ige.models.parking.scene_schema import PARKING_SCENE_SCHEMA
from ppl_ige.physics.car import CAR_SITES, CarDescription, build_car
from ppl_ige.planning.ilqg import ILQG
from ppl_ige.planning.tasks import ParkingCosts, ParkTask

__all__ = ["ParkingScene"]


@dataclass
class ParkingScene(DiscreteGoals, JsonScene):
    """A parking lot: data that defines the model.

    :param spots: ``(K, 3)`` free spots ``[x, y, heading]`` (centre, metres; the heading
        (rad) a car parked nose-in faces), numbered from 0 in this order.
    :param car_start: ``[x, y, heading, speed]`` of the car at frame 0 (it enters the aisle
        rolling at ``speed`` m/s, wheels straight).
    :param aisle_y: y of the aisle's centre line; ``aisle_half_width``: half its width (m);
        ``aisle_x``: ``[x_min, x_max]`` of the drawn lot.
    :param spot_size: ``[width, depth]`` of a spot (m), for drawing.
    :param car: the car's dimensions and actuators (:class:`~ppl_ige.physics.car.CarDescription`).
    :param costs: :class:`ParkingCosts`.
    :param frames: observed frames (frame t sees x_t; plans have ``frames - 1`` steps of
        ``car.timestep`` seconds).
    :param observation_noise: std of the sensor's noise on each coordinate of a tracked
        point (m); default 0.15 (an overhead camera tracking a car).
    :param control_noise: std of the noise on the ``[speed, steer]`` controls of a synthetic
        drive (m/s, rad); the filter assumes the same unless ``filter_control_noise`` says
        otherwise.
    :param state_noise: std of additive noise on each state coordinate per step (default 0).
    :param spot_prior: ``(K,)`` prior over spots (None: uniform).
    :param sites: tracked points (default the car's centre and front bumper).
    """

    builtin: ClassVar[str] = "parking_default.json"
    schema: ClassVar[dict] = PARKING_SCENE_SCHEMA

    spots: np.ndarray
    car_start: tuple
    aisle_y: float = 0.0
    aisle_half_width: float = 3.5
    aisle_x: tuple = (-12.0, 18.0)
    spot_size: tuple = (2.7, 5.0)
    car: CarDescription = CarDescription()
    costs: ParkingCosts = ParkingCosts()
    frames: int = 80
    observation_noise: float = 0.15
    control_noise: tuple = (0.3, 0.05)
    state_noise: float = 0.0
    filter_control_noise: tuple | None = None
    spot_prior: tuple | None = None
    sites: tuple = CAR_SITES
    name: str = "parking"
    _cache: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self):
        self.spots = np.asarray(self.spots, dtype=np.float64)
        s = self.spots
        if s.ndim != 2 or s.shape[1] != 3 or len(s) < 2 or not np.isfinite(s).all():
            raise ValueError(f"scene: spots must be >= 2 finite [x, y, heading] rows, got shape {s.shape}")
        start = np.asarray(self.car_start, dtype=np.float64)
        if start.shape != (4,) or not np.isfinite(start).all():
            raise ValueError("scene: car_start must be 4 finite numbers [x, y, heading, speed]")
        self.car_start = tuple(float(v) for v in start)
        self.aisle_x = tuple(float(v) for v in self.aisle_x)
        self.spot_size = tuple(float(v) for v in self.spot_size)
        if len(self.aisle_x) != 2 or not self.aisle_x[0] < self.aisle_x[1]:
            raise ValueError("scene: aisle_x must be [x_min, x_max] with x_min < x_max")
        if len(self.spot_size) != 2 or min(self.spot_size) <= 0:
            raise ValueError("scene: spot_size must be [width, depth] > 0")
        h = self.aisle_half_width
        if not (np.isfinite(h) and h > 0 and np.isfinite(self.aisle_y)):
            raise ValueError("scene: aisle_half_width must be > 0 and aisle_y finite")
        self.frames = checked_frames(self.frames)
        self.control_noise = self._noise_pair(self.control_noise, "control_noise")
        if self.filter_control_noise is not None:
            self.filter_control_noise = self._noise_pair(self.filter_control_noise, "filter_control_noise")
        for k in ("observation_noise", "state_noise"):
            v = getattr(self, k)
            if not (isinstance(v, (int, float)) and np.isfinite(v) and v >= 0):
                raise ValueError(f"scene: {k} must be finite and >= 0, got {v}")
        if self.observation_noise <= 0:
            raise ValueError("scene: observation_noise must be > 0")
        if self.spot_prior is not None:
            p = np.asarray(self.spot_prior, dtype=np.float64)
            if p.shape != (self.n_spots,) or (p < 0).any() or not np.isclose(p.sum(), 1.0):
                raise ValueError(f"scene: spot_prior must be {self.n_spots} numbers >= 0 summing to 1")
            self.spot_prior = tuple(float(v) for v in p)
        self.sites = tuple(self.sites)
        unknown = [s for s in self.sites if s not in CAR_SITES]
        if unknown or not self.sites:
            raise ValueError(f"scene: sites must be among {list(CAR_SITES)}, got {list(self.sites)}")

    @staticmethod
    def _noise_pair(v, what):
        v = np.asarray(v, dtype=np.float64).reshape(-1)
        if v.shape != (2,) or not np.isfinite(v).all() or (v < 0).any():
            raise ValueError(f"scene: {what} must be [speed std, steer std], finite and >= 0")
        return tuple(float(x) for x in v)

    @property
    def n_spots(self) -> int:
        return len(self.spots)

    # --- construction and files ---------------------------------------------------------------

    def to_dict(self) -> dict:
        d = {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.init}
        d["spots"] = self.spots.tolist()
        d["car"] = self.car.to_dict()
        d["costs"] = self.costs.to_dict()
        for k in ("car_start", "aisle_x", "spot_size", "control_noise", "sites"):
            d[k] = list(d[k])
        for k in ("filter_control_noise", "spot_prior"):
            d[k] = None if d[k] is None else list(d[k])
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "ParkingScene":
        d = cls.checked_fields(d, required=("spots", "car_start"))
        try:
            if "car" in d:
                d["car"] = CarDescription.from_dict(d["car"])
            if "costs" in d:
                d["costs"] = ParkingCosts.from_dict(d["costs"])
            return cls(**d)
        except (TypeError, KeyError, AttributeError) as e:
            raise ValueError(f"scene: malformed entry: {e}") from None

    # --- the model's ingredients --------------------------------------------------------------

    @property
    def start(self) -> np.ndarray:
        """The start state ``x_0 = [x, y, heading, 0, v cos θ, v sin θ, 0, 0]``."""
        x, y, th, v = self.car_start
        return np.array([x, y, th, 0.0, v * np.cos(th), v * np.sin(th), 0.0, 0.0])

    @property
    def body(self):
        """The MuJoCo car, starting at ``car_start`` (built once per scene)."""
        if "body" not in self._cache:
            self._cache["body"] = build_car(self.car, start=self.start, horizon=self.horizon,
                                            planner=ILQG(tol_fun=1e-3))
        return self._cache["body"]

    @property
    def horizon(self) -> int:
        """Plan steps: frames - 1."""
        return self.frames - 1

    @property
    def cruise_controls(self) -> np.ndarray:
        """Initial controls for iLQG, ``(frames - 1, nu)``: roll on at the start speed, wheels straight."""
        u = np.zeros((self.horizon, self.body.nu))
        u[:, 0] = self.car_start[3]
        return u

    goal_name: ClassVar[str] = "spot"
    goal_noun: ClassVar[str] = "spot"
    miss_tolerance: ClassVar[float] = 0.5
    """Metres: a plan whose car stops farther than this from the spot's centre has not parked
    there (the built-in lot's plans stop within 5 mm; a spot is 2.7 m wide)."""
    observation_name: ClassVar[str] = "car"

    @property
    def plan_options(self) -> dict:
        """iLQG starts from the cruise controls (``ige.plan``'s ``warm_start``)."""
        return {"warm_start": self.cruise_controls}

    def task(self, spot) -> ParkTask:
        """The iLQG task of parking in spot(s) ``spot`` (an index tensor of any shape)."""
        spot = torch.as_tensor(spot).long()
        if ((spot < 0) | (spot >= self.n_spots)).any():
            raise ValueError(f"task: spot indices are 0..{self.n_spots - 1}")
        return ParkTask(self.spots[spot.numpy()], self.aisle_y, self.costs)

    @property
    def sensor(self) -> Sensor:
        """The observer's sensor: the tracked points with ``observation_noise``."""
        if "sensor" not in self._cache:
            self._cache["sensor"] = Sensor(self.body, self.sites, self.observation_noise)
        return self._cache["sensor"]

    def control_std(self, filtering: bool = False) -> tuple:
        """Per-actuator control noise std ``(speed, steer, 0, 0)`` (the tyres' controls are inert)."""
        pair = self.control_noise
        if filtering and self.filter_control_noise is not None:
            pair = self.filter_control_noise
        return pair + (0.0,) * (self.body.nu - 2)

    @property
    def motion_noise(self) -> MotionNoise:
        """The motion noise the observer's EKF assumes."""
        return MotionNoise(control_std=self.control_std(filtering=True), state_std=self.state_noise)

    @property
    def control_noise_std(self) -> np.ndarray:
        """The std of the noise on each control of a drive, (nu,)."""
        return np.asarray(self.control_std())

    @property
    def goal_probs(self) -> torch.Tensor:
        """The prior over spots, (K,) (uniform without ``spot_prior``)."""
        K = self.n_spots
        p = np.full(K, 1.0 / K) if self.spot_prior is None else np.asarray(self.spot_prior)
        return torch.as_tensor(p, dtype=torch.float64)

    def timing_grid(self, n_durations: int = 6):
        """The durations of the timed model (:class:`ppl_ige.goals.timing.TimingGrid`): a drive
        may take 0.6 to 1.6 times the scene's own horizon, log-normal around it (σ = 0.3). The car
        rolls in at speed, so there is no rest before it and the only onset is frame 0."""
        from ppl_ige.goals.timing import FittsPrior, TimingGrid

        T = self.horizon * self.body.dt
        prior = FittsPrior(a=T, b=0.0, width=1.0, log_std=0.3)
        return TimingGrid.build(np.ones(self.n_spots), self.body.dt, self.horizon, prior,
                                min_duration_s=0.6 * T, max_duration_s=1.6 * T, n_durations=n_durations,
                                max_onset_s=0.0)

    def car_start_position(self) -> np.ndarray:
        """The tracked centre's position at frame 0, (3,)."""
        return np.array([self.car_start[0], self.car_start[1], 0.0])
