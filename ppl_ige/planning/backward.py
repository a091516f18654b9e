"""The engine's one Riccati backward pass (:func:`riccati_sweep`) and iLQG's use of it
(:func:`backward_pass`) on the local quadratic model."""

from __future__ import annotations

import numpy as np

from ..linalg import symmetrized
from .box_qp import box_qp

__all__ = ["backward_pass", "riccati_sweep", "augmented_dynamics", "augmented_costs", "cholesky_inverse"]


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


def riccati_sweep(F, lH, V, reg_uu=None, reg_ux=None, check=True, bounds=None, stop=False, order="joint"):
    """The time-varying Riccati recursion, backwards over T steps, for N problems at once: the one
    backward pass of the engine (iLQG's :func:`backward_pass`, the learned local models' LQG).

    On ``z = [x; 1; u]`` (``na = nx + 1``, ``nz = na + nu``) with dynamics ``[x'; 1] = F_t z`` and
    stage costs ``z'lH_t z / 2``, from the terminal value ``[x; 1]'V[x; 1] / 2``: ``H = lH_t + FᵀVF``
    holds ``Q_xx, Q_x, Q_ux, Q_u, Q_uu``; ``[K k] = -(Q_uu + reg_uu)⁻¹ ([Q_ux Q_u] + reg_ux)`` and
    ``V = MᵀHM`` with ``M = [[I, 0], [0, 1], [K, k]]`` (Tassa, Erez & Todorov 2012's ``V_x``,
    ``V_xx`` updates in one product), symmetrized.

    ``order`` picks the order of the floating-point operations, not the recursion (the two agree to
    round-off, about 1e-16 relative): ``"joint"`` (iLQG's) forms ``H`` and ``V`` as the products over
    ``[x; 1; u]`` above and the gains from LAPACK's inverse; ``"blocks"`` (the learned local models',
    Levine & Abbeel 2014 Eq. 2-3, as that pass was written before it was this one) works on ``[x; u]``
    with ``F_t = [A B]``, ``f_t``: ``Q_zz = sym(l_zz + FᵀV_xx F)``, ``q_z = l_z + FᵀV_xx f + Fᵀv_x``,
    the inverse from the Cholesky factor ``L`` of ``Q_uu + reg_uu`` (``L⁻ᵀL⁻¹``), ``K`` and ``k``
    apart, ``V_xx = sym(Q_xx + Q_uxᵀK)``, ``v_x = q_x + Q_uxᵀk``. The learned local models amplify
    round-off over their iterations (a 4e-16 change moves the ADROIT benchmark's costs by 0.5), so
    each caller keeps its order and its numbers. In ``"blocks"`` ``lH``'s x-u block may differ from
    the transpose of its u-x block (``l_zz`` as computed; ``Q_zz`` is symmetrized after the sum), and
    ``reg_uu``, ``reg_ux`` and ``bounds`` must be None: its shortened value update equals ``MᵀHM``
    only for the unregularized, unconstrained gains.

    :param F: (N, T, na, nz); ``lH``: (N, T, nz, nz); ``V``: (N, na, na).
    :param reg_uu: None or (N, T, nu, nu) added to ``Q_uu`` for the gains; ``reg_ux``: None or
        (N, T, nu, na) added to ``[Q_ux Q_u]``.
    :param check: test every ``Q_uu + reg_uu`` for positive definiteness (a failing problem
        continues with ``I`` and is flagged): by its smallest eigenvalue in ``"joint"``; in
        ``"blocks"`` by its Cholesky factor, which that order always computes.
    :param stop: return at the first ``Q_uu`` that is not positive definite (``ok`` False; the
        gains of the steps not reached are left unset).
    :param bounds: None, or ``(lower, upper)`` (N, T, nu) bounds on ``k`` (box-constrained QP).
    :param order: ``"joint"`` or ``"blocks"``.
    :returns: ``Kk`` (N, T, nu, na) the gains ``[K k]``, ``Qu_uu`` (N, T, nu, 1 + nu) the
        unregularized ``[Q_u Q_uu]``, and ``ok`` (N,).
    """
    if order not in ("joint", "blocks"):
        raise ValueError(f"order must be 'joint' or 'blocks', got {order!r}")
    if order == "blocks" and not (reg_uu is None and reg_ux is None and bounds is None):
        raise ValueError("order='blocks' takes no reg_uu, reg_ux or bounds (its value update assumes none)")
    N, T, na, nz = F.shape
    nx, nu = na - 1, nz - na
    Kk = np.empty((N, T, nu, na))
    Qu_uu = np.empty((N, T, nu, 1 + nu))
    ok = np.ones(N, dtype=bool)
    M = np.zeros((N, nz, na))  # [[I, 0], [0, 1], [K, k]]: the gains are written into its last rows
    M[:, :na, :] = np.eye(na)
    if order == "blocks":
        V = (np.ascontiguousarray(V[:, :nx, :nx]), V[:, :nx, nx].copy())
        blocks = _blocks(F, lH)
    for t in range(T - 1, -1, -1):
        if order == "joint":
            reg = (None if reg_uu is None else reg_uu[:, t], None if reg_ux is None else reg_ux[:, t])
            box = None if bounds is None else (bounds[0][:, t], bounds[1][:, t])
            Qu, Quu, bad, V_next = _step_joint(F[:, t], lH[:, t], V, M, reg, check, box)
        else:
            Qu, Quu, bad, V_next = _step_blocks(*(b[:, t] for b in blocks), V, M)
        ok &= ~bad
        if stop and bad.any():
            return Kk, Qu_uu, ok
        Kk[:, t] = M[:, na:, :]
        Qu_uu[:, t, :, 0], Qu_uu[:, t, :, 1:] = Qu, Quu
        V = V_next
    return Kk, Qu_uu, ok


def _step_joint(Ft, lHt, V, M, reg, check, box):
    """One step of :func:`riccati_sweep` in the ``"joint"`` order: the gains written into ``M``'s
    last rows; returns ``Q_u`` (N, nu), ``Q_uu`` (N, nu, nu), which problems' ``Q_uu + reg`` was not
    positive definite (N,) and the next value (N, na, na)."""
    na = Ft.shape[-2]
    nx = na - 1
    H = lHt + np.swapaxes(Ft, -1, -2) @ V @ Ft
    Quu_r = H[:, na:, na:] if reg[0] is None else H[:, na:, na:] + reg[0]
    bad = np.zeros(len(H), dtype=bool)
    if check:
        try:
            np.linalg.cholesky(Quu_r)
        except np.linalg.LinAlgError:
            bad = np.linalg.eigvalsh(Quu_r)[:, 0] <= 0
            Quu_r = np.where(bad[:, None, None], np.eye(Quu_r.shape[-1]), Quu_r)
    rhs = H[:, na:, :na] if reg[1] is None else H[:, na:, :na] + reg[1]
    np.negative(np.linalg.inv(Quu_r) @ rhs, out=M[:, na:, :])  # inv: 6x6 SPD, faster than solve
    if box is not None:
        lo, hi = box
        k_t = M[:, na:, nx]
        out = np.flatnonzero(((k_t < lo - 1e-12) | (k_t > hi + 1e-12)).any(-1))
        if len(out):
            k_box, K_box, _ = box_qp(Quu_r[out], rhs[out, :, nx], rhs[out, :, :nx], lo[out], hi[out])
            M[out, na:, :nx] = K_box
            M[out, na:, nx] = k_box
    return H[:, na:, nx], H[:, na:, na:], bad, symmetrized(np.swapaxes(M, -1, -2) @ H @ M)


def _blocks(F, lH):
    """The ``"blocks"`` order's operands over ``z = [x; u]``, each C-contiguous (the layout matters: a
    transposed operand changes BLAS's sums): ``[A B]`` (N, T, nx, nx+nu), ``f`` (N, T, nx) from ``F``
    and ``l_zz`` (N, T, nx+nu, nx+nu), ``l_z`` (N, T, nx+nu) from ``lH``."""
    na = F.shape[-2]
    nx = na - 1
    xu = lambda a: np.concatenate([a[..., :nx], a[..., na:]], -1)  # noqa: E731 - slices, no fancy index (5x faster)
    lzz = np.concatenate([xu(lH[..., :nx, :]), xu(lH[..., na:, :])], -2)
    return xu(F[..., :nx, :]), np.ascontiguousarray(F[..., :nx, nx]), lzz, xu(lH[..., nx, :])


def _step_blocks(Fz, f, lzz, lz, V, M):
    """One step of :func:`riccati_sweep` in the ``"blocks"`` order, as :func:`_step_joint`, from one
    step's operands of :func:`_blocks` and the value ``(V_xx, v_x)``: ``Q_zz = sym(l_zz + FᵀV_xx F)``,
    ``q_z = l_z + FᵀV_xx f + Fᵀv_x``, ``K`` and ``k`` apart from ``L⁻ᵀL⁻¹``, ``V_xx = sym(Q_xx +
    Q_uxᵀK)``, ``v_x = q_x + Q_uxᵀk``."""
    nx = f.shape[-1]
    na = nx + 1
    Vxx, vx = V
    FzT = np.swapaxes(Fz, -1, -2)
    FV = FzT @ Vxx
    Qzz = symmetrized(lzz + FV @ Fz)
    qz = lz + (FV @ f[..., None])[..., 0] + (FzT @ vx[..., None])[..., 0]
    Quu, Qux, Qu = Qzz[:, nx:, nx:], Qzz[:, nx:, :nx], qz[:, nx:]
    inv, bad = cholesky_inverse(Quu)
    K, k = -inv @ Qux, (-inv @ Qu[..., None])[..., 0]
    M[:, na:, :nx], M[:, na:, nx] = K, k
    QuxT = np.swapaxes(Qux, -1, -2)
    V_next = (symmetrized(Qzz[:, :nx, :nx] + QuxT @ K), qz[:, :nx] + (QuxT @ k[..., None])[..., 0])
    return Qu, Quu, bad, V_next


def cholesky_inverse(Q):
    """``Q⁻¹ = L⁻ᵀL⁻¹`` from the Cholesky factor ``Q = LLᵀ`` (``L⁻¹`` by LAPACK's solve against
    ``I``) for a stack ``Q`` (N, n, n), and which ``Q`` have no factor, (N,) bool (their inverse is
    ``I``). The learned local models' LQG covariance ``Q_uu⁻¹`` is this same computation."""
    Q = np.array(Q, dtype=float)
    bad = np.zeros(len(Q), dtype=bool)
    try:
        L = np.linalg.cholesky(Q)
    except np.linalg.LinAlgError:
        for i in range(len(Q)):
            try:
                np.linalg.cholesky(Q[i])
            except np.linalg.LinAlgError:
                bad[i] = True
        Q[bad] = np.eye(Q.shape[-1])
        L = np.linalg.cholesky(Q)
    Linv = np.linalg.solve(L, np.broadcast_to(np.eye(Q.shape[-1]), Q.shape))
    return np.swapaxes(Linv, -1, -2) @ Linv, bad
