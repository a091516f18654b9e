"""A body's linearized dynamics ``δx_{t+1} ≈ A_t δx_t + B_t δu_t`` by MuJoCo's finite differences.

``A`` and ``B`` act on tangent-space deviations (``ndx = 2 nv + na`` coordinates,
:mod:`.tangent`), as ``mujoco.mjd_transitionFD`` computes them.

``mjd_transitionFD`` does not support the RK4 integrator. For a model that uses it the
derivatives come from a twin of the model that differs only in its integrator (Euler,
same timestep; :func:`derivative_model`): rollouts still step the model as written, and
the derivatives are those of the first-order method, which differ from RK4's by
``O(dt²)`` per step (tested against finite differences of RK4 steps).

``mujoco.mjd_transitionFD`` gives one substep's ``A, B``; a control step of ``frame_skip``
substeps chains them (``A = Π A_s``, ``B = Σ (Π_{later} A) B_s``). Along a trajectory the
derivatives may be computed every ``derivative_skip`` steps and interpolated linearly in
between, as MuJoCo MPC does (:func:`interpolation_grid`).
"""

from __future__ import annotations

import copy

import mujoco
import numpy as np

from .workspace import finite_difference_pool

__all__ = ["Derivatives", "interpolation_grid", "derivative_model"]


def derivative_model(model: mujoco.MjModel) -> mujoco.MjModel:
    """The model ``mjd_transitionFD`` differentiates: ``model`` itself, or for an RK4 model a
    copy with the Euler integrator (the same timestep and everything else)."""
    if model.opt.integrator != mujoco.mjtIntegrator.mjINT_RK4:
        return model
    twin = copy.copy(model)
    twin.opt.integrator = mujoco.mjtIntegrator.mjINT_EULER
    return twin


def interpolation_grid(T: int, skip: int):
    """Grid steps and linear-interpolation weights for derivatives computed every ``skip`` steps.

    Derivatives are computed at steps ``grid`` (every ``skip``-th step and always the last,
    ``T - 1``); step ``t`` takes ``(1 - w[t]) D[left[t]] + w[t] D[right[t]]`` (MuJoCo MPC's
    ``derivative_skip``).

    :param T: the horizon (number of steps).
    :param skip: the grid spacing, >= 1.
    :returns: ``(grid, left, right, w)``: ``grid`` (G,) steps; ``left``, ``right`` (T,) indices
        into ``grid``; ``w`` (T,) weights.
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


class Derivatives:
    """Linearization of a :class:`~ppl_ige.physics.world.Body`'s dynamics (a mixin).

    Uses the body's ``_fd_model`` (:func:`derivative_model`) and its workspace ``_fd_ws``, ``nx, ndx, nu``,
    ``frame_skip``, ``threads``
    and ``_set``, ``_check_x``, ``_check_u`` (:class:`~ppl_ige.physics.simulation.Simulation`).
    """

    def _transition_fd(self, d, x, u, A, B, eps, centered):
        """Write ``A, B`` of one control step at ``(x, u)`` (chained over ``frame_skip`` substeps).

        The constraint solver starts cold (``_set`` zeroes the warm start), so the differences
        do not depend on what this thread's ``MjData`` computed before.
        """
        self._set(d, x, u)
        if self.frame_skip == 1:
            mujoco.mjd_transitionFD(self._fd_model, d, eps, centered, A, B, None, None)
            return
        As, Bs = np.empty_like(A), np.empty_like(B)
        A[:] = np.eye(self.ndx)
        B[:] = 0.0
        for _ in range(self.frame_skip):
            mujoco.mjd_transitionFD(self._fd_model, d, eps, centered, As, Bs, None, None)
            A[:] = As @ A
            B[:] = As @ B + Bs
            mujoco.mj_step(self._fd_model, d)

    def linearize(
        self,
        X,
        U,
        derivative_skip: int = 1,
        threads: int | None = None,
        eps: float = 1e-6,
        centered: bool = False,
    ):
        """Linearized dynamics ``δx_{t+1} ≈ A_t δx_t + B_t δu_t`` along a trajectory (tangent space).

        By ``mujoco.mjd_transitionFD`` on a thread pool (the call releases the GIL).
        Identical ``(x, u)`` points (a start held still, goals sharing a first guess) are
        differenced once.

        :param X: (..., T+1, nx) or (..., T, nx) states.
        :param U: (..., T, nu) controls.
        :param derivative_skip: k: derivatives every k steps (and at the last), interpolated
            linearly in between (:func:`interpolation_grid`).
        :param threads: finite-difference threads (default: the body's).
        :param eps: finite-difference step.
        :param centered: centred differences (default forward).
        :returns: ``A`` (..., T, ndx, ndx), ``B`` (..., T, ndx, nu).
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
        nd = self.ndx
        Ap = np.empty((P, nd, nd))
        Bp = np.empty((P, nd, self.nu))
        nthread = max(1, min(threads or self.threads, P // 8 + 1))

        def run(chunk):
            d = self._fd_ws.data()
            for p in chunk:
                self._transition_fd(
                    d, points[p, : self.nx], points[p, self.nx :], Ap[p], Bp[p], eps, centered
                )

        if nthread == 1:
            run(range(P))
        else:
            list(finite_difference_pool(nthread).map(run, [range(k, P, nthread) for k in range(nthread)]))
        Ag = Ap[inverse.reshape(-1)].reshape(N, G, nd, nd)
        Bg = Bp[inverse.reshape(-1)].reshape(N, G, nd, self.nu)
        if G == T:
            A, B = Ag, Bg
        else:
            W = np.zeros((T, G))  # row t: the interpolation weights of step t on the grid
            np.add.at(W, (np.arange(T), left), 1.0 - w)
            np.add.at(W, (np.arange(T), right), w)
            A = (W @ Ag.reshape(N, G, -1)).reshape(N, T, nd, nd)
            B = (W @ Bg.reshape(N, G, -1)).reshape(N, T, nd, self.nu)
        return A.reshape(*batch, T, nd, nd), B.reshape(*batch, T, nd, self.nu)
