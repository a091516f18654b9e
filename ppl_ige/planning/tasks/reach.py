"""Reaching a target with a site and stopping there: :class:`ReachTask`, a task of the protocol
in :mod:`ppl_ige.planning.tasks`, batched over goals."""

from __future__ import annotations

import numpy as np

__all__ = ["ReachTask"]


class ReachTask:
    """Reach ``site`` to ``targets``, ending at rest, with effort measured from gravity compensation.

    .. math::

        J = \\sum_{t<T} \\big[\\sum_k c_k (u_{t,k} - u_{g,k}(q_t))^2
              + r \\lVert p(x_t) - g \\rVert^2\\big]
            + w \\lVert p(x_T) - g \\rVert^2 + v \\lVert \\dot q_T \\rVert^2

    with ``p`` the site's position, ``g`` the target and ``u_g(q)`` the control that holds
    ``q`` still (:meth:`Body.gravity_compensation`; identically zero for a body whose
    actuators already compensate gravity, like the default arm). Derivatives are
    Gauss-Newton (``l_xx = 2 w J^T J`` from ``mj_jacSite``), so every Hessian is positive
    semi-definite. For a body without built-in compensation, ``u_g`` and its Jacobian are
    evaluated state by state with MuJoCo (``Body.gravity_compensation``), which is correct
    but many times slower than the built-in path.

    **Cost scales** (``scaling="body"``, the default). The weights are dimensionless and the
    body gives the units, so one set of defaults serves an arm in normalized motor commands,
    a robot in N m through gears, a car and a puck (docs/architecture.md, Cost scales):

    - controls: ``c_k = control_weight / s_k²`` with ``s_k`` actuator ``k``'s control
      scale (:func:`ppl_ige.physics.scales.control_scales`: half its control range, else
      its force range over its gain, else the control that moves its own inertia);
    - positions: ``w = position_weight / d²`` and ``r = running_position_weight / d²``, with
      ``d`` the distance the goal's site has to travel, ``|p(x_0) - g|`` (at least the
      tolerance), so a 10 cm and a 1 m reach are held to the same relative accuracy;
    - velocities: ``v = velocity_weight τ²`` with ``τ = T dt`` the horizon in seconds, so a
      final speed of one unit (rad or m) per horizon costs ``velocity_weight``.

    ``scaling="none"`` takes the weights as they are (``c_k = control_weight`` per squared
    control unit, ``w`` and ``r`` in 1/m², ``v`` in s²/rad²), for a task whose weights were
    tuned in those units. On the built-in arm (controls in [-1, 1], reaches of 15-48 cm over
    1.19 s) the defaults give ``c = 1``, ``w`` of 430-4400 1/m² and ``v = 1.4``, next to the
    raw ``1, 1000, 1`` the arm was tuned with.

    **Reaching means reaching.** ``tolerance`` (default 1 cm) is the final-position
    requirement: :class:`~ppl_ige.planning.ilqg.ILQG` raises the final weight ``w`` of a goal
    whose site stops farther than that and plans it again (:meth:`reinforced`), reports
    per goal whether it was reached (``Plan.reached``), and warns about the goals that
    were not; :meth:`out_of_reach` finds targets beyond the arm's span or past its joint
    limits (bounded inverse kinematics, :mod:`ppl_ige.physics.reachability`) so they are
    reported as such.

    With ``arrival_frames`` ``a`` (one per goal), the position cost also runs over the hold
    ``a <= t < T``: a reach that arrives by frame ``a`` and stays at the target to the end,

    .. math::

        J_a = J + \\sum_{a \\le t < T} h \\lVert p(x_t) - g \\rVert^2,

    so that a goal's movement time can be set per goal (e.g. by Fitts' law,
    ``models/reaching``). ``a = T`` adds nothing, and ``arrival_frames=None`` (the
    default) is the plain cost above. The derivatives stay Gauss-Newton with the same
    per-state weights. ``h = hold_weight / d²`` (scaled as ``w``).

    :param site: the site that reaches (``"hand"``).
    :param targets: ``(*batch, 3)``, one target per goal.
    :param control_weight: weight of the controls (scaled by ``1/s_k²``), > 0.
    :param position_weight: weight of the final distance to the target (scaled by ``1/d²``).
    :param velocity_weight: weight of the final joint velocities (scaled by ``τ²``).
    :param running_position_weight: weight of the distance at every step before the last.
    :param arrival_frames: ``a``, int array broadcastable to the batch shape: the state index
        (frame) by which each goal's site is at its target, to be held there to the final
        state; ``0 <= a <= T``. None: no hold (the plain cost).
    :param hold_weight: weight per state of the hold; None: ``position_weight``.
    :param scaling: ``"body"`` (default, the scales above) or ``"none"`` (raw weights).
    :param tolerance: the final-position requirement in metres (default 0.01); None: none.
    :param reference_skip: for a body without actuator gravity compensation, ``∂u_g/∂q``
        (``2 nv`` gravity compensations a state) is evaluated every this many steps and
        interpolated in between, as the dynamics' derivatives are: 1 gives exact derivatives
        and the exact optimum of the cost; 8 (default) is several times faster on a body like
        gymnasium's humanoid and moves the optimum by a few mrad.
    """

    gauss_newton = True  # every Hessian is PSD and l_uu > 0: Q_uu is always positive definite

    def __init__(
        self,
        site: str = "hand",
        targets=None,
        control_weight: float = 1.0,
        position_weight: float = 100.0,
        velocity_weight: float = 1.0,
        running_position_weight: float = 0.0,
        arrival_frames=None,
        hold_weight: float | None = None,
        *,
        scaling: str = "body",
        tolerance: float | None = 0.01,
        reference_skip: int = 8,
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
        if int(reference_skip) != reference_skip or reference_skip < 1:
            raise ValueError(f"reference_skip must be an integer >= 1, got {reference_skip}")
        if scaling not in ("body", "none"):
            raise ValueError(f"scaling must be 'body' or 'none', got {scaling!r}")
        if tolerance is not None and not (np.isfinite(tolerance) and tolerance > 0):
            raise ValueError(f"tolerance must be a positive distance in metres or None, got {tolerance}")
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
        self.scaling = scaling
        self.tolerance = None if tolerance is None else float(tolerance)
        self.reference_skip = int(reference_skip)
        self._flat = targets.reshape(-1, 3)
        self._flat_arrival = None if arrival_frames is None else arrival_frames.reshape(-1)
        self._final_factor = None  # (N,) per flat goal, set by reinforced()
        self._control_scales = {}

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
            self.scaling,
            self.tolerance,
            self.reference_skip,
        )
        if self._final_factor is not None:
            key += (self._final_factor,)
        if self.arrival_frames is None:
            return key
        return key + (self.arrival_frames, self.hold_weight)

    def __repr__(self):
        return f"ReachTask(site={self.site!r}, batch_shape={self.batch_shape}, scaling={self.scaling!r})"

    def with_targets(self, targets, arrival_frames=None) -> "ReachTask":
        """The same cost for other targets (and arrival frames)."""
        return ReachTask(
            self.site,
            targets,
            self.control_weight,
            self.position_weight,
            self.velocity_weight,
            self.running_position_weight,
            arrival_frames,
            self.hold_weight,
            scaling=self.scaling,
            tolerance=self.tolerance,
            reference_skip=self.reference_skip,
        )

    def __getitem__(self, index) -> "ReachTask":
        """The task for a sub-batch of goals (numpy indexing over the batch dims)."""
        t = self.targets[index]
        if t.ndim == 0 or t.shape[-1] != 3:
            raise IndexError("index must select goals, not coordinates")
        sub = self.with_targets(t, None if self.arrival_frames is None else self.arrival_frames[index])
        if self._final_factor is not None:
            sub._final_factor = self._final_factor.reshape(self.batch_shape)[index].reshape(-1)
        return sub

    def reinforced(self, factors) -> "ReachTask":
        """The task with each goal's final-state weights multiplied by ``factors``.

        :param factors: (N,) one positive factor per flat goal (on top of earlier ones).
        :returns: a new task; this one is unchanged.
        """
        f = np.broadcast_to(np.asarray(factors, dtype=float), (len(self._flat),))
        if not np.all(np.isfinite(f) & (f > 0)):
            raise ValueError("reinforcement factors must be finite and positive")
        out = self.with_targets(self.targets, self.arrival_frames)
        out._final_factor = f.copy() if self._final_factor is None else self._final_factor * f
        return out

    def validate(self, body) -> None:
        body.site_id(self.site)
        if body.nu == 0:
            raise ValueError(f"{body.name} has no actuators: there is nothing to plan")
        a = self.arrival_frames
        if a is not None and a.size and a.max() > body.horizon:
            raise ValueError(
                f"arrival_frames must be <= the body's horizon of {body.horizon} steps, "
                f"got max {self.arrival_frames.max()}"
            )

    def out_of_reach(self, body, x0, idx) -> np.ndarray:
        """How far each goal's target is from everything the site can reach: ``(N,)`` metres,
        0 within the tolerance (:func:`ppl_ige.physics.reachability.reachability`: bounded
        inverse kinematics over the actuated joints within their limits).

        :param x0: (N, nx) the goals' start states.
        """
        from ...physics.reachability import reachability

        idx = np.asarray(idx)
        tol = 0.01 if self.tolerance is None else self.tolerance
        out = np.zeros(len(idx))
        starts, which = np.unique(np.asarray(x0)[:, : body.nq], axis=0, return_inverse=True)
        for k, q0 in enumerate(starts):
            sel = np.flatnonzero(which.reshape(-1) == k)
            r = reachability(body.model, self.site, self._flat[idx[sel]], q0, tolerance=tol)
            out[sel] = np.where(r.reachable, 0.0, r.distance)
        return out

    # ------------------------------------------------------------------ weights
    def control_weights(self, body, T: int) -> np.ndarray:
        """``c_k``, the weight of each actuator's squared control, ``(nu,)`` (control scales at
        the body's start pose, so every goal and sub-batch of goals has the same ``c``)."""
        if self.scaling == "none":
            return np.full(body.nu, self.control_weight)
        key = (body.cache_key(), T)
        s = self._control_scales.get(key)
        if s is None:
            from ...physics.scales import control_scales

            s = self._control_scales[key] = control_scales(body.model, body.start[: body.nq], T * body.dt)
        return self.control_weight / s**2

    def velocity_weight_for(self, body, T: int) -> float:
        """``v``, the weight of the squared final joint velocities."""
        if self.scaling == "none":
            return self.velocity_weight
        return self.velocity_weight * (T * body.dt) ** 2

    def distance_scales(self, body, X0, idx) -> np.ndarray:
        """``1/d²`` per goal, ``(N,)`` (ones with ``scaling="none"``), times any reinforcement."""
        idx = np.asarray(idx)
        if self.scaling == "none":
            inv = np.ones(len(idx))
        else:
            p0 = body.site_positions(X0, self.site)[:, 0]
            d = np.linalg.norm(p0 - self._flat[idx], axis=-1)
            floor = 0.01 if self.tolerance is None else self.tolerance
            inv = 1.0 / np.maximum(d, floor) ** 2
        if self._final_factor is not None:
            inv = inv * self._final_factor[idx]
        return inv

    def position_weights(self, body, X0, T: int, idx) -> np.ndarray:
        """The weight of ``|p(x_t) - g|^2`` at every state ``t = 0..T`` of goals ``idx``: ``(N, T+1)``.

        ``r`` for ``t < T`` plus ``h`` over each goal's hold ``a <= t < T``; ``w`` at ``T``;
        all scaled by the goal's ``1/d²`` (:meth:`distance_scales`).
        """
        idx = np.asarray(idx)
        inv = self.distance_scales(body, X0, idx)
        w = np.full((len(idx), T + 1), self.running_position_weight)
        if self._flat_arrival is not None:
            a = self._flat_arrival[idx]
            if a.size and a.max() > T:
                raise ValueError(f"arrival_frames must be <= the horizon T={T}, got max {a.max()}")
            w += self.hold_weight * (np.arange(T + 1)[None, :] >= a[:, None])
        w[:, T] = self.position_weight
        return w * inv[:, None]

    @staticmethod
    def _first_weighted(W) -> int:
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

    def _reference_jacobian(self, body, Q) -> np.ndarray:
        """``∂u_g/∂q`` along poses ``Q (N, T, nq)``: ``(N, T, nu, nv)``, evaluated every
        ``reference_skip`` steps (and at the last) and interpolated linearly in between, as the
        dynamics' derivatives are (each evaluation costs ``2 nv`` gravity compensations)."""
        from ...physics.derivatives import interpolation_grid

        T = Q.shape[1]
        grid, left, right, w = interpolation_grid(T, self.reference_skip)
        G = body.gravity_compensation_jacobian(Q[:, grid])  # (N, G, nu, nv)
        return (1 - w)[None, :, None, None] * G[:, left] + w[None, :, None, None] * G[:, right]

    def cost(self, body, X, U, idx) -> np.ndarray:
        g = self._flat[np.asarray(idx)]
        T = U.shape[1]
        du = U
        ref = self._control_reference(body, X[:, :-1])
        if ref is not None:
            du = U - ref
        c = self.control_weights(body, T)
        J = np.einsum("ntu,u,ntu->n", du, c, du)
        v = X[:, -1, body.nq : body.nq + body.nv]
        J += self.velocity_weight_for(body, T) * np.einsum("nv,nv->n", v, v)
        W = self.position_weights(body, X[:, 0], T, idx)
        t0 = self._first_weighted(W)
        e = body.site_positions(X[:, t0:], self.site)[..., 0, :] - g[:, None]  # (N, T+1-t0, 3)
        J += np.einsum("nt,ntk,ntk->n", W[:, t0:], e, e)
        return J

    def error(self, body, xT, idx) -> np.ndarray:
        g = self._flat[np.asarray(idx)]
        return np.linalg.norm(body.site_positions(xT, self.site)[:, 0] - g, axis=-1)

    def derivatives(self, body, X, U, idx):
        N, T, nu = U.shape
        ndx, nq, nv = body.ndx, body.nq, body.nv
        g = self._flat[np.asarray(idx)]
        c = self.control_weights(body, T)
        wv = self.velocity_weight_for(body, T)
        lx = np.zeros((N, T + 1, ndx))
        lxx = np.zeros((N, T + 1, ndx, ndx))
        lux = np.zeros((N, T, nu, ndx))
        luu = np.broadcast_to(np.diag(2 * c), (N, T, nu, nu)).copy()
        ref = self._control_reference(body, X[:, :-1])
        if ref is None:
            lu = 2 * c * U
        else:
            G = self._reference_jacobian(body, X[:, :-1, :nq])  # (N, T, nu, nv)
            du = U - ref
            lu = 2 * c * du
            lx[:, :T, :nv] = -2 * np.einsum("ntuq,u,ntu->ntq", G, c, du)
            lux[:, :, :, :nv] = -2 * c[:, None] * G
            lxx[:, :T, :nv, :nv] = 2 * np.einsum("ntuq,u,ntur->ntqr", G, c, G)
        W = self.position_weights(body, X[:, 0], T, idx)
        times = slice(self._first_weighted(W), T + 1)
        P, Jac = body.site_jacobians(X[:, times], self.site)
        P, Jac = P[..., 0, :], Jac[..., 0, :, :]  # (N, t, 3), (N, t, 3, nv)
        w = W[:, times]
        e = P - g[:, None]
        lx[:, times, :nv] += 2 * w[:, :, None] * np.einsum("ntkq,ntk->ntq", Jac, e)
        lxx[:, times, :nv, :nv] += 2 * w[:, :, None, None] * np.einsum("ntkq,ntkr->ntqr", Jac, Jac)
        vT = X[:, -1, nq : nq + nv]
        lx[:, T, nv : 2 * nv] += 2 * wv * vT
        lxx[:, T, nv : 2 * nv, nv : 2 * nv] += 2 * wv * np.eye(nv)
        return lx, lu, lxx, luu, lux
