"""Distributions over behaviour: trajectory likelihoods (an EKF over a plan)."""

from .filter import TrajectoryFilter
from .filtered import filtered_states
from .precompute import Precomputation, precomputation_key, precompute
from .sensors import LinearSensor, MotionNoise, Sensor, as_observations
from .trajectory import Frame, TrajectoryLikelihood

__all__ = [
    "Frame",
    "LinearSensor",
    "MotionNoise",
    "Sensor",
    "TrajectoryFilter",
    "TrajectoryLikelihood",
    "as_observations",
    "filtered_states",
    "Precomputation",
    "precompute",
    "precomputation_key",
]
