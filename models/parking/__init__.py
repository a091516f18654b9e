"""Goal inference from driving: which parking spot is the car heading for? (report Fig. 1c)

:class:`ParkingScene` is a :class:`~ppl_ige.protocols.GoalScene` of the one goal-inference
program, :func:`ppl_ige.goals.goal_model`: the reaching program with a car for a body.
"""

from ppl_ige.lazy import lazy_exports

__all__ = ["ParkingScene", "ParkingCosts", "ParkTask"]

__getattr__, __dir__ = lazy_exports(__name__, {"ParkingScene": ".scene", "ParkingCosts": ".scene",
                                               "ParkTask": ".scene"})
