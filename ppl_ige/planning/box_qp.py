"""The control-limited step of iLQG: a small box-constrained QP per goal and time step.

Control-limited DDP (Tassa, Mansard & Todorov 2014) replaces the unconstrained step
``k = -Q_uu⁻¹ Q_u`` of the backward pass by

.. math::

    k = \\arg\\min_{l \\le δu \\le h} \\tfrac12 δu^T Q_{uu} δu + Q_u^T δu,
    \\qquad l = u_{lo} - U_t, \\; h = u_{hi} - U_t,

and the feedback by the free rows only: ``K_f = -Q_{uu,ff}⁻¹ Q_{ux,f}``, ``K_c = 0`` for
the controls clamped at a bound (a saturated motor cannot respond to a deviation). The QP
is solved by projected Newton steps on the free set (Bertsekas 1982, as Tassa's
``boxQP.m``, without its line search: ``Q_uu`` is positive definite and small), batched
over the goals whose unconstrained step leaves the box.
"""

from __future__ import annotations

import numpy as np

__all__ = ["box_qp"]


def _masked_system(Quu, free):
    """``Q_uu`` on the free block, the identity on clamped rows and columns, ``(n, nu, nu)``."""
    both = free[:, :, None] & free[:, None, :]
    eye = np.broadcast_to(np.eye(Quu.shape[-1], dtype=bool), Quu.shape)
    return np.where(both, Quu, np.where(eye, 1.0, 0.0))


def box_qp(Quu, Qu, Qux, lower, upper, iterations: int | None = None):
    """Minimize ``½ kᵀ Q_uu k + Q_uᵀ k`` over ``lower <= k <= upper``, batched.

    :param Quu: (n, nu, nu) positive definite.
    :param Qu: (n, nu).
    :param Qux: (n, nu, m) the rows the feedback gains are solved from (``Q_ux``).
    :param lower: (n, nu) bounds on the step (``-inf`` where unbounded), ``lower <= 0 <= upper``
        when the nominal control is feasible.
    :param upper: (n, nu).
    :param iterations: projected Newton steps at most (default ``nu + 1``: each step can only
        grow or shrink the clamped set, which settles within that many steps for these sizes).
    :returns: ``k`` (n, nu), ``K`` (n, nu, m) with zero rows for the clamped controls, and
        ``clamped`` (n, nu) bool.
    """
    n, nu = Qu.shape
    iterations = nu + 1 if iterations is None else int(iterations)
    k = np.clip(np.linalg.solve(Quu, -Qu[..., None])[..., 0], lower, upper)
    clamped = np.zeros((n, nu), dtype=bool)
    for _ in range(iterations):
        grad = (Quu @ k[..., None])[..., 0] + Qu
        clamped = ((k <= lower) & (grad > 0)) | ((k >= upper) & (grad < 0))
        free = ~clamped
        fixed = np.where(clamped, k, 0.0)
        rhs = np.where(free, -(Qu + (Quu @ fixed[..., None])[..., 0]), k)
        step = np.clip(np.linalg.solve(_masked_system(Quu, free), rhs[..., None])[..., 0], lower, upper)
        done = np.allclose(step, k, rtol=0, atol=1e-12)
        k = step
        if done:
            break
    grad = (Quu @ k[..., None])[..., 0] + Qu
    clamped = ((k <= lower) & (grad > 0)) | ((k >= upper) & (grad < 0))
    free = ~clamped
    K = -np.linalg.solve(_masked_system(Quu, free), np.where(free[..., None], Qux, 0.0))
    return k, K, clamped
