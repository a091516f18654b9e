"""Costs for trajectory optimization, batched over goals.

The task protocol :class:`~ppl_ige.planning.ilqg.ILQG` plans against (any object with
these methods is a task; ``idx`` are indices into the task's flattened batch, so one
call can score any subset of goals):

``batch_shape``
    the goals' leading batch shape.
``validate(body)``
    raise ``ValueError`` if the task does not fit the body.
``cost(body, X, U, idx) -> (N,)``
    total cost of trajectories ``X (N, T+1, nx)``, ``U (N, T, nu)``.
``derivatives(body, X, U, idx) -> (lx, lu, lxx, luu, lux)``
    ``(N, T+1, nx)``, ``(N, T, nu)``, ``(N, T+1, nx, nx)``, ``(N, T, nu, nu)``,
    ``(N, T, nu, nx)``; index ``T`` of the state terms is the terminal cost.
``error(body, x_T, idx) -> (N,)``
    distance from the goal at the final state (metres).
``goal_points(idx) -> (N, d)``
    where the goals are, for choosing the nearest planned goal as a warm start.
``cache_key()``
    for :func:`ppl_ige.handlers.cache`.
``gauss_newton`` (optional attribute)
    True when every cost Hessian is positive semi-definite and ``l_uu`` positive
    definite, so the backward pass may skip its positive-definiteness check.
"""

from __future__ import annotations

import numpy as np

__all__ = ["ReachTask"]


class ReachTask:
    """Reach ``site`` to ``targets``, ending at rest, with effort measured from gravity compensation.

    .. math::

        J = \\sum_{t<T} \\big[w_u \\lVert u_t - u_g(q_t) \\rVert^2
              + w_r \\lVert p(x_t) - g \\rVert^2\\big]
            + w_p \\lVert p(x_T) - g \\rVert^2 + w_v \\lVert \\dot q_T \\rVert^2

    with ``p`` the site's position, ``g`` the target and ``u_g(q)`` the control that holds
    ``q`` still (:meth:`Body.gravity_compensation`; identically zero for a body whose
    actuators already compensate gravity, like the default arm). Derivatives are
    Gauss-Newton (``l_xx = 2 w J^T J`` from ``mj_jacSite``), so every Hessian is positive
    semi-definite. For a body without built-in compensation, ``u_g`` and its Jacobian are
    evaluated state by state with MuJoCo (``Body.gravity_compensation``), which is correct
    but many times slower than the built-in path.

    With ``arrival_frames`` ``a`` (one per goal), the position cost also runs over the hold
    ``a <= t < T``: a reach that arrives by frame ``a`` and stays at the target to the end,

    .. math::

        J_a = J + \\sum_{a \\le t < T} w_h \\lVert p(x_t) - g \\rVert^2,

    so that a goal's movement time can be set per goal (e.g. by Fitts' law,
    ``models/reaching``). ``a = T`` adds nothing, and ``arrival_frames=None`` (the
    default) is the plain cost above. The derivatives stay Gauss-Newton with the same
    per-state weights.

    :param site: the site that reaches (``"hand"``).
    :param targets: (*batch, 3), one target per goal.
    :param control_weight: ``w_u``, per control step, per squared unit of control.
    :param position_weight: ``w_p`` (1/m^2), on the final state.
    :param velocity_weight: ``w_v`` (s^2/rad^2), on the final state.
    :param running_position_weight: ``w_r`` (1/m^2 per control step).
    :param arrival_frames: ``a``, int array broadcastable to the batch shape: the state index
        (frame) by which each goal's site is at its target, to be held there to the final
        state; ``0 <= a <= T``. None: no hold (the plain cost).
    :param hold_weight: ``w_h`` (1/m^2 per state of the hold); None: ``position_weight``.
    """

    gauss_newton = True  # every Hessian is PSD and l_uu > 0: Q_uu is always positive definite

    def __init__(
        self,
        site: str = "hand",
        targets=None,
        control_weight: float = 1.0,
        position_weight: float = 1e3,
        velocity_weight: float = 1.0,
        running_position_weight: float = 0.0,
        arrival_frames=None,
        hold_weight: float | None = None,
    ):
        if targets is None:
            raise ValueError("ReachTask needs targets, an array of shape (*batch, 3)")
        targets = np.asarray(targets, dtype=float)
        if targets.ndim == 0 or targets.shape[-1] != 3:
            raise ValueError(f"targets must have shape (*batch, 3), got {targets.shape}")
        if not np.all(np.isfinite(targets)):
            raise ValueError("targets must be finite")
        for name, w in (
            ("control_weight", control_weight),
            ("position_weight", position_weight),
            ("velocity_weight", velocity_weight),
            ("running_position_weight", running_position_weight),
        ):
            if not (np.isfinite(w) and w >= 0):
                raise ValueError(f"{name} must be a finite non-negative number, got {w}")
        if control_weight <= 0:
            raise ValueError("control_weight must be positive (iLQG needs l_uu > 0)")
        hold_weight = float(position_weight if hold_weight is None else hold_weight)
        if not (np.isfinite(hold_weight) and hold_weight >= 0):
            raise ValueError(f"hold_weight must be a finite non-negative number, got {hold_weight}")
        if arrival_frames is not None:
            arrival_frames = self._check_arrival(arrival_frames, targets.shape[:-1])
        self.site = str(site)
        self.targets = targets
        self.control_weight = float(control_weight)
        self.position_weight = float(position_weight)
        self.velocity_weight = float(velocity_weight)
        self.running_position_weight = float(running_position_weight)
        self.arrival_frames = arrival_frames
        self.hold_weight = hold_weight
        self._flat = targets.reshape(-1, 3)
        self._flat_arrival = None if arrival_frames is None else arrival_frames.reshape(-1)

    @staticmethod
    def _check_arrival(arrival, batch) -> np.ndarray:
        """``arrival`` as a non-negative int array of the batch shape, or a clear ValueError."""
        a = np.asarray(arrival)
        if a.dtype == bool or not (np.issubdtype(a.dtype, np.integer) or np.issubdtype(a.dtype, np.floating)):
            raise ValueError(f"arrival_frames must be integers (frame indices), got dtype {a.dtype}")
        if not np.all(np.isfinite(a)) or not np.all(a == np.round(a)):
            raise ValueError(f"arrival_frames must be whole frame numbers, got {a.tolist()}")
        if np.any(a < 0):
            raise ValueError(f"arrival_frames must be >= 0, got min {a.min()}")
        try:
            a = np.broadcast_to(a.astype(np.int64), batch).copy()
        except ValueError:
            raise ValueError(
                f"arrival_frames of shape {a.shape} does not broadcast to the targets' batch shape {batch}"
            ) from None
        return a

    @property
    def batch_shape(self) -> tuple:
        return self.targets.shape[:-1]

    def cache_key(self):
        key = (
            "ReachTask",
            self.site,
            self.targets,
            self.control_weight,
            self.position_weight,
            self.velocity_weight,
            self.running_position_weight,
        )
        if self.arrival_frames is None:
            return key  # the plain task's key, as before the option existed
        return key + (self.arrival_frames, self.hold_weight)

    def __repr__(self):
        return f"ReachTask(site={self.site!r}, batch_shape={self.batch_shape})"

    def __getitem__(self, index) -> "ReachTask":
        """The task for a sub-batch of goals (numpy indexing over the batch dims)."""
        t = self.targets[index]
        if t.ndim == 0 or t.shape[-1] != 3:
            raise IndexError("index must select goals, not coordinates")
        return ReachTask(
            self.site,
            t,
            self.control_weight,
            self.position_weight,
            self.velocity_weight,
            self.running_position_weight,
            None if self.arrival_frames is None else self.arrival_frames[index],
            self.hold_weight,
        )

    def validate(self, body) -> None:
        body.site_id(self.site)
        a = self.arrival_frames
        if a is not None and a.size and a.max() > body.horizon:
            raise ValueError(
                f"arrival_frames must be <= the body's horizon of {body.horizon} steps, "
                f"got max {self.arrival_frames.max()}"
            )

    def position_weights(self, T: int, idx) -> np.ndarray:
        """The weight of ``|p(x_t) - g|^2`` at every state ``t = 0..T`` of goals ``idx``: ``(N, T+1)``.

        ``w_r`` for ``t < T`` plus ``w_h`` over each goal's hold ``a <= t < T``; ``w_p`` at ``T``.
        """
        idx = np.asarray(idx)
        w = np.full((len(idx), T + 1), self.running_position_weight)
        if self._flat_arrival is not None:
            a = self._flat_arrival[idx]
            if a.size and a.max() > T:
                raise ValueError(f"arrival_frames must be <= the horizon T={T}, got max {a.max()}")
            w += self.hold_weight * (np.arange(T + 1)[None, :] >= a[:, None])
        w[:, T] = self.position_weight
        return w

    def _first_weighted(self, W) -> int:
        """The first state index with a non-zero position weight in any goal (T if none before)."""
        nz = np.flatnonzero(W[:, :-1].any(axis=0))
        return int(nz[0]) if len(nz) else W.shape[1] - 1

    def goal_points(self, idx) -> np.ndarray:
        return self._flat[np.asarray(idx)]

    # ------------------------------------------------------------------ cost
    def _control_reference(self, body, X):
        """``u_g(q)`` along ``X (..., nx)`` or None when it is identically zero."""
        if body.gravity_compensated:
            return None
        return body.gravity_compensation(X[..., : body.nq])

    def cost(self, body, X, U, idx) -> np.ndarray:
        g = self._flat[np.asarray(idx)]
        du = U
        ref = self._control_reference(body, X[:, :-1])
        if ref is not None:
            du = U - ref
        J = self.control_weight * np.einsum("ntu,ntu->n", du, du)
        nv = body.nv
        v = X[:, -1, body.nq : body.nq + nv]
        J += self.velocity_weight * np.einsum("nv,nv->n", v, v)
        if self._flat_arrival is None:
            return self._add_plain_position_cost(J, body, X, g)
        W = self.position_weights(U.shape[1], idx)
        t0 = self._first_weighted(W)
        e = body.site_positions(X[:, t0:], self.site)[..., 0, :] - g[:, None]  # (N, T+1-t0, 3)
        J += np.einsum("nt,ntk,ntk->n", W[:, t0:], e, e)
        return J

    def _add_plain_position_cost(self, J, body, X, g) -> np.ndarray:
        """``J + sum_{t<T} w_r |p(x_t) - g|^2 + w_p |p(x_T) - g|^2`` (no hold), ``(N,)``."""
        if self.running_position_weight > 0:
            P = body.site_positions(X, self.site)[..., 0, :]  # (N, T+1, 3)
            e = P - g[:, None]
            J += self.running_position_weight * np.einsum("ntk,ntk->n", e[:, :-1], e[:, :-1])
            eT = e[:, -1]
        else:
            eT = body.site_positions(X[:, -1], self.site)[:, 0] - g
        J += self.position_weight * np.einsum("nk,nk->n", eT, eT)
        return J

    def error(self, body, xT, idx) -> np.ndarray:
        g = self._flat[np.asarray(idx)]
        return np.linalg.norm(body.site_positions(xT, self.site)[:, 0] - g, axis=-1)

    def derivatives(self, body, X, U, idx):
        N, T, nu = U.shape
        nx, nq, nv = body.nx, body.nq, body.nv
        g = self._flat[np.asarray(idx)]
        wu, wv = self.control_weight, self.velocity_weight
        lx = np.zeros((N, T + 1, nx))
        lxx = np.zeros((N, T + 1, nx, nx))
        lux = np.zeros((N, T, nu, nx))
        luu = np.broadcast_to(2 * wu * np.eye(nu), (N, T, nu, nu)).copy()
        ref = self._control_reference(body, X[:, :-1])
        if ref is None:
            lu = 2 * wu * U
        else:
            G = body.gravity_compensation_jacobian(X[:, :-1, :nq])  # (N, T, nu, nq)
            du = U - ref
            lu = 2 * wu * du
            lx[:, :T, :nq] = -2 * wu * np.einsum("ntuq,ntu->ntq", G, du)
            lux[:, :, :, :nq] = -2 * wu * G
            lxx[:, :T, :nq, :nq] = 2 * wu * np.einsum("ntuq,ntur->ntqr", G, G)
        W = self.position_weights(T, idx)
        times = slice(self._first_weighted(W), T + 1)
        P, Jac = body.site_jacobians(X[:, times], self.site)
        P, Jac = P[..., 0, :], Jac[..., 0, :, :]  # (N, t, 3), (N, t, 3, nv)
        w = W[:, times]
        e = P - g[:, None]
        lx[:, times, :nq] += 2 * w[:, :, None] * np.einsum("ntkq,ntk->ntq", Jac, e)
        lxx[:, times, :nq, :nq] += 2 * w[:, :, None, None] * np.einsum("ntkq,ntkr->ntqr", Jac, Jac)
        vT = X[:, -1, nq : nq + nv]
        lx[:, T, nq : nq + nv] += 2 * wv * vT
        lxx[:, T, nq : nq + nv, nq : nq + nv] += 2 * wv * np.eye(nv)
        return lx, lu, lxx, luu, lux
