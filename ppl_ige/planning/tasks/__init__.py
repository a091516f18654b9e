"""Tasks: what a planner optimizes for a body, batched over goals.

The task protocol that :class:`~ppl_ige.planning.ilqg.ILQG` plans against (any object with
these methods is a task; ``idx`` are indices into the task's flattened batch, so one
call can score any subset of goals):

``batch_shape``
    the goals' leading batch shape.
``validate(body)``
    raise ``ValueError`` if the task does not fit the body.
``cost(body, X, U, idx) -> (N,)``
    total cost of trajectories ``X (N, T+1, nx)``, ``U (N, T, nu)``.
``derivatives(body, X, U, idx) -> (lx, lu, lxx, luu, lux)``
    ``(N, T+1, ndx)``, ``(N, T, nu)``, ``(N, T+1, ndx, ndx)``, ``(N, T, nu, nu)``,
    ``(N, T, nu, ndx)``, in the tangent space of the state (``ndx = 2 nv + na``,
    :mod:`ppl_ige.physics.tangent`); index ``T`` of the state terms is the terminal cost.
``error(body, x_T, idx) -> (N,)``
    distance from the goal at the final state (metres).
``tolerance`` (optional attribute) and ``reinforced(factors) -> task``
    a goal counts as reached when its ``error`` is at most ``tolerance``; the planner
    multiplies the final-state weights of goals that fall short by ``factors`` (one per
    flat goal) and plans them again (:class:`~ppl_ige.planning.ilqg.ILQG`).
``out_of_reach(body, x0, idx) -> (N,)`` (optional)
    how far each goal lies beyond what the body can reach at all (0 when within reach).
``goal_points(idx) -> (N, d)``
    where the goals are, for choosing the nearest planned goal as a warm start.
``cache_key()``
    for :func:`ppl_ige.handlers.cache`.
``gauss_newton`` (optional attribute)
    True when every cost Hessian is positive semi-definite and ``l_uu`` positive
    definite, so the backward pass may skip its positive-definiteness check.
"""

from .park import ParkingCosts, ParkTask
from .quadratic import QuadraticTask
from .reach import ReachTask
from .via import ViaOffsetReachTask

__all__ = ["ReachTask", "ViaOffsetReachTask", "ParkTask", "ParkingCosts", "QuadraticTask"]
