"""A body: a compiled MuJoCo model with stepping, batched rollouts and linearizations.

A :class:`Body` is constant (it holds an ``MjModel`` and fixed settings); everything a
computation scribbles on lives in its :class:`~ppl_ige.physics.workspace.Workspace`, so
one body can be shared across threads and plans (docs/architecture.md, State). Its
methods come from one module per concept: :mod:`~ppl_ige.physics.simulation` (``step``,
``rollout``, ``closed_loop``, ``simulate``), :mod:`~ppl_ige.physics.derivatives`
(``linearize``), :mod:`~ppl_ige.physics.pose` (``site_positions``, ``site_jacobians``,
``gravity_compensation``), :mod:`~ppl_ige.physics.tangent` (``state_difference``,
``state_integrate``).

State convention: the state is ``x = [qpos, qvel, act]`` with ``nx = nq + nv + na``
coordinates. Where the model has ball or free joints, positions hold quaternions and
``nq > nv``: deviations, linearizations, gains and filter covariances then live in
MuJoCo's tangent space of ``ndx = 2 nv + na`` coordinates, ``dx = x ⊖ x̄`` by
``mj_differentiatePos`` and ``x = x̄ ⊕ dx`` by ``mj_integratePos`` (the space
``mjd_transitionFD`` differentiates in); for hinges and slides only, ``ndx = nx`` and the
two operations are subtraction and addition. One control step lasts
``dt = frame_skip * model.opt.timestep`` seconds: the control is held for ``frame_skip``
calls to ``mj_step``. The horizon T counts control steps; a plan's states x_0 .. x_T are
its T + 1 frames (docs/architecture.md, Frames and horizons).
"""

from __future__ import annotations

import hashlib
import os

import mujoco
import numpy as np

from .derivatives import Derivatives, derivative_model, interpolation_grid
from .pose import Pose
from .simulation import Simulation
from .tangent import TangentSpace
from .workspace import Workspace

__all__ = ["Body", "interpolation_grid"]


class Body(Simulation, Derivatives, Pose, TangentSpace):
    """A MuJoCo body: its model, start state, tracked sites and (optionally) the planner it names.

    :param model: compiled model (built with ``mujoco.MjSpec`` or loaded from an MJCF file);
        any joints (hinge, slide, ball, free).
    :param tracked_sites: sites an observer tracks (e.g. ``("hand", "wrist", "elbow")``), the
        order of :attr:`kinematics` outputs.
    :param start: (nx,) start state ``[qpos, qvel, act]``; default ``[qpos0, 0, 0]``
        (quaternions are normalized).
    :param frame_skip: ``mj_step`` calls per control step.
    :param horizon: default planning horizon T, in control steps (a plan then has T + 1
        states x_0 .. x_T, its frames).
    :param name: a label, part of the cache key.
    :param description: the scene data the body was built from (kept for cache keys and saving).
    :param planner: ``planner(body, task, **options) -> plan``, the planner this body names for
        ``ige.plan`` (its ``default_planner``); default None, and then the planning layer
        picks (:func:`ppl_ige.planning.planner_for`: iLQG). Physics never imports a planner.
    :param threads: threads for finite differences and rollouts (default: CPU count).
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        tracked_sites=(),
        *,
        start=None,
        frame_skip: int = 1,
        horizon: int = 100,
        name: str = "body",
        description: dict | None = None,
        planner=None,
        threads: int | None = None,
    ):
        if frame_skip < 1:
            raise ValueError(f"frame_skip must be >= 1, got {frame_skip}")
        self.model = model
        self.nq, self.nv, self.na, self.nu = model.nq, model.nv, model.na, model.nu
        self.nx = model.nq + model.nv + model.na
        self.ndx = 2 * model.nv + model.na
        self.euclidean = model.nq == model.nv
        self.frame_skip = int(frame_skip)
        self.dt = float(model.opt.timestep) * self.frame_skip
        if int(horizon) != horizon or horizon < 1:
            raise ValueError(f"horizon must be an integer >= 1 (control steps), got {horizon}")
        self.horizon = int(horizon)
        self.name = name
        self.description = description
        self.threads = int(threads or os.cpu_count() or 1)
        self.tracked_sites = tuple(tracked_sites)
        self._site_ids_cache: dict[str, int] = {}
        for s in self.tracked_sites:
            self.site_id(s)
        if start is None:
            start = np.concatenate([model.qpos0, np.zeros(self.nv + self.na)])
        start = np.asarray(start, dtype=float)
        if start.shape != (self.nx,):
            raise ValueError(f"start must have shape ({self.nx},) = nq + nv + na, got {start.shape}")
        if not np.all(np.isfinite(start)):
            raise ValueError("start must be finite")
        self.start = self.normalized(start)
        self.default_planner = planner  # None: ppl_ige.planning.planner_for picks (the arrow points down)
        self._kinematics = None
        self._ws = Workspace(model)
        self._fd_model = derivative_model(model)
        self._fd_ws = self._ws if self._fd_model is model else Workspace(self._fd_model)
        self._nstate = mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_FULLPHYSICS)
        buf = np.zeros(mujoco.mj_sizeModel(model), np.uint8)
        mujoco.mj_saveModel(model, None, buf)
        self._model_digest = hashlib.blake2b(buf.tobytes(), digest_size=16).hexdigest()
        self._ctrl_limited = model.actuator_ctrllimited.astype(bool)
        self._ctrl_lo = np.where(self._ctrl_limited, model.actuator_ctrlrange[:, 0], -np.inf)
        self._ctrl_hi = np.where(self._ctrl_limited, model.actuator_ctrlrange[:, 1], np.inf)
        self.gravity_compensated = self._check_gravity_compensated()

    # ---------------------------------------------------------------- identity
    def cache_key(self):
        """:returns: what makes two bodies the same: the compiled model, timing, start and sites."""
        return (
            "Body",
            self.name,
            self._model_digest,
            self.frame_skip,
            self.horizon,
            tuple(self.start.tolist()),
            self.tracked_sites,
        )

    def __repr__(self):
        return (
            f"Body({self.name!r}, nx={self.nx}, nu={self.nu}, dt={self.dt}, horizon={self.horizon}, "
            f"sites={self.tracked_sites})"
        )

    @property
    def kinematics(self):
        """:class:`~ppl_ige.physics.kinematics.Kinematics` of the tracked sites (torch)."""
        if self._kinematics is None:
            from .kinematics import Kinematics

            self._kinematics = Kinematics(self.model, self.tracked_sites)
        return self._kinematics
