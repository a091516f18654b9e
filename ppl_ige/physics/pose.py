"""What a body's pose ``q`` determines: its sites' positions and Jacobians, and the control
that holds it still against gravity (MuJoCo's ``mj_kinematics``, ``mj_jacSite``,
``mj_forward``).
"""

from __future__ import annotations

import mujoco
import numpy as np

__all__ = ["Pose"]


class Pose:
    """Site kinematics and gravity compensation of a :class:`~ppl_ige.physics.world.Body` (a mixin).

    Uses the body's ``model``, ``name``, ``nq, nv, na, nu, nx, ndx``, ``start``,
    ``tracked_sites``, its workspace ``_ws``, its site-id memo ``_site_ids_cache`` and
    ``_check_x`` (:class:`~ppl_ige.physics.simulation.Simulation`) and ``state_integrate``
    (:class:`~ppl_ige.physics.tangent.TangentSpace`).
    """

    # ---------------------------------------------------------------- sites
    def site_id(self, site: str) -> int:
        """:returns: the id of a named site (``ValueError`` naming the known sites if there is none)."""
        i = self._site_ids_cache.get(site)
        if i is not None:
            return i
        i = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, site)
        if i < 0:
            known = [self.model.site(k).name for k in range(self.model.nsite)]
            raise ValueError(f"unknown site {site!r}; {self.name} has sites {known}")
        self._site_ids_cache[site] = i
        return i

    def _site_ids(self, sites):
        if sites is None:
            sites = self.tracked_sites
        if isinstance(sites, str):
            sites = (sites,)
        return [self.site_id(s) for s in sites]

    def site_positions(self, X, sites=None):
        """World positions of sites by ``mj_kinematics``.

        :param X: (..., nx) states.
        :param sites: a name or names (default: the tracked sites), S of them.
        :returns: (..., S, 3).
        """
        X = self._check_x(X, "X")
        ids = self._site_ids(sites)
        flat = X.reshape(-1, self.nx)
        out = np.empty((flat.shape[0], len(ids), 3))
        d = self._ws.data()
        for i, x in enumerate(flat):
            d.qpos[:] = x[: self.nq]
            mujoco.mj_kinematics(self.model, d)
            out[i] = d.site_xpos[ids]
        return out.reshape(*X.shape[:-1], len(ids), 3)

    def site_jacobians(self, X, sites=None):
        """Positions and Jacobians ``∂p/∂qpos`` of sites (``mj_jacSite``).

        :param X: (..., nx) states.
        :param sites: a name or names (default: the tracked sites), S of them.
        :returns: positions (..., S, 3) and Jacobians (..., S, 3, nv) (columns: the tangent
            coordinates of the pose, MuJoCo's dofs).
        """
        X = self._check_x(X, "X")
        ids = self._site_ids(sites)
        flat = X.reshape(-1, self.nx)
        P = np.empty((flat.shape[0], len(ids), 3))
        J = np.empty((flat.shape[0], len(ids), 3, self.nv))
        d = self._ws.data()
        for i, x in enumerate(flat):
            d.qpos[:] = x[: self.nq]
            mujoco.mj_kinematics(self.model, d)
            mujoco.mj_comPos(self.model, d)
            P[i] = d.site_xpos[ids]
            for k, s in enumerate(ids):
                mujoco.mj_jacSite(self.model, d, J[i, k], None, s)
        lead = X.shape[:-1]
        return P.reshape(*lead, len(ids), 3), J.reshape(*lead, len(ids), 3, self.nv)

    # ---------------------------------------------------------------- gravity compensation
    def gravity_compensation(self, q):
        """The control that holds ``q`` still: ``u`` with ``qacc = 0`` at ``qvel = 0``.

        Solves ``M_u u = qfrc_bias - qfrc_passive - f_0`` (least squares) with the actuator
        forces affine in the control, ``qfrc_actuator(u) = f_0 + M_u u``: ``M_u`` (nv, nu) is
        each actuator's generalized force per unit control (moment arm, gear and gain), found
        from two controls inside its control range (MuJoCo clamps controls to the range, so a
        probe outside it would understate ``M_u``). A body whose actuators already apply
        gravity compensation (``gravcomp`` with ``actgravcomp``) returns zeros: its controls
        are measured from it. Constraint forces (equality constraints, joint limits) are not
        part of the balance.

        :param q: (..., nq) poses.
        :returns: (..., nu).
        """
        q = np.asarray(q, dtype=float)
        if q.ndim == 0 or q.shape[-1] != self.nq:
            raise ValueError(f"q must have last dimension nq={self.nq}, got shape {q.shape}")
        flat = q.reshape(-1, self.nq)
        out = np.empty((flat.shape[0], self.nu))
        lo, hi = self._probe_controls()
        d = self._ws.data()
        for i, qi in enumerate(flat):
            d.qpos[:] = qi
            d.qvel[:] = 0.0
            if self.na:
                d.act[:] = 0.0
            d.ctrl[:] = lo
            mujoco.mj_fwdPosition(self.model, d)  # the forward pass up to the forces; no constraint solve
            mujoco.mj_fwdVelocity(self.model, d)
            mujoco.mj_fwdActuation(self.model, d)
            at_lo = d.qfrc_actuator.copy()
            Mu = np.empty((self.nv, self.nu))
            for k in range(self.nu):
                d.ctrl[k] = hi[k]
                mujoco.mj_fwdActuation(self.model, d)
                Mu[:, k] = (d.qfrc_actuator - at_lo) / (hi[k] - lo[k])
                d.ctrl[k] = lo[k]
            need = d.qfrc_bias - d.qfrc_passive - (at_lo - Mu @ lo)
            out[i] = np.linalg.lstsq(Mu, need, rcond=None)[0]
        return out.reshape(*q.shape[:-1], self.nu)

    def _probe_controls(self):
        """Two controls per actuator inside its control range, ``(nu,)`` each: the range's
        lower end and midpoint (or 0 and 1 without a range)."""
        lim = self._ctrl_limited
        r = self.model.actuator_ctrlrange
        lo = np.where(lim, r[:, 0], 0.0)
        hi = np.where(lim, 0.5 * (r[:, 0] + r[:, 1]), 1.0)
        return lo, hi

    def gravity_compensation_jacobian(self, q, eps: float = 1e-6):
        """``∂u_grav/∂q`` by central differences in the tangent space of the pose
        (``q ⊕ ±eps e_i`` by ``mj_integratePos``; for hinges and slides plain ``q ± eps e_i``).

        :param q: (..., nq) poses.
        :param eps: the difference step.
        :returns: (..., nu, nv).
        """
        q = np.asarray(q, dtype=float)
        if q.ndim == 0 or q.shape[-1] != self.nq:
            raise ValueError(f"q must have last dimension nq={self.nq}, got shape {q.shape}")
        steps = np.zeros((2 * self.nv, self.ndx))
        steps[: self.nv, : self.nv] = np.eye(self.nv) * eps
        steps[self.nv :, : self.nv] = -np.eye(self.nv) * eps
        x = np.zeros((*q.shape[:-1], 1, self.nx))
        x[..., : self.nq] = q[..., None, :]
        moved = self.state_integrate(x, steps)[..., : self.nq]  # (..., 2 nv, nq)
        u = self.gravity_compensation(moved)
        return np.swapaxes((u[..., : self.nv, :] - u[..., self.nv :, :]) / (2 * eps), -1, -2)

    def random_poses(self, n: int, seed=0):
        """Poses drawn across the joints' ranges: limited hinges and slides uniform within
        their range, unlimited hinges in ``[-1, 1]`` rad, slides and free positions at the
        start pose, ball and free orientations uniform rotations.

        :param n: how many.
        :param seed: anything ``numpy.random.default_rng`` takes.
        :returns: (n, nq).
        """
        m = self.model
        rng = np.random.default_rng(seed)
        q = np.repeat(self.start[None, : self.nq], n, axis=0)
        for j in range(m.njnt):
            t, a = int(m.jnt_type[j]), int(m.jnt_qposadr[j])
            lo, hi = m.jnt_range[j]
            if t in (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE):
                if m.jnt_limited[j] and hi > lo:
                    q[:, a] = rng.uniform(lo, hi, n)
                elif t == mujoco.mjtJoint.mjJNT_HINGE:
                    q[:, a] = rng.uniform(-1.0, 1.0, n)
            else:
                w = a + 3 if t == mujoco.mjtJoint.mjJNT_FREE else a
                quat = rng.standard_normal((n, 4))
                q[:, w : w + 4] = quat / np.linalg.norm(quat, axis=1, keepdims=True)
        return q

    def _check_gravity_compensated(self) -> bool:
        """Whether the gravity-compensating control is zero at the start and three random poses."""
        if self.nu == 0:
            return True
        qs = np.concatenate([self.start[None, : self.nq], self.random_poses(3)])
        return bool(np.abs(self.gravity_compensation(qs)).max() < 1e-9)
