"""A body's motion: one step, open-loop rollouts and closed-loop simulation of a plan.

State convention (docs/architecture.md, Frames and horizons): the state is
``x = [qpos, qvel, act]`` with ``nx = nq + nv + na``; feedback acts on the tangent-space
deviation ``x ⊖ x̄`` (``ndx = 2 nv + na`` coordinates, :mod:`.tangent`). One control step
lasts ``dt = frame_skip * model.opt.timestep`` seconds: the control is held for
``frame_skip`` calls to ``mj_step``. A plan of horizon T has controls ``u_0 .. u_{T-1}`` and
states ``x_0 .. x_T``.
"""

from __future__ import annotations

import mujoco
import numpy as np

from .workspace import rollout_pool

__all__ = ["Simulation"]


class Simulation:
    """Stepping and rollouts of a :class:`~ppl_ige.physics.world.Body` (a mixin).

    Uses the body's ``model``, ``nq, nv, na, nu, nx``, ``frame_skip``, ``threads``, its
    workspace ``_ws`` and control limits ``_ctrl_lo``, ``_ctrl_hi``.
    """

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
        """Write state ``x`` (nx,) (and control ``u`` (nu,)) into ``d``."""
        nq, nv = self.nq, self.nv
        d.qpos[:] = x[:nq]
        d.qvel[:] = x[nq : nq + nv]
        d.qacc_warmstart[:] = 0.0  # the constraint solver starts cold, as a rollout does
        if self.na:
            d.act[:] = x[nq + nv :]
        if u is not None:
            d.ctrl[:] = u

    def _get(self, d: mujoco.MjData, out):
        """Read the state of ``d`` into ``out`` (nx,)."""
        nq, nv = self.nq, self.nv
        out[:nq] = d.qpos
        out[nq : nq + nv] = d.qvel
        if self.na:
            out[nq + nv :] = d.act

    def clip_controls(self, u):
        """Controls clipped to the actuators' ctrlrange (what MuJoCo applies).

        :param u: (..., nu).
        :returns: (..., nu).
        """
        return np.clip(u, self._ctrl_lo, self._ctrl_hi)

    # ---------------------------------------------------------------- dynamics
    def step(self, x, u):
        """One control step ``x_{t+1} = f(x_t, u_t)``, batched over leading dims.

        :param x: (..., nx).
        :param u: (..., nu), broadcast against ``x``.
        :returns: (..., nx).
        """
        x, u = self._check_x(x), self._check_u(u)
        batch = np.broadcast_shapes(x.shape[:-1], u.shape[:-1])
        X = self.rollout(
            np.broadcast_to(x, (*batch, self.nx)), np.broadcast_to(u, (*batch, self.nu))[..., None, :]
        )
        return X[..., 1, :]

    def rollout(self, x0, U, threads: int | None = None):
        """Open-loop rollouts with ``mujoco.rollout``; controls are held for ``frame_skip`` substeps.

        :param x0: (..., nx) start states.
        :param U: (..., T, nu) controls; leading dimensions broadcast against ``x0``'s.
        :param threads: rollout threads (default: the body's; one for small batches).
        :returns: states (..., T+1, nx).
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
        pool, pool_lock = rollout_pool(nthread)
        with self._ws.lock, pool_lock:
            state, _ = pool.rollout(self.model, self._ws.rollout_datas(nthread), init, ctrl)
        out[:, 1:] = state[:, self.frame_skip - 1 :: self.frame_skip, 1 : 1 + self.nx]
        return out.reshape(*batch, T + 1, self.nx)

    def closed_loop(self, x0, U, K=None, X_ref=None, noise=None, nthread: int = 1):
        """Closed-loop rollouts stepped with ``mujoco.batch`` (all simulations of a step in one call):
        ``u_t = clip(U_t + K_t (x_t ⊖ X_ref_t) + noise_t)``, ``x_{t+1} = f(x_t, u_t)``.

        :param x0: (N, nx) start states (a flat batch of N).
        :param U: (N, T, nu) feed-forward controls.
        :param K: (N, T, nu, ndx) feedback gains on the tangent-space deviation, or None (open loop).
        :param X_ref: (N, T+1, nx) the states the gains track (with ``K``).
        :param noise: (N, T, nu) added to every control, or None.
        :param nthread: ``mujoco.batch`` threads.
        :returns: states ``X`` (N, T+1, nx) and the applied controls (N, T, nu).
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
            b.bind("qacc_warmstart")[:] = 0.0  # the constraint solver starts cold: results repeat
            if na:
                act[:] = x0[:, nq + nv :]
            for t in range(T):
                u = U[:, t]
                if K is not None:
                    dx = X[:, t] - X_ref[:, t]
                    if not self.euclidean:
                        dx = self.state_difference(X[:, t], X_ref[:, t])
                    u = u + np.matmul(K[:, t], dx[..., None])[..., 0]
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
        """Closed-loop rollouts of a plan, ``u_t = controls_t + K_t (x_t ⊖ states_t) + N(0, s²)``,
        stepped with ``mujoco.batch`` (:meth:`closed_loop`).

        :param plan: has ``states`` ``(*b, T+1, nx)``, ``controls`` ``(*b, T, nu)``,
            ``gains`` ``(*b, T, nu, ndx)``.
        :param start: start state, broadcast against ``(*b, nx)`` (default the plan's first state).
        :param control_noise: the standard deviation ``s`` (scalar or (nu,)).
        :param n: number of noisy rollouts per goal (None: one, without the leading dim).
        :param seed: anything ``numpy.random.default_rng`` takes.
        :param return_controls: also return the applied (noisy, clipped) controls.
        :returns: states ``(n, *b, T+1, nx)``, or ``(*b, T+1, nx)`` when ``n`` is None; with
            ``return_controls`` also the controls ``(n, *b, T, nu)``.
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
