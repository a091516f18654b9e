"""The engine's effectful operations.

Each primitive is a Pyro effectful function (``pyro.poutine.runtime.effectful``): with no
handler active it simply runs its default implementation; under a handler it sends a
message of its own ``type`` ("plan", "simulate", "act", "perceive", "update_belief")
through Pyro's handler stack, exactly as ``pyro.sample`` sends a "sample" message. Handlers
in :mod:`ppl_ige.handlers` memoize (``cache``), swap (``replace``) or keep (``record``) these
messages.

The default implementations delegate to the objects they are given, so a new body or
agent joins the engine by providing the method named below:

=================  =================================================  ===========================
primitive          default implementation                             returns
=================  =================================================  ===========================
``plan``           ``(planner or planner_for(body))(body, task)``     a plan (e.g. ``ilqg.Plan``)
``simulate``       ``body.simulate(plan, **options)``                 states, shape (..., T+1, nx)
``act``            ``agent.policy(belief, state, world)``             a distribution over actions
``perceive``       ``agent.percept_distribution(state, world)``       a distribution over percepts
``update_belief``  ``agent.belief_transition(belief, state, world)``  a distribution over beliefs
=================  =================================================  ===========================

The objects' side of each row is a ``typing.Protocol`` in :mod:`ppl_ige.protocols` (the agent's is
checked where it enters, once per type). Every effectful primitive, these five and the EKF's
``ekf_precomputation``, is a row of :mod:`ppl_ige.primitive_table`; ``PRIMITIVE_TYPES`` here is
that table's, kept for the code that imports it from this module.

Batching rule (docs/architecture.md): under parallel enumeration a latent carries extra dimensions on
the left; every primitive broadcasts over leading batch dimensions of its tensor arguments
and returns results with that batch shape. An implementation backed by MuJoCo loops or
threads over the batch itself.

``effectful`` reserves the keywords ``name``, ``infer`` and ``obs`` of a primitive's call.
"""

from __future__ import annotations

from pyro.poutine.runtime import effectful

from .primitive_table import AGENT_PRIMITIVES, PRIMITIVE_TYPES
from .protocols import Agent, require

__all__ = [*AGENT_PRIMITIVES, "PRIMITIVE_TYPES"]


def _plan(body, task, planner=None, **options):
    """Plan ``task`` for ``body`` with ``planner`` (default: :func:`ppl_ige.planning.planner_for`,
    the body's own ``default_planner`` or iLQG)."""
    if planner is None:
        from .planning.default import planner_for

        planner = planner_for(body)
    return planner(body, task, **options)


def _simulate(body, plan, **options):
    """Roll ``plan`` forward on ``body`` (closed loop where the plan has feedback gains)."""
    return body.simulate(plan, **options)


def _act(agent, belief, state, world, **options):
    """The distribution of the agent's observable action in ``state`` holding ``belief``, in
    ``world`` (which decides what an action looks like: a move into a wall looks like staying)."""
    require(agent, Agent, "act")
    return agent.policy(belief, state, world, **options)


def _perceive(agent, state, world, **options):
    """The distribution of what the agent perceives in ``state`` in ``world``."""
    require(agent, Agent, "perceive")
    return agent.percept_distribution(state, world, **options)


def _update_belief(agent, belief, state, world, **options):
    """The distribution of the agent's next belief, its unseen percept summed out."""
    require(agent, Agent, "update_belief")
    return agent.belief_transition(belief, state, world, **options)


plan = effectful(_plan, type="plan")
simulate = effectful(_simulate, type="simulate")
act = effectful(_act, type="act")
perceive = effectful(_perceive, type="perceive")
update_belief = effectful(_update_belief, type="update_belief")

