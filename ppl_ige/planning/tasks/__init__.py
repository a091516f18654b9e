"""Tasks: what a planner optimizes for a body (the task protocol of :mod:`ppl_ige.protocols`)."""

from .park import ParkingCosts, ParkTask
from .quadratic import QuadraticTask
from .reach import ReachTask
from .via import ViaOffsetReachTask

__all__ = ["ReachTask", "ViaOffsetReachTask", "ParkTask", "ParkingCosts", "QuadraticTask"]
