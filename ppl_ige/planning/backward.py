"""The iLQG backward pass: a time-varying Riccati recursion on the local quadratic model."""

from __future__ import annotations

import numpy as np

from .box_qp import box_qp

__all__ = ["backward_pass"]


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
    gains' ``Q_uu`` and ``Q_ux``; the value update uses the unregularized ``Q`` (iLQG.m).

    Each step works on the quadratic form over ``z = [dx; 1; du]``,
    ``H = l_H + F^T V F`` with ``F = [[A, 0, B], [0, 1, 0]]`` and
    ``V = [[V_xx, V_x], [V_x^T, .]]``, whose blocks are ``Q_xx, Q_x, Q_ux, Q_u, Q_uu``;
    ``[K k] = -(Q_uu + reg)^{-1} [Q_ux Q_u]`` and ``V = M^T H M`` with
    ``M = [[I, 0], [0, 1], [K, k]]`` (Tassa's ``V_x``, ``V_xx`` updates in one product).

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
    na = nx + 1
    nz = na + nu
    F = np.zeros((N, T, na, nz))
    F[:, :, :nx, :nx] = A
    F[:, :, :nx, na:] = B
    F[:, :, nx, nx] = 1.0
    FT = np.swapaxes(F, -1, -2)
    lH = np.zeros((N, T, nz, nz))
    lH[:, :, :nx, :nx] = lxx[:, :T]
    lH[:, :, na:, :nx] = lux
    lH[:, :, :nx, na:] = np.swapaxes(lux, -1, -2)
    lH[:, :, na:, na:] = luu
    lH[:, :, nx, :nx] = lx[:, :T]
    lH[:, :, :nx, nx] = lx[:, :T]
    lH[:, :, nx, na:] = lu
    lH[:, :, na:, nx] = lu
    if regularization == "control":
        reg_uu = np.broadcast_to((lam[:, None, None] * np.eye(nu))[:, None], (N, T, nu, nu))
        reg_ux = None
    elif regularization == "state":
        BT = np.swapaxes(B, -1, -2)
        reg_uu = lam[:, None, None, None] * (BT @ B)
        reg_ux = np.zeros((N, T, nu, na))
        reg_ux[..., :nx] = lam[:, None, None, None] * (BT @ A)
    else:
        raise ValueError(f"regularization must be 'control' or 'state', got {regularization!r}")
    Kk = np.empty((N, T, nu, na))
    Qu_uu = np.empty((N, T, nu, 1 + nu))
    ok = ~broken
    M = np.zeros((N, nz, na))
    M[:, :na, :] = np.eye(na)
    MT = np.swapaxes(M, -1, -2)
    V = np.zeros((N, na, na))
    V[:, :nx, :nx] = lxx[:, T]
    V[:, :nx, nx] = V[:, nx, :nx] = lx[:, T]
    for t in range(T - 1, -1, -1):
        H = lH[:, t] + FT[:, t] @ V @ F[:, t]
        Quu_r = H[:, na:, na:] + reg_uu[:, t]
        if check:
            try:
                np.linalg.cholesky(Quu_r)
            except np.linalg.LinAlgError:
                bad = np.linalg.eigvalsh(Quu_r)[:, 0] <= 0
                ok &= ~bad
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
        V = MT @ H @ M
        V += np.swapaxes(V, -1, -2)
        V *= 0.5
    K, k = Kk[..., :nx], Kk[..., nx]
    Qu, Quu = Qu_uu[..., 0], Qu_uu[..., 1:]
    dV = np.stack([np.einsum("nti,nti->n", k, Qu), 0.5 * np.einsum("nti,ntij,ntj->n", k, Quu, k)], axis=-1)
    return k, K, dV, ok
