"""Distributions over behaviour: trajectory likelihoods (an EKF over a plan)."""

from .filter import TrajectoryFilter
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
    "Precomputation",
    "precompute",
    "precomputation_key",
]
