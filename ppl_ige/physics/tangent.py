"""A body's state space: differences and sums of states in MuJoCo's tangent space.

The state ``x = [qpos, qvel, act]`` has ``nx = nq + nv + na`` coordinates; where the model
has ball or free joints their orientations are unit quaternions, so ``nq > nv`` and states
do not form a vector space. Deviations between states, the dynamics' linearizations
(``mjd_transitionFD``), feedback gains and the filter's covariances live in the tangent
space of ``ndx = 2 nv + na`` coordinates instead, with MuJoCo's conventions
(``mj_differentiatePos`` and ``mj_integratePos``):

- hinge and slide: ``dq = q_1 - q_0``;
- ball: ``dq = log(q̄_0 ⊗ q_1)``, the rotation vector taking ``q_0`` to ``q_1`` in the
  joint's local frame, and ``q_1 = q_0 ⊗ exp(dq)``;
- free: the position part as a slide (world frame), the orientation as a ball;
- velocities and activations: plain differences.

Here the formulas are vectorized over any leading batch dimensions with numpy (tested
against MuJoCo's own functions); for a model of hinges and slides only they reduce to
subtraction and addition.
"""

from __future__ import annotations

import mujoco
import numpy as np

__all__ = ["TangentSpace", "quaternion_log", "quaternion_exp", "quaternion_multiply"]


def quaternion_multiply(a, b):
    """Hamilton products ``a ⊗ b`` of quaternions ``(w, x, y, z)``, ``(..., 4)``."""
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        axis=-1,
    )


def quaternion_log(q):
    """Rotation vectors ``θ n`` of unit quaternions ``q = (cos θ/2, sin θ/2 n)``, ``(..., 4) -> (..., 3)``,
    with ``θ`` in ``[0, π]`` (the shorter way round, as ``mju_quat2Vel``)."""
    q = np.where(q[..., :1] < 0, -q, q)
    s = np.linalg.norm(q[..., 1:], axis=-1)
    angle = 2 * np.arctan2(s, q[..., 0])
    scale = np.where(s > 1e-12, angle / np.where(s > 1e-12, s, 1.0), 2.0)
    return q[..., 1:] * scale[..., None]


def quaternion_exp(v):
    """Unit quaternions ``(cos |v|/2, sin |v|/2 v/|v|)`` of rotation vectors ``v``,
    ``(..., 3) -> (..., 4)``."""
    angle = np.linalg.norm(v, axis=-1)
    half = 0.5 * angle
    scale = np.where(angle > 1e-12, np.sin(half) / np.where(angle > 1e-12, angle, 1.0), 0.5)
    return np.concatenate([np.cos(half)[..., None], v * scale[..., None]], axis=-1)


class TangentSpace:
    """Differences ``x_1 ⊖ x_0`` and sums ``x ⊕ dx`` of a :class:`~ppl_ige.physics.world.Body`'s
    states (a mixin; uses the body's ``model``, ``nq, nv, na, nx, ndx``).

    The joint layout is read once from the model (``jnt_type``, ``jnt_qposadr``,
    ``jnt_dofadr``): hinge and slide coordinates, the position parts of free joints, and the
    quaternions of ball and free joints.
    """

    def _tangent_layout(self):
        layout = getattr(self, "_layout", None)
        if layout is not None:
            return layout
        m = self.model
        linear_q, linear_v, quat_q, quat_v = [], [], [], []
        for j in range(m.njnt):
            t, qa, va = int(m.jnt_type[j]), int(m.jnt_qposadr[j]), int(m.jnt_dofadr[j])
            if t == mujoco.mjtJoint.mjJNT_FREE:
                linear_q += range(qa, qa + 3)
                linear_v += range(va, va + 3)
                quat_q.append(range(qa + 3, qa + 7))
                quat_v.append(range(va + 3, va + 6))
            elif t == mujoco.mjtJoint.mjJNT_BALL:
                quat_q.append(range(qa, qa + 4))
                quat_v.append(range(va, va + 3))
            else:
                linear_q.append(qa)
                linear_v.append(va)
        self._layout = layout = (
            np.array(linear_q, int),
            np.array(linear_v, int),
            np.array(quat_q, int).reshape(-1, 4),
            np.array(quat_v, int).reshape(-1, 3),
        )
        return layout

    def _check_pair(self, x, what, size):
        x = np.asarray(x, dtype=float)
        if x.ndim == 0 or x.shape[-1] != size:
            raise ValueError(f"{what} must have last dimension {size}, got shape {x.shape}")
        return x

    def normalized(self, x):
        """States with every joint quaternion scaled to unit length (as ``mj_normalizeQuat``).

        :param x: (..., nx).
        :returns: (..., nx), a copy.
        """
        x = np.array(self._check_pair(x, "x", self.nx), dtype=float)
        if self.euclidean:
            return x
        _, _, qq, _ = self._tangent_layout()
        quats = x[..., qq]
        norm = np.linalg.norm(quats, axis=-1, keepdims=True)
        if np.any(norm < 1e-12):
            raise ValueError("a joint quaternion of the state is zero")
        x[..., qq] = quats / norm
        return x

    def state_difference(self, x1, x0):
        """``x_1 ⊖ x_0``: the tangent vector from ``x_0`` to ``x_1`` (``mj_differentiatePos`` on
        positions, differences of velocities and activations).

        :param x1: (..., nx).
        :param x0: (..., nx), broadcast against ``x1``.
        :returns: (..., ndx).
        """
        x1, x0 = self._check_pair(x1, "x1", self.nx), self._check_pair(x0, "x0", self.nx)
        if self.euclidean:
            return x1 - x0
        lq, lv, qq, qv = self._tangent_layout()
        nq, nv = self.nq, self.nv
        shape = np.broadcast_shapes(x1.shape, x0.shape)[:-1]
        out = np.empty((*shape, self.ndx))
        out[..., lv] = x1[..., lq] - x0[..., lq]
        if len(qq):
            rel = quaternion_multiply(x0[..., qq] * np.array([1, -1, -1, -1]), x1[..., qq])
            out[..., qv] = quaternion_log(rel)
        out[..., nv:] = x1[..., nq:] - x0[..., nq:]
        return out

    def state_integrate(self, x, dx):
        """``x ⊕ dx``: the state a tangent step ``dx`` from ``x`` (``mj_integratePos`` on positions).

        :param x: (..., nx).
        :param dx: (..., ndx), broadcast against ``x``.
        :returns: (..., nx).
        """
        x, dx = self._check_pair(x, "x", self.nx), self._check_pair(dx, "dx", self.ndx)
        if self.euclidean:
            return x + dx
        lq, lv, qq, qv = self._tangent_layout()
        nq, nv = self.nq, self.nv
        shape = np.broadcast_shapes(x.shape[:-1], dx.shape[:-1])
        out = np.empty((*shape, self.nx))
        out[..., lq] = x[..., lq] + dx[..., lv]
        if len(qq):
            q = quaternion_multiply(x[..., qq], quaternion_exp(dx[..., qv]))
            out[..., qq] = q / np.linalg.norm(q, axis=-1, keepdims=True)
        out[..., nq:] = x[..., nq:] + dx[..., nv:]
        return out
