"""A body: a compiled MuJoCo model with stepping, batched rollouts and linearizations.

A :class:`Body` is constant (it holds an ``MjModel`` and fixed settings); everything a
computation scribbles on (``MjData`` workspaces, a ``mujoco.batch.Batch``, a rollout
thread pool) lives in a private per-body workspace, one ``MjData`` per thread, so one
body can be shared across threads and plans (MuJoCo's MjModel/MjData split, DESIGN.md).

State convention: bodies use hinge and slide joints only, so ``nq == nv`` and the state
is ``x = [qpos, qvel, act]`` with ``nx = 2 nv + na``. One frame (control step) lasts
``dt = frame_skip * model.opt.timestep`` seconds: the control is held for ``frame_skip``
calls to ``mj_step``.
"""

from __future__ import annotations

import hashlib
import os
import threading
from concurrent.futures import ThreadPoolExecutor

import mujoco
import mujoco.batch
import mujoco.rollout
import numpy as np

__all__ = ["Body", "interpolation_grid"]

_POOLS: dict[int, ThreadPoolExecutor] = {}
_POOLS_LOCK = threading.Lock()


def _pool(threads: int) -> ThreadPoolExecutor:
    with _POOLS_LOCK:
        if threads not in _POOLS:
            _POOLS[threads] = ThreadPoolExecutor(max_workers=threads, thread_name_prefix="ppl_ige_fd")
        return _POOLS[threads]


_ROLLOUT_POOLS: dict[int, tuple] = {}


def _rollout_pool(threads: int):
    """A shared ``mujoco.rollout.Rollout`` thread pool of ``threads`` threads and its lock."""
    with _POOLS_LOCK:
        if threads not in _ROLLOUT_POOLS:
            _ROLLOUT_POOLS[threads] = (
                mujoco.rollout.Rollout(nthread=threads if threads > 1 else 0),
                threading.Lock(),
            )
        return _ROLLOUT_POOLS[threads]


def interpolation_grid(T: int, skip: int):
    """Grid steps and linear-interpolation weights for derivatives computed every ``skip`` steps.

    Returns ``(grid, left, right, w)``: derivatives are computed at steps ``grid`` (every
    ``skip``-th step and always the last, ``T - 1``); step ``t`` takes
    ``(1 - w[t]) D[left[t]] + w[t] D[right[t]]`` with ``left/right`` indices into ``grid``
    (MuJoCo MPC's ``derivative_skip``).
    """
    if skip < 1:
        raise ValueError(f"derivative_skip must be >= 1, got {skip}")
    grid = np.unique(np.concatenate([np.arange(0, T, skip), [T - 1]])).astype(int)
    t = np.arange(T)
    right = np.minimum(np.searchsorted(grid, t, side="left"), len(grid) - 1)
    left = np.where(grid[right] == t, right, right - 1)
    span = np.maximum(grid[right] - grid[left], 1)
    w = np.where(right == left, 0.0, (t - grid[left]) / span)
    return grid, left, right, w


class _Workspace:
    """Mutable scratch space of one body: per-thread MjData, a Batch, a Rollout pool."""

    def __init__(self, model: mujoco.MjModel):
        self.model = model
        self.local = threading.local()
        self.lock = threading.Lock()
        self.batches: dict[tuple, mujoco.batch.Batch] = {}
        self.rollouts: dict[int, list] = {}

    def data(self) -> mujoco.MjData:
        d = getattr(self.local, "data", None)
        if d is None:
            d = self.local.data = mujoco.MjData(self.model)
        return d

    def get_batch(self, nsim: int, nthread: int):
        """A ``mujoco.batch.Batch`` of exactly ``nsim`` simulations (a few sizes are kept)."""
        key = (nsim, nthread)
        b = self.batches.pop(key, None)
        if b is None:
            b = mujoco.batch.Batch(self.model, nsim, nthread)
        self.batches[key] = b  # most recently used last
        while len(self.batches) > 8:
            self.batches.pop(next(iter(self.batches)))
        return b

    def rollout_datas(self, nthread: int) -> list:
        """One MjData per rollout thread (``mujoco.rollout`` wants one per thread)."""
        if nthread not in self.rollouts:
            self.rollouts[nthread] = [mujoco.MjData(self.model) for _ in range(max(nthread, 1))]
        return self.rollouts[nthread]


class Body:
    """A MuJoCo body: its model, start state, tracked sites and default planner.

    Parameters
    ----------
    model : mujoco.MjModel
        Compiled model (built with ``mujoco.MjSpec``); hinge and slide joints only.
    tracked_sites : sequence of str
        Sites an observer tracks (e.g. ``("hand", "wrist", "elbow")``), the order of
        :attr:`kinematics` outputs.
    start : array (nx,), optional
        Start state ``[qpos, qvel, act]``; default ``[qpos0, 0, 0]``.
    frame_skip : int
        ``mj_step`` calls per frame (control step).
    horizon : int
        Default planning horizon T, in control steps (a plan then has T + 1 frames,
        states x_0 .. x_T).
    name : str
        A label, part of the cache key.
    description : dict, optional
        The scene data the body was built from (kept for cache keys and saving).
    planner : callable, optional
        ``planner(body, task, **options) -> plan``; default ``ILQG()``.
    threads : int, optional
        Threads for finite differences and rollouts (default: CPU count).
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
        if model.nq != model.nv:
            raise ValueError(
                f"Body needs hinge/slide joints only (nq == nv); got nq={model.nq}, nv={model.nv}"
            )
        if frame_skip < 1:
            raise ValueError(f"frame_skip must be >= 1, got {frame_skip}")
        self.model = model
        self.nq, self.nv, self.na, self.nu = model.nq, model.nv, model.na, model.nu
        self.nx = 2 * model.nv + model.na
        self.frame_skip = int(frame_skip)
        self.dt = float(model.opt.timestep) * self.frame_skip
        if int(horizon) != horizon or horizon < 1:
            raise ValueError(f"horizon must be an integer >= 1, got {horizon}")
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
            raise ValueError(f"start must have shape ({self.nx},), got {start.shape}")
        self.start = start
        self._planner = planner
        self._kinematics = None
        self._ws = _Workspace(model)
        nstate = mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_FULLPHYSICS)
        self._nstate = nstate
        buf = np.zeros(mujoco.mj_sizeModel(model), np.uint8)
        mujoco.mj_saveModel(model, None, buf)
        self._model_digest = hashlib.blake2b(buf.tobytes(), digest_size=16).hexdigest()
        self._ctrl_limited = model.actuator_ctrllimited.astype(bool)
        self._ctrl_lo = np.where(self._ctrl_limited, model.actuator_ctrlrange[:, 0], -np.inf)
        self._ctrl_hi = np.where(self._ctrl_limited, model.actuator_ctrlrange[:, 1], np.inf)
        self.gravity_compensated = self._check_gravity_compensated()

    # ---------------------------------------------------------------- identity
    def cache_key(self):
        """What makes two bodies the same: the compiled model, timing, start and sites."""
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
    def default_planner(self):
        """The planner ``ige.plan`` uses for this body when none is given (``ILQG()``)."""
        if self._planner is None:
            from ..planning.ilqg import ILQG

            self._planner = ILQG()
        return self._planner

    @property
    def kinematics(self):
        """:class:`~ppl_ige.physics.kinematics.Kinematics` of the tracked sites (torch)."""
        if self._kinematics is None:
            from .kinematics import Kinematics

            self._kinematics = Kinematics(self.model, self.tracked_sites)
        return self._kinematics

    def site_id(self, site: str) -> int:
        """The id of a named site (``ValueError`` naming the known sites if there is none)."""
        i = self._site_ids_cache.get(site)
        if i is not None:
            return i
        i = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, site)
        if i < 0:
            known = [self.model.site(k).name for k in range(self.model.nsite)]
            raise ValueError(f"unknown site {site!r}; {self.name} has sites {known}")
        self._site_ids_cache[site] = i
        return i

    # ---------------------------------------------------------------- state helpers
    def _check_x(self, x, what="x"):
        x = np.asarray(x, dtype=float)
        if x.ndim == 0 or x.shape[-1] != self.nx:
            raise ValueError(f"{what} must have last dimension nx={self.nx}, got shape {x.shape}")
        return x

    def _check_u(self, u, what="controls"):
        u = np.asarray(u, dtype=float)
        if u.ndim == 0 or u.shape[-1] != self.nu:
            raise ValueError(f"{what} must have last dimension nu={self.nu}, got shape {u.shape}")
        return u

    def _set(self, d: mujoco.MjData, x, u=None):
        nq, nv = self.nq, self.nv
        d.qpos[:] = x[:nq]
        d.qvel[:] = x[nq : nq + nv]
        if self.na:
            d.act[:] = x[nq + nv :]
        if u is not None:
            d.ctrl[:] = u

    def _get(self, d: mujoco.MjData, out):
        nq, nv = self.nq, self.nv
        out[:nq] = d.qpos
        out[nq : nq + nv] = d.qvel
        if self.na:
            out[nq + nv :] = d.act

    def clip_controls(self, u):
        """Controls clipped to the actuators' ctrlrange (what MuJoCo applies)."""
        return np.clip(u, self._ctrl_lo, self._ctrl_hi)

    # ---------------------------------------------------------------- dynamics
    def step(self, x, u):
        """One frame: ``x_{t+1} = f(x_t, u_t)``, batched over leading dims; ``(..., nx)``."""
        x, u = self._check_x(x), self._check_u(u)
        batch = np.broadcast_shapes(x.shape[:-1], u.shape[:-1])
        X = self.rollout(
            np.broadcast_to(x, (*batch, self.nx)), np.broadcast_to(u, (*batch, self.nu))[..., None, :]
        )
        return X[..., 1, :]

    def rollout(self, x0, U, threads: int | None = None):
        """Open-loop rollouts with ``mujoco.rollout``.

        ``x0 (..., nx)``, ``U (..., T, nu)`` -> ``(..., T+1, nx)``; leading dimensions broadcast.
        Controls are held for ``frame_skip`` substeps.
        """
        x0, U = self._check_x(x0, "x0"), self._check_u(U, "U")
        if U.ndim < 2:
            raise ValueError(f"U must have shape (..., T, nu), got {U.shape}")
        batch = np.broadcast_shapes(x0.shape[:-1], U.shape[:-2])
        T = U.shape[-2]
        x0f = np.broadcast_to(x0, (*batch, self.nx)).reshape(-1, self.nx)
        Uf = np.broadcast_to(U, (*batch, T, self.nu)).reshape(-1, T, self.nu)
        N = x0f.shape[0]
        out = np.empty((N, T + 1, self.nx))
        out[:, 0] = x0f
        if T == 0 or N == 0:
            return out.reshape(*batch, T + 1, self.nx)
        init = np.zeros((N, self._nstate))
        init[:, 1 : 1 + self.nx] = x0f  # FULLPHYSICS: time, qpos, qvel, act, ...
        ctrl = np.ascontiguousarray(self.clip_controls(np.repeat(Uf, self.frame_skip, axis=1)))
        nthread = min(threads or self.threads, N)
        nthread = nthread if N * T >= 256 else 1
        pool, pool_lock = _rollout_pool(nthread)
        with self._ws.lock, pool_lock:
            state, _ = pool.rollout(self.model, self._ws.rollout_datas(nthread), init, ctrl)
        out[:, 1:] = state[:, self.frame_skip - 1 :: self.frame_skip, 1 : 1 + self.nx]
        return out.reshape(*batch, T + 1, self.nx)

    def closed_loop(self, x0, U, K=None, X_ref=None, noise=None, nthread: int = 1):
        """Closed-loop rollouts stepped with ``mujoco.batch``.

        ``u_t = clip(U_t + K_t (x_t - X_ref_t) + noise_t)``, ``x_{t+1} = f(x_t, u_t)``.

        Shapes (flat batch N): ``x0 (N, nx)``, ``U (N, T, nu)``, ``K (N, T, nu, nx)``,
        ``X_ref (N, T+1, nx)``, ``noise (N, T, nu)``. Returns ``X (N, T+1, nx)`` and the
        applied controls ``(N, T, nu)``.
        """
        N, T = U.shape[0], U.shape[1]
        nq, nv, na = self.nq, self.nv, self.na
        X = np.empty((N, T + 1, self.nx))
        Ua = np.empty((N, T, self.nu))
        X[:, 0] = x0
        if N == 0:
            return X, Ua
        with self._ws.lock:
            b = self._ws.get_batch(N, nthread)
            qpos, qvel, ctrl = b.bind("qpos"), b.bind("qvel"), b.bind("ctrl")
            act = b.bind("act") if na else None
            qpos[:] = x0[:, :nq]
            qvel[:] = x0[:, nq : nq + nv]
            if na:
                act[:] = x0[:, nq + nv :]
            for t in range(T):
                u = U[:, t]
                if K is not None:
                    u = u + np.matmul(K[:, t], (X[:, t] - X_ref[:, t])[..., None])[..., 0]
                if noise is not None:
                    u = u + noise[:, t]
                np.minimum(np.maximum(u, self._ctrl_lo, out=Ua[:, t]), self._ctrl_hi, out=Ua[:, t])
                ctrl[:] = Ua[:, t]
                b.step(None, nstep=self.frame_skip)
                X[:, t + 1, :nq] = qpos
                X[:, t + 1, nq : nq + nv] = qvel
                if na:
                    X[:, t + 1, nq + nv :] = act
        return X, Ua

    def simulate(
        self, plan, start=None, control_noise=0.0, n: int | None = None, seed=None, return_controls=False
    ):
        """Closed-loop rollouts of a plan: ``u_t = controls_t + K_t (x_t - states_t) + N(0, s^2)``.

        ``plan`` has ``states (*b, T+1, nx)``, ``controls (*b, T, nu)``, ``gains (*b, T, nu, nx)``.
        ``start`` (default the plan's first state) broadcasts against ``(*b, nx)``;
        ``control_noise`` is a standard deviation (scalar or ``(nu,)``). Returns states
        ``(n, *b, T+1, nx)``, or ``(*b, T+1, nx)`` when ``n`` is None, and with
        ``return_controls`` also the applied (noisy, clipped) controls ``(n, *b, T, nu)``.
        ``seed`` is anything ``numpy.random.default_rng`` takes. Stepped with
        ``mujoco.batch`` (all simulations of a frame in one call).
        """
        Xn, Un, Kn = np.asarray(plan.states), np.asarray(plan.controls), np.asarray(plan.gains)
        b, T = Un.shape[:-2], Un.shape[-2]
        reps = 1 if n is None else int(n)
        if reps < 1:
            raise ValueError(f"n must be >= 1, got {n}")
        x0 = Xn[..., 0, :] if start is None else self._check_x(start, "start")
        x0 = np.broadcast_to(x0, (reps, *b, self.nx)).reshape(-1, self.nx)
        tile = lambda a: np.broadcast_to(a, (reps, *a.shape)).reshape(-1, *a.shape[len(b) :])
        sd = np.broadcast_to(np.asarray(control_noise, dtype=float), (self.nu,))
        noise = None
        if np.any(sd > 0):
            rng = np.random.default_rng(seed)
            noise = rng.standard_normal((x0.shape[0], T, self.nu)) * sd
        X, U = self.closed_loop(x0, tile(Un), tile(Kn), tile(Xn), noise)
        X = X.reshape(reps, *b, T + 1, self.nx)
        U = U.reshape(reps, *b, T, self.nu)
        if n is None:
            X, U = X[0], U[0]
        return (X, U) if return_controls else X

    # ---------------------------------------------------------------- derivatives
    def _transition_fd(self, d, x, u, A, B, eps, centered):
        """``A, B`` of one frame at ``(x, u)`` (chained over ``frame_skip`` substeps)."""
        self._set(d, x, u)
        if self.frame_skip == 1:
            mujoco.mjd_transitionFD(self.model, d, eps, centered, A, B, None, None)
            return
        As, Bs = np.empty_like(A), np.empty_like(B)
        A[:] = np.eye(self.nx)
        B[:] = 0.0
        for _ in range(self.frame_skip):
            mujoco.mjd_transitionFD(self.model, d, eps, centered, As, Bs, None, None)
            A[:] = As @ A
            B[:] = As @ B + Bs
            mujoco.mj_step(self.model, d)

    def linearize(
        self,
        X,
        U,
        derivative_skip: int = 1,
        threads: int | None = None,
        eps: float = 1e-6,
        centered: bool = False,
    ):
        """Linearized dynamics ``x_{t+1} ~ A_t x_t + B_t u_t`` along a trajectory.

        ``X (..., T+1, nx)`` (or ``(..., T, nx)``), ``U (..., T, nu)`` -> ``A (..., T, nx, nx)``,
        ``B (..., T, nx, nu)``, by ``mujoco.mjd_transitionFD`` (forward differences unless
        ``centered``) on a thread pool (the call releases the GIL). With
        ``derivative_skip = k`` derivatives are computed every k steps (and at the last) and
        interpolated linearly in between, as MuJoCo MPC does. Identical ``(x, u)`` points
        (a start held still, goals sharing a first guess) are differenced once.
        """
        X, U = self._check_x(X, "X"), self._check_u(U, "U")
        T = U.shape[-2]
        batch = np.broadcast_shapes(X.shape[:-2], U.shape[:-2])
        Xf = np.broadcast_to(X[..., :T, :], (*batch, T, self.nx)).reshape(-1, T, self.nx)
        Uf = np.broadcast_to(U, (*batch, T, self.nu)).reshape(-1, T, self.nu)
        grid, left, right, w = interpolation_grid(T, derivative_skip)
        N, G = Xf.shape[0], len(grid)
        points = np.concatenate([Xf[:, grid], Uf[:, grid]], axis=-1).reshape(N * G, -1)
        points, inverse = np.unique(points, axis=0, return_inverse=True)  # identical (x, u) once
        P = points.shape[0]
        Ap = np.empty((P, self.nx, self.nx))
        Bp = np.empty((P, self.nx, self.nu))
        nthread = max(1, min(threads or self.threads, P // 8 + 1))

        def run(chunk):
            d = self._ws.data()
            for p in chunk:
                self._transition_fd(
                    d, points[p, : self.nx], points[p, self.nx :], Ap[p], Bp[p], eps, centered
                )

        if nthread == 1:
            run(range(P))
        else:
            list(_pool(nthread).map(run, [range(k, P, nthread) for k in range(nthread)]))
        Ag = Ap[inverse.reshape(-1)].reshape(N, G, self.nx, self.nx)
        Bg = Bp[inverse.reshape(-1)].reshape(N, G, self.nx, self.nu)
        if G == T:
            A, B = Ag, Bg
        else:
            W = np.zeros((T, G))  # row t: the interpolation weights of step t on the grid
            np.add.at(W, (np.arange(T), left), 1.0 - w)
            np.add.at(W, (np.arange(T), right), w)
            A = (W @ Ag.reshape(N, G, -1)).reshape(N, T, self.nx, self.nx)
            B = (W @ Bg.reshape(N, G, -1)).reshape(N, T, self.nx, self.nu)
        return A.reshape(*batch, T, self.nx, self.nx), B.reshape(*batch, T, self.nx, self.nu)

    # ---------------------------------------------------------------- kinematics
    def _site_ids(self, sites):
        if sites is None:
            sites = self.tracked_sites
        if isinstance(sites, str):
            sites = (sites,)
        return [self.site_id(s) for s in sites]

    def site_positions(self, X, sites=None):
        """World positions of ``sites`` (default: tracked) by ``mj_kinematics``: ``(..., S, 3)``."""
        X = self._check_x(X, "X")
        ids = self._site_ids(sites)
        flat = X.reshape(-1, self.nx)
        out = np.empty((flat.shape[0], len(ids), 3))
        d = self._ws.data()
        for i, x in enumerate(flat):
            d.qpos[:] = x[: self.nq]
            mujoco.mj_kinematics(self.model, d)
            out[i] = d.site_xpos[ids]
        return out.reshape(*X.shape[:-1], len(ids), 3)

    def site_jacobians(self, X, sites=None):
        """Positions ``(..., S, 3)`` and Jacobians ``d p / d qpos`` ``(..., S, 3, nv)`` (``mj_jacSite``)."""
        X = self._check_x(X, "X")
        ids = self._site_ids(sites)
        flat = X.reshape(-1, self.nx)
        P = np.empty((flat.shape[0], len(ids), 3))
        J = np.empty((flat.shape[0], len(ids), 3, self.nv))
        d = self._ws.data()
        for i, x in enumerate(flat):
            d.qpos[:] = x[: self.nq]
            mujoco.mj_kinematics(self.model, d)
            mujoco.mj_comPos(self.model, d)
            P[i] = d.site_xpos[ids]
            for k, s in enumerate(ids):
                mujoco.mj_jacSite(self.model, d, J[i, k], None, s)
        lead = X.shape[:-1]
        return P.reshape(*lead, len(ids), 3), J.reshape(*lead, len(ids), 3, self.nv)

    # ---------------------------------------------------------------- gravity compensation
    def gravity_compensation(self, q):
        """The control that holds ``q`` still: ``u`` with ``qacc = 0`` at ``qvel = 0``; ``(..., nu)``.

        Solves ``M_u u = qfrc_bias - qfrc_passive - qfrc_actuator(u=0)`` (least squares)
        with ``M_u`` the actuators' generalized force per unit control (gear times gain).
        A body whose actuators already apply gravity compensation (``gravcomp`` with
        ``actgravcomp``) returns zeros: its controls are measured from it.
        """
        q = np.asarray(q, dtype=float)
        if q.ndim == 0 or q.shape[-1] != self.nq:
            raise ValueError(f"q must have last dimension nq={self.nq}, got shape {q.shape}")
        flat = q.reshape(-1, self.nq)
        out = np.empty((flat.shape[0], self.nu))
        d = self._ws.data()
        for i, qi in enumerate(flat):
            d.qpos[:] = qi
            d.qvel[:] = 0.0
            if self.na:
                d.act[:] = 0.0
            d.ctrl[:] = 0.0
            mujoco.mj_forward(self.model, d)
            need = d.qfrc_bias - d.qfrc_passive - d.qfrc_actuator
            base = d.qfrc_actuator.copy()
            Mu = np.empty((self.nv, self.nu))
            for k in range(self.nu):
                d.ctrl[:] = 0.0
                d.ctrl[k] = 1.0
                mujoco.mj_fwdActuation(self.model, d)
                Mu[:, k] = d.qfrc_actuator - base
            out[i] = np.linalg.lstsq(Mu, need, rcond=None)[0]
        return out.reshape(*q.shape[:-1], self.nu)

    def gravity_compensation_jacobian(self, q, eps: float = 1e-6):
        """``d u_grav / d q`` by central differences: ``(..., nu, nq)``."""
        q = np.asarray(q, dtype=float)
        E = np.eye(self.nq) * eps
        plus = self.gravity_compensation(q[..., None, :] + E)
        minus = self.gravity_compensation(q[..., None, :] - E)
        return np.swapaxes((plus - minus) / (2 * eps), -1, -2)

    def _check_gravity_compensated(self) -> bool:
        if self.nu == 0:
            return True
        rng = np.random.default_rng(0)
        lo, hi = self.model.jnt_range[:, 0], self.model.jnt_range[:, 1]
        limited = self.model.jnt_limited.astype(bool) & (hi > lo)
        qs = [self.start[: self.nq]]
        for _ in range(3):
            qs.append(np.where(limited, rng.uniform(lo, hi), rng.uniform(-1, 1, self.nq)))
        return bool(np.abs(self.gravity_compensation(np.array(qs))).max() < 1e-9)
