"""Which planner plans for a body when the caller names none.

The choice lives here, in the planning layer, so that the bodies below it never import a
planner (docs/architecture.md, Layers): a body may name its own planner (its
``default_planner``: a MuJoCo :class:`~ppl_ige.physics.world.Body` built with ``planner=...``,
or a model's world such as the food carts', whose exact planner is its own), and a MuJoCo body
that names none is planned by iLQG (Tassa, Erez & Todorov 2012), the engine's planner for
continuous bodies. :func:`ppl_ige.primitives.plan` calls :func:`planner_for` when its caller
passes no ``planner``.
"""

from __future__ import annotations

from .ilqg import ILQG

__all__ = ["planner_for"]


def planner_for(body):
    """The planner ``ige.plan(body, task)`` uses when the caller names none.

    :param body: a body of the engine (:class:`ppl_ige.protocols.Body`).
    :returns: the body's own ``default_planner`` when it names one; else ``ILQG()`` for a body
        iLQG can plan (one with ``linearize`` and ``rollout``: any MuJoCo body).
    :raises TypeError: a body that names no planner and that iLQG cannot plan (the message says
        to pass ``planner=...``).
    """
    own = getattr(body, "default_planner", None)
    if own is not None:
        return own
    if callable(getattr(body, "linearize", None)) and callable(getattr(body, "rollout", None)):
        return ILQG()
    raise TypeError(f"plan: {type(body).__name__} names no default_planner and is not a MuJoCo body iLQG can "
                    "plan; pass planner=... explicitly")
