"""A task whose cost is exactly quadratic in the state and control (hold a pose, turn to an angle)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["QuadraticTask"]


@dataclass(frozen=True)
class QuadraticTask:
    """A cost quadratic in ``z = [x; u]``: running ``l_t = 1/2 (z - z*)' W (z - z*)`` for
    ``t < T`` and final ``l_T = 1/2 (x - x*)' W_T (x - x*)``.

    It follows the task protocol of :mod:`ppl_ige.planning.tasks` (``cost``, ``derivatives``,
    ``error``, ``goal_points``, ``validate``, ``batch_shape`` ``()``: one goal), so iLQG plans
    it, and adds :meth:`expansion`, the exact cost in absolute coordinates that
    :class:`ppl_ige.planning.local_models.LearnedLocalModels` uses as is: being exactly
    quadratic, its expansion about any point is the cost itself (no approximation in LQG).

    Its weights are explicit, in the state's and controls' own units (not scaled from the
    body, as :class:`~ppl_ige.planning.tasks.reach.ReachTask`'s are): a quadratic cost is
    written for one system, and the manipulation skills set theirs per skill.

    :param name: a label, part of the cache key.
    :param nx: and ``nu``: the body's state and control dimensions.
    :param horizon: T, in control steps.
    :param target: (nx + nu,) ``z*``.
    :param weights: (nx + nu,) the diagonal of ``W``.
    :param final_weights: (nx,) the diagonal of ``W_T``.
    :param goal: the goal the task stands for (e.g. ``(direction, angle)``), part of the cache key.
    """

    name: str
    nx: int
    nu: int
    horizon: int
    target: np.ndarray = field(repr=False)
    weights: np.ndarray = field(repr=False)
    final_weights: np.ndarray = field(repr=False)
    goal: tuple = ()

    gauss_newton = True

    def cache_key(self):
        """The key for ``ige.handlers.cache``."""
        return (self.name, self.horizon, self.target, self.weights, self.final_weights, self.goal)

    @property
    def batch_shape(self) -> tuple:
        """``()``: one goal."""
        return ()

    def validate(self, body) -> None:
        """Raise ``ValueError`` unless the task's dimensions match ``body``'s.

        :param body: anything with ``nx`` and ``nu``.
        """
        if (body.nx, body.nu) != (self.nx, self.nu):
            raise ValueError(
                f"{self.name}: task is for nx={self.nx}, nu={self.nu}; body has nx={body.nx}, nu={body.nu}"
            )
        if getattr(body, "ndx", body.nx) != body.nx:
            raise ValueError(f"{self.name}: a quadratic cost in x needs a body of hinges and slides "
                             f"(nq == nv); {body!r} has quaternion joints")

    def costs(self, states, controls) -> np.ndarray:
        """Per-step costs ``l_0 .. l_T``.

        :param states: (..., T+1, nx) states.
        :param controls: (..., T, nu) controls.
        :returns: (..., T+1) costs, the last the final cost.
        """
        states, controls = np.asarray(states, float), np.asarray(controls, float)
        z = np.concatenate([states[..., :-1, :], controls], axis=-1) - self.target
        running = 0.5 * np.einsum("...i,i,...i->...", z, self.weights, z)
        e = states[..., -1, :] - self.target[: self.nx]
        final = 0.5 * np.einsum("...i,i,...i->...", e, self.final_weights, e)
        return np.concatenate([running, final[..., None]], axis=-1)

    def total_cost(self, states, controls) -> np.ndarray:
        """Total cost (...,) of trajectories: states (..., T+1, nx), controls (..., T, nu)."""
        return self.costs(states, controls).sum(-1)

    def cost(self, body, X, U, idx=None) -> np.ndarray:
        """Total cost (N,) of X (N, T+1, nx), U (N, T, nu) (the task protocol; ``idx`` unused)."""
        return self.total_cost(X, U)

    def derivatives(self, body, X, U, idx=None):
        """The cost's derivatives along X (N, T+1, nx), U (N, T, nu) (the task protocol).

        :returns: ``(lx, lu, lxx, luu, lux)``, shapes (N, T+1, nx), (N, T, nu),
            (N, T+1, nx, nx), (N, T, nu, nu), (N, T, nu, nx); index T is the final cost.
        """
        X, U = np.asarray(X, float), np.asarray(U, float)
        N, T, nx, nu = U.shape[0], U.shape[1], self.nx, self.nu
        wx, wu = self.weights[:nx], self.weights[nx:]
        lx = np.empty((N, T + 1, nx))
        lx[:, :T] = wx * (X[:, :T] - self.target[:nx])
        lx[:, T] = self.final_weights * (X[:, T] - self.target[:nx])
        lu = wu * (U - self.target[nx:])
        lxx = np.empty((N, T + 1, nx, nx))
        lxx[:, :T] = np.diag(wx)
        lxx[:, T] = np.diag(self.final_weights)
        luu = np.broadcast_to(np.diag(wu), (N, T, nu, nu)).copy()
        lux = np.zeros((N, T, nu, nx))
        return lx, lu, lxx, luu, lux

    def error(self, body, xT, idx=None) -> np.ndarray:
        """Distance of final states from the goal over the positions the final cost weighs.

        :param body: the body (its ``nq``).
        :param xT: (N, nx) final states.
        :returns: (N,) the Euclidean distance over the weighted ``qpos`` coordinates.
        """
        e = (np.asarray(xT, float) - self.target[: self.nx]) * (self.final_weights > 0)
        return np.linalg.norm(e[..., : body.nq], axis=-1)

    def goal_points(self, idx) -> np.ndarray:
        """(N, nx) the target state, once per index in ``idx``."""
        return np.tile(self.target[: self.nx], (len(np.atleast_1d(idx)), 1))

    def expansion(self):
        """The cost in absolute coordinates, ``l_t(z) = 1/2 z'C_t z + c_t'z + c0_t`` (exact).

        Returns ``C`` (T+1, nz, nz), ``c`` (T+1, nz) and ``c0`` (T+1,) with ``nz = nx + nu``;
        the final row's control block is zero.
        """
        nz = self.nx + self.nu
        C = np.zeros((self.horizon + 1, nz, nz))
        c = np.zeros((self.horizon + 1, nz))
        C[:-1] = np.diag(self.weights)
        c[:-1] = -self.weights * self.target
        C[-1, : self.nx, : self.nx] = np.diag(self.final_weights)
        c[-1, : self.nx] = -self.final_weights * self.target[: self.nx]
        c0 = np.full(self.horizon + 1, 0.5 * np.sum(self.weights * self.target**2))
        c0[-1] = 0.5 * np.sum(self.final_weights * self.target[: self.nx] ** 2)
        return C, c, c0
