"""Holding still: the linearized closed loop of a body resting at a pose, before and after a movement.

Before its onset and after its arrival a movement is a hold: the state rests at
``x* = [q*, 0]`` under the control ``u*`` that balances it (zero for an arm whose motors
compensate gravity, else :meth:`~ppl_ige.physics.pose.Pose.gravity_compensation`), and
the person's feedback keeps it there. That feedback is the infinite-horizon LQR of

::

    J = Σ_t  δyᵀ δy / σ_p²  +  |δq|² / σ_q²  +  |δq̇|² / σ_v²  +  Σ_k (δu_k / s_k)²,

``δy = H δx`` the tracked sites' displacement, ``s_k`` actuator k's control scale
(:func:`ppl_ige.physics.scales.control_scales`): a hold to within about ``σ_p`` metres with
efforts of the scale of the motors. The weak posture term ``σ_q`` holds the joints that move
no tracked site (a 6-joint arm reaching a 3-D point has three such directions), which would
otherwise drift without bound. The gain solves the discrete Riccati equation by
iteration (``P ← Q + AᵀPA - AᵀPB (R + BᵀPB)⁻¹ BᵀPA``, ``K = -(R + BᵀPB)⁻¹ BᵀPA``), which
converges to the stabilizing solution wherever one exists and otherwise (a car at rest,
whose steering does nothing) to the gain of a long finite-horizon hold.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_discrete_are

from ppl_ige.linalg import symmetrized
from ppl_ige.physics.scales import control_scales

__all__ = ["Hold", "hold_linearizations"]

HOLD_POSITION_STD = 0.01
"""σ_p, metres: how closely a resting hand (or car) is held to its place."""
HOLD_POSTURE_STD = 0.3
"""σ_q, joint units (radians for hinges): the weak pull back to the rest posture."""
HOLD_VELOCITY_STD = 0.1
"""σ_v, joint units per second: how still it is held."""


@dataclass
class Hold:
    """Linearized holds at N rest states (arrays batched over the first axis).

    :param states: (N, nx) the rest states ``x* = [q*, 0]``.
    :param controls: (N, nu) the controls ``u*`` that balance them.
    :param A: (N, ndx, ndx) and ``B`` (N, ndx, nu): the dynamics' Jacobians at ``(x*, u*)``.
    :param gains: (N, nu, ndx) the LQR feedback ``K`` (``u = u* + K (x ⊖ x*)``).
    :param iterations: the most Riccati iterations a hold needed (0: every one solved directly).
    """

    states: np.ndarray
    controls: np.ndarray
    A: np.ndarray
    B: np.ndarray
    gains: np.ndarray
    iterations: int

    def __getitem__(self, index) -> "Hold":
        return Hold(
            self.states[index],
            self.controls[index],
            self.A[index],
            self.B[index],
            self.gains[index],
            self.iterations,
        )


def hold_linearizations(
    body,
    qpos,
    sensor,
    position_std: float = HOLD_POSITION_STD,
    velocity_std: float = HOLD_VELOCITY_STD,
    posture_std: float = HOLD_POSTURE_STD,
    tol: float = 1e-10,
    max_iterations: int = 20000,
) -> Hold:
    """The held closed loop at each pose of ``qpos`` (module docstring).

    :param body: a :class:`~ppl_ige.physics.world.Body`.
    :param qpos: (N, nq) rest poses.
    :param sensor: the observer's sensor (its ``jacobian`` gives ``H``).
    :param position_std: ``σ_p`` (m), > 0.
    :param velocity_std: ``σ_v``, > 0.
    :param posture_std: ``σ_q``, > 0.
    :returns: the :class:`Hold`.
    """
    if not (position_std > 0 and velocity_std > 0 and posture_std > 0):
        raise ValueError(
            f"hold: position_std, velocity_std and posture_std must be > 0, got "
            f"{position_std}, {velocity_std}, {posture_std}"
        )
    q = np.atleast_2d(np.asarray(qpos, dtype=float))
    N = q.shape[0]
    X = np.concatenate([q, np.zeros((N, body.nx - body.nq))], axis=1)
    U = np.zeros((N, body.nu)) if body.gravity_compensated else body.gravity_compensation(q)
    A, B = body.linearize(X[:, None, :], U[:, None, :])
    A, B = A[:, 0], B[:, 0]
    H = np.asarray(sensor.jacobian(X), dtype=float)  # (N, m, ndx)
    ndx, nv = A.shape[-1], body.nv
    Q = H.swapaxes(-1, -2) @ H / position_std**2
    Q[:, :nv, :nv] += np.eye(nv) / posture_std**2
    Q[:, nv : 2 * nv, nv : 2 * nv] += np.eye(nv) / velocity_std**2
    s = np.stack([control_scales(body.model, qi, max(body.horizon * body.dt, body.dt)) for qi in q])
    R = np.eye(body.nu)[None] / s[:, :, None] ** 2
    K = np.empty((N, body.nu, ndx))
    iterations = 0
    for i in range(N):
        K[i], it = _lqr_gain(A[i], B[i], Q[i], R[i], tol, max_iterations)
        iterations = max(iterations, it)
    return Hold(X, U, A, B, K, iterations)


def _lqr_gain(A, B, Q, R, tol: float, max_iterations: int) -> tuple[np.ndarray, int]:
    """The infinite-horizon LQR gain ``K = -(R + BᵀPB)⁻¹ BᵀPA``: scipy's DARE solver (0
    iterations), or where it finds no stabilizing solution the Riccati iteration's limit."""
    try:
        P = solve_discrete_are(A, B, Q, R)
        if np.all(np.isfinite(P)):
            return -np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A), 0
    except (np.linalg.LinAlgError, ValueError):
        pass
    P = Q.copy()
    for it in range(1, max_iterations + 1):
        K = -np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
        P_new = Q + A.T @ P @ (A + B @ K)
        P_new = symmetrized(P_new)
        change = np.abs(P_new - P).max() / max(np.abs(P_new).max(), 1e-300)
        P = P_new
        if change < tol:
            break
    return -np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A), it
