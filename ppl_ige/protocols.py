"""The contracts between the engine's parts, as ``typing.Protocol`` classes.

A new body, task, planner, agent, sensor or goal scene joins the engine by providing the
attributes and methods below; nothing needs to inherit from anything. The primitives of
:mod:`ppl_ige.primitives` call them (``plan`` calls a :class:`Planner` with a :class:`BodyLike`
and a :class:`Task`; ``act``, ``perceive`` and ``update_belief`` call an :class:`Agent`), and
the goal-inference program of :mod:`ppl_ige.goals` runs on any :class:`GoalScene`.
``tests/ppl_ige/test_protocols.py`` holds every shipped implementation to them, and the engine
checks them where a user's object enters (:func:`require`): ``goal_model`` its scene, the
trajectory likelihood its sensor, iLQG its body and task, ``act``/``perceive``/``update_belief``
their agent. The protocols' names end in ``Like`` where a class of the engine is the shipped
implementation (:class:`BodyLike` and ``ppl_ige.physics.Body``, :class:`PlanLike` and
``ppl_ige.planning.Plan``, :class:`SensorLike` and ``ppl_ige.distributions.Sensor``), so no two
public classes share a name.

Words used the same way everywhere (docs/architecture.md, "Frames and horizons"):
*horizon* T is a plan's number of control steps; *frames* are the observed states
x_0 .. x_{frames-1}, so a plan over horizon T spans at most T + 1 frames. A *state* of a
discrete agent is where it is (a cell, a joint state of a game); its *world* is what it
may not know (what a hidden spot holds, where the carts are).
"""

from __future__ import annotations

import typing
from typing import Any, Protocol, runtime_checkable

from .deprecation import renamed_exports

__all__ = ["BodyLike", "Task", "TrajectoryTask", "Planner", "PlanLike", "SensorLike", "Agent", "POMDP",
           "GoalScene", "require"]

# the protocols' old names, for one release, with a warning
__getattr__ = renamed_exports(__name__, {"Body": "BodyLike", "Plan": "PlanLike", "Sensor": "SensorLike"},
                              globals(), "the old name shared a class's")


_SATISFIED: set = set()  # (type, protocol) pairs already checked: isinstance on a Protocol costs ~20 µs


def require(obj, protocol, where: str):
    """``obj`` if it has every attribute of ``protocol``, else a one-line ``TypeError`` naming what it
    lacks (checked once per type of object).

    :param obj: what a user passed.
    :param protocol: one of this module's protocols.
    :param where: who asks (for the message).
    """
    key = (type(obj), protocol)
    if key in _SATISFIED:
        return obj
    if not isinstance(obj, protocol):
        names = getattr(protocol, "__protocol_attrs__", None) or typing._get_protocol_attrs(protocol)
        missing = sorted(n for n in names if not hasattr(obj, n))
        raise TypeError(f"{where}: a {type(obj).__name__} is not a {protocol.__name__} "
                        f"(ppl_ige.protocols): it has no {', '.join(missing)}")
    _SATISFIED.add(key)
    return obj


@runtime_checkable
class BodyLike(Protocol):
    """Something that moves: a MuJoCo model with its start state (:class:`ppl_ige.physics.Body`).

    ``nx``, ``nu``: state and control sizes; ``dt``: seconds per control step; ``horizon``:
    the default planning horizon T; ``start`` (nx,): the state at frame 0; ``default_planner``:
    the planner ``ige.plan`` uses when none is named, or None (the planning layer picks:
    iLQG for a MuJoCo body).
    """

    nx: int
    nu: int
    dt: float
    horizon: int
    start: Any
    default_planner: Any

    def simulate(self, plan, **options):
        """Roll ``plan`` forward: states (..., T+1, nx) (the ``simulate`` primitive)."""

    def cache_key(self):
        """What makes two bodies the same (for ``ige.handlers.cache``)."""


@runtime_checkable
class Task(Protocol):
    """What a planner optimizes for a body; ``batch_shape`` is the shape of a batch of goals."""

    @property
    def batch_shape(self) -> tuple:
        """The batch of goals the task holds (``()`` for one)."""

    def cache_key(self):
        """What makes two tasks the same."""


@runtime_checkable
class TrajectoryTask(Task, Protocol):
    """A task for trajectory optimizers (iLQG, learned local models): a cost and its derivatives.

    ``X`` (N, T+1, nx) states, ``U`` (N, T, nu) controls, ``idx`` (N,) which goals of the
    batch the rows are.
    """

    def validate(self, body) -> None:
        """Raise ``ValueError`` if the task does not fit ``body``."""

    def cost(self, body, X, U, idx):
        """Total costs (N,)."""

    def derivatives(self, body, X, U, idx):
        """``(lx, lu, lxx, luu, lux)`` along the trajectories."""

    def error(self, body, xT, idx):
        """How far each final state (N, nx) is from its goal (N,), in the task's units."""


@runtime_checkable
class Planner(Protocol):
    """``planner(body, task, **options) -> plan``: what ``ige.plan`` runs."""

    def __call__(self, body, task, **options):
        """Plan ``task`` for ``body``."""


@runtime_checkable
class PlanLike(Protocol):
    """A trajectory plan: nominal states ``(*b, T+1, nx)`` and controls ``(*b, T, nu)``, feedback gains
    ``(*b, T, nu, nx)`` and the closed loop's linearization ``A`` ``(*b, T, nx, nx)``, ``B``
    ``(*b, T, nx, nu)``; indexing selects goals of the batch."""

    states: Any
    controls: Any
    gains: Any
    A: Any
    B: Any

    def __getitem__(self, index) -> "PlanLike":
        """The plans of the goals ``index`` selects."""


@runtime_checkable
class SensorLike(Protocol):
    """An observation model ``y = h(x) + m``, ``m ~ N(0, covariance)``, with ``dim`` = len(y)."""

    dim: int
    covariance: Any

    def observe(self, states):
        """``h(x)``: (..., dim) of states (..., nx)."""

    def jacobian(self, states):
        """``dh/dx``: (..., dim, nx)."""


@runtime_checkable
class Agent(Protocol):
    """A discrete agent with beliefs: what ``act``, ``perceive`` and ``update_belief`` call (the
    grid agent :class:`ppl_ige.agents.GridBeliefAgent` of the food trucks and the food carts'
    ``CartAgent``).

    Each method returns a distribution that a model feeds to ``pyro.sample``, and broadcasts
    over leading batch dimensions of ``belief`` and ``world`` (enumerated latents).
    """

    def policy(self, belief, state, world):
        """The distribution of the agent's observable action in ``state`` holding ``belief``,
        in ``world`` (which decides what the action looks like)."""

    def percept_distribution(self, state, world):
        """The distribution of what the agent perceives in ``state`` in ``world``."""

    def belief_transition(self, belief, state, world):
        """The distribution of the agent's next belief, its unseen percept summed out."""


@runtime_checkable
class POMDP(Protocol):
    """A POMDP with a fully observed state, a hidden world fixed for the episode, deterministic
    moves and a percept on arrival (a mixed-observability POMDP, Ong et al. 2010): the one
    interface of the engine's two belief planners. The food trucks' :class:`~ppl_ige.planning.pomdp.GridPOMDP`
    (belief-grid value iteration, leading layout axis ``L``) and the food carts'
    :class:`~ppl_ige.planning.reachable_beliefs.DeterministicPOMDP` (exact value iteration over the
    reachable beliefs) both implement it.

    ``num_states`` S, ``num_actions`` A, ``num_worlds`` W, ``num_percepts`` O; ``next_state``
    ``(..., S, A, W)`` long, the state after action a in state s in world w; ``percept_probs``
    ``(..., S, W, O)``, P(percept o | arriving in s, world w).
    """

    @property
    def num_states(self) -> int: ...

    @property
    def num_actions(self) -> int: ...

    @property
    def num_worlds(self) -> int: ...

    @property
    def num_percepts(self) -> int: ...

    @property
    def next_state(self): ...

    @property
    def percept_probs(self): ...


@runtime_checkable
class GoalScene(Protocol):
    """A scene of the goal-inference program (:func:`ppl_ige.goals.goal_model`).

    ``goal_name``: the goal's site name; ``observation_name``: the prefix of the per-frame
    sites; ``frames``: the frames a plan spans (None: all T+1); ``body``, ``sensor``,
    ``motion_noise`` (the :class:`~ppl_ige.distributions.MotionNoise` the observer's filter
    assumes) and ``control_noise_std`` (the noise on the controls of the behaviour itself,
    for synthetic observations; a std, scalar or (nu,)).
    """

    goal_name: str
    observation_name: str
    frames: int | None
    body: Any
    sensor: Any
    motion_noise: Any
    control_noise_std: Any

    def goal_distribution(self):
        """The prior over goals (a Pyro distribution)."""

    def task(self, goal):
        """The task of reaching ``goal`` (a tensor of any batch shape)."""

    def plan(self, goal):
        """The plan (batch shape of ``goal``) for ``goal``, through ``ige.plan``."""
