"""The engine's one Riccati backward pass (:func:`riccati_sweep`) and iLQG's use of it
(:func:`backward_pass`) on the local quadratic model."""

from __future__ import annotations

import numpy as np

from ..linalg import symmetrized
from .box_qp import box_qp

__all__ = ["backward_pass", "riccati_sweep", "augmented_dynamics", "augmented_costs"]


def _without_non_finite(A, B, lx, lu, lxx, luu, lux):
    """The inputs with every goal whose derivatives are not all finite (an unstable rollout)
    replaced by a harmless problem (zero dynamics and costs, ``l_uu = I``), and which goals
    those were, ``(N,)`` bool."""
    arrays = (A, B, lx, lu, lxx, luu, lux)
    broken = np.zeros(B.shape[0], dtype=bool)
    for a in arrays:
        broken |= ~np.isfinite(a).reshape(a.shape[0], -1).all(-1)
    if not broken.any():
        return (*arrays, broken)
    safe = [np.where(broken.reshape(-1, *(1,) * (a.ndim - 1)), 0.0, a) for a in arrays]
    safe[5] = np.where(broken[:, None, None, None], np.eye(B.shape[-1]), safe[5])
    return (*safe, broken)


def backward_pass(A, B, lx, lu, lxx, luu, lux, lam, regularization="control", check=True, bounds=None):
    """The iLQG backward pass (Todorov & Li 2005), vectorized over a batch of N problems.

    Regularization (Tassa, Erez & Todorov 2012): ``regularization="control"`` solves with
    ``Q_uu + lam I`` (Tassa's iLQG.m, regType 1), ``"state"`` with ``V_xx + lam I`` in the
    gains' ``Q_uu`` and ``Q_ux``; the value update uses the unregularized ``Q`` (iLQG.m). The
    recursion itself is :func:`riccati_sweep` on the deviations' dynamics ``F = [[A, 0, B], [0, 1, 0]]``.

    :param A: (N, T, nx, nx) ``∂f/∂x``.
    :param B: (N, T, nx, nu) ``∂f/∂u``.
    :param lx, lu: cost gradients (N, T+1, nx), (N, T, nu); index T of the state terms is
        the terminal cost.
    :param lxx, luu, lux: cost Hessians (N, T+1, nx, nx), (N, T, nu, nu), (N, T, nu, nx).
    :param lam: (N,) the Levenberg-Marquardt parameter.
    :param regularization: ``"control"`` or ``"state"``.
    :param check: test every ``Q_uu + reg`` for positive definiteness; False skips it (safe
        for Gauss-Newton costs with ``l_uu > 0``, where every ``Q_uu`` is positive definite).
    :param bounds: None, or ``(lower, upper)`` (N, T, nu) bounds on the control step
        ``u_lo - U_t``, ``u_hi - U_t``: where the unconstrained step leaves them, ``k`` and
        ``K`` come from the box-constrained QP (:func:`~ppl_ige.planning.box_qp.box_qp`,
        control-limited DDP, Tassa, Mansard & Todorov 2014).
    :returns: ``k`` (N, T, nu), ``K`` (N, T, nu, nx), ``dV`` (N, 2) (the expected reduction
        is ``-alpha dV_1 - alpha^2 dV_2``) and ``ok`` (N,), False where some ``Q_uu + reg``
        was not positive definite or a derivative was not finite.
    """
    N, T, nx, nu = B.shape
    A, B, lx, lu, lxx, luu, lux, broken = _without_non_finite(A, B, lx, lu, lxx, luu, lux)
    F = augmented_dynamics(A, B)
    lH = augmented_costs(lxx[:, :T], lux, luu, lx[:, :T], lu)
    V = augmented_costs(lxx[:, T], None, None, lx[:, T], None)
    if regularization == "control":
        reg_uu = np.broadcast_to((lam[:, None, None] * np.eye(nu))[:, None], (N, T, nu, nu))
        reg_ux = None
    elif regularization == "state":
        BT = np.swapaxes(B, -1, -2)
        reg_uu = lam[:, None, None, None] * (BT @ B)
        reg_ux = np.zeros((N, T, nu, nx + 1))
        reg_ux[..., :nx] = lam[:, None, None, None] * (BT @ A)
    else:
        raise ValueError(f"regularization must be 'control' or 'state', got {regularization!r}")
    Kk, Qu_uu, ok = riccati_sweep(F, lH, V, reg_uu, reg_ux, check, bounds)
    K, k = Kk[..., :nx], Kk[..., nx]
    Qu, Quu = Qu_uu[..., 0], Qu_uu[..., 1:]
    dV = np.stack([np.einsum("nti,nti->n", k, Qu), 0.5 * np.einsum("nti,ntij,ntj->n", k, Quu, k)], axis=-1)
    return k, K, dV, ok & ~broken


def augmented_dynamics(A, B, f=None):
    """``F = [[A, f, B], [0, 1, 0]]`` (..., nx + 1, nx + 1 + nu): ``x' = A x + f + B u`` on ``z = [x; 1; u]``.

    :param A: (..., nx, nx); ``B``: (..., nx, nu); ``f``: (..., nx) or None (no affine term).
    """
    *b, nx, nu = B.shape
    F = np.zeros((*b, nx + 1, nx + 1 + nu))
    F[..., :nx, :nx] = A
    F[..., :nx, nx + 1:] = B
    if f is not None:
        F[..., :nx, nx] = f
    F[..., nx, nx] = 1.0
    return F


def augmented_costs(lxx, lux, luu, lx, lu):
    """The quadratic form ``H`` over ``z = [x; 1; u]`` with ``z'Hz / 2 = x'l_xx x / 2 + u'l_ux x +
    u'l_uu u / 2 + l_x'x + l_u'u`` (the constant left out); without ``lux``, ``luu``, ``lu``: the
    form over ``[x; 1]`` of a terminal cost.

    :param lxx: (..., nx, nx); ``lux`` (..., nu, nx); ``luu`` (..., nu, nu); ``lx`` (..., nx);
        ``lu`` (..., nu).
    """
    nx = lxx.shape[-1]
    nu = 0 if luu is None else luu.shape[-1]
    H = np.zeros((*lxx.shape[:-2], nx + 1 + nu, nx + 1 + nu))
    H[..., :nx, :nx] = lxx
    H[..., nx, :nx] = H[..., :nx, nx] = lx
    if nu:
        na = nx + 1
        H[..., na:, :nx] = lux
        H[..., :nx, na:] = np.swapaxes(lux, -1, -2)
        H[..., na:, na:] = luu
        H[..., nx, na:] = H[..., na:, nx] = lu
    return H


def riccati_sweep(F, lH, V, reg_uu=None, reg_ux=None, check=True, bounds=None, stop=False):
    """The time-varying Riccati recursion, backwards over T steps, for N problems at once: the one
    backward pass of the engine (iLQG's :func:`backward_pass`, the learned local models' LQG).

    On ``z = [x; 1; u]`` (``na = nx + 1``, ``nz = na + nu``) with dynamics ``[x'; 1] = F_t z`` and
    stage costs ``z'lH_t z / 2``, from the terminal value ``[x; 1]'V[x; 1] / 2``: ``H = lH_t + FᵀVF``
    holds ``Q_xx, Q_x, Q_ux, Q_u, Q_uu``; ``[K k] = -(Q_uu + reg_uu)⁻¹ ([Q_ux Q_u] + reg_ux)`` and
    ``V = MᵀHM`` with ``M = [[I, 0], [0, 1], [K, k]]`` (Tassa, Erez & Todorov 2012's ``V_x``,
    ``V_xx`` updates in one product), symmetrized.

    :param F: (N, T, na, nz); ``lH``: (N, T, nz, nz); ``V``: (N, na, na).
    :param reg_uu: None or (N, T, nu, nu) added to ``Q_uu`` for the gains; ``reg_ux``: None or
        (N, T, nu, na) added to ``[Q_ux Q_u]``.
    :param check: test every ``Q_uu + reg_uu`` for positive definiteness (a failing problem
        continues with ``I`` and is flagged).
    :param stop: return at the first ``Q_uu`` that is not positive definite (``ok`` False; the
        gains of the steps not reached are left unset).
    :param bounds: None, or ``(lower, upper)`` (N, T, nu) bounds on ``k`` (box-constrained QP).
    :returns: ``Kk`` (N, T, nu, na) the gains ``[K k]``, ``Qu_uu`` (N, T, nu, 1 + nu) the
        unregularized ``[Q_u Q_uu]``, and ``ok`` (N,).
    """
    N, T, na, nz = F.shape
    nx, nu = na - 1, nz - na
    FT = np.swapaxes(F, -1, -2)
    Kk = np.empty((N, T, nu, na))
    Qu_uu = np.empty((N, T, nu, 1 + nu))
    ok = np.ones(N, dtype=bool)
    M = np.zeros((N, nz, na))
    M[:, :na, :] = np.eye(na)
    MT = np.swapaxes(M, -1, -2)
    for t in range(T - 1, -1, -1):
        H = lH[:, t] + FT[:, t] @ V @ F[:, t]
        Quu_r = H[:, na:, na:] if reg_uu is None else H[:, na:, na:] + reg_uu[:, t]
        if check:
            try:
                np.linalg.cholesky(Quu_r)
            except np.linalg.LinAlgError:
                bad = np.linalg.eigvalsh(Quu_r)[:, 0] <= 0
                ok &= ~bad
                if stop:
                    return Kk, Qu_uu, ok
                Quu_r = np.where(bad[:, None, None], np.eye(nu), Quu_r)
        rhs = H[:, na:, :na] if reg_ux is None else H[:, na:, :na] + reg_ux[:, t]
        np.negative(np.linalg.inv(Quu_r) @ rhs, out=M[:, na:, :])  # inv: 6x6 SPD, faster than solve
        if bounds is not None:
            lo, hi = bounds[0][:, t], bounds[1][:, t]
            k_t = M[:, na:, nx]
            out = np.flatnonzero(((k_t < lo - 1e-12) | (k_t > hi + 1e-12)).any(-1))
            if len(out):
                k_box, K_box, _ = box_qp(Quu_r[out], rhs[out, :, nx], rhs[out, :, :nx], lo[out], hi[out])
                M[out, na:, :nx] = K_box
                M[out, na:, nx] = k_box
        Kk[:, t] = M[:, na:, :]
        Qu_uu[:, t] = H[:, na:, nx:]
        V = symmetrized(MT @ H @ M)
    return Kk, Qu_uu, ok
