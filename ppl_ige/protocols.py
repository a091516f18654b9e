"""The contracts between the engine's parts, as ``typing.Protocol`` classes.

A new body, task, planner, agent, sensor or goal scene joins the engine by providing the
attributes and methods below; nothing needs to inherit from anything. The primitives of
:mod:`ppl_ige.primitives` call them (``plan`` calls a :class:`Planner` with a :class:`Body`
and a :class:`Task`; ``act``, ``perceive`` and ``update_belief`` call an :class:`Agent`), and
the goal-inference program of :mod:`ppl_ige.goals` runs on any :class:`GoalScene`.
``tests/ppl_ige/test_protocols.py`` holds every shipped implementation to them.

Words used the same way everywhere (docs/architecture.md, "Frames and horizons"):
*horizon* T is a plan's number of control steps; *frames* are the observed states
x_0 .. x_{frames-1}, so a plan over horizon T spans at most T + 1 frames. A *state* of a
discrete agent is where it is (a cell, a joint state of a game); its *world* is what it
may not know (what a hidden spot holds, where the carts are).
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

__all__ = ["Body", "Task", "TrajectoryTask", "Planner", "Plan", "Sensor", "Agent", "GoalScene"]


@runtime_checkable
class Body(Protocol):
    """Something that moves: a MuJoCo model with its start state (:class:`ppl_ige.physics.Body`).

    ``nx``, ``nu``: state and control sizes; ``dt``: seconds per control step; ``horizon``:
    the default planning horizon T; ``start`` (nx,): the state at frame 0.
    """

    nx: int
    nu: int
    dt: float
    horizon: int
    start: Any

    @property
    def default_planner(self) -> "Planner":
        """The planner ``ige.plan`` uses when none is named."""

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
class Plan(Protocol):
    """A trajectory plan: nominal states ``(*b, T+1, nx)`` and controls ``(*b, T, nu)``, feedback gains
    ``(*b, T, nu, nx)`` and the closed loop's linearization ``A`` ``(*b, T, nx, nx)``, ``B``
    ``(*b, T, nx, nu)``; indexing selects goals of the batch."""

    states: Any
    controls: Any
    gains: Any
    A: Any
    B: Any

    def __getitem__(self, index) -> "Plan":
        """The plans of the goals ``index`` selects."""


@runtime_checkable
class Sensor(Protocol):
    """An observation model ``y = h(x) + m``, ``m ~ N(0, covariance)``, with ``dim`` = len(y)."""

    dim: int
    covariance: Any

    def observe(self, states):
        """``h(x)``: (..., dim) of states (..., nx)."""

    def jacobian(self, states):
        """``dh/dx``: (..., dim, nx)."""


@runtime_checkable
class Agent(Protocol):
    """A discrete agent with beliefs: what ``act``, ``perceive`` and ``update_belief`` call.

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
