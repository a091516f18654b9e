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

    Uses the body's ``model``, ``name``, ``nq, nv, na, nu, nx``, ``start``,
    ``tracked_sites``, its workspace ``_ws``, its site-id memo ``_site_ids_cache`` and
    ``_check_x`` (:class:`~ppl_ige.physics.simulation.Simulation`).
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
        :returns: positions (..., S, 3) and Jacobians (..., S, 3, nv).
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

        Solves ``M_u u = qfrc_bias - qfrc_passive - qfrc_actuator(u=0)`` (least squares)
        with ``M_u`` the actuators' generalized force per unit control (gear times gain).
        A body whose actuators already apply gravity compensation (``gravcomp`` with
        ``actgravcomp``) returns zeros: its controls are measured from it.

        :param q: (..., nq) poses.
        :returns: (..., nu).
        """
        q = np.asarray(q, dtype=float)
        if q.ndim == 0 or q.shape[-1] != self.nq:
            raise ValueError(f"q must have last dimension nq={self.nq}, got shape {q.shape}")
        flat = q.reshape(-1, self.nq)
        out = np.empty((flat.shape[0], self.nu))
        d = self._ws.data()
        for i, qi in enumerate(flat):
            d.qpos[:] = qi
            d.qvel[:] = 0.0
            if self.na:
                d.act[:] = 0.0
            d.ctrl[:] = 0.0
            mujoco.mj_forward(self.model, d)
            need = d.qfrc_bias - d.qfrc_passive - d.qfrc_actuator
            base = d.qfrc_actuator.copy()
            Mu = np.empty((self.nv, self.nu))
            for k in range(self.nu):
                d.ctrl[:] = 0.0
                d.ctrl[k] = 1.0
                mujoco.mj_fwdActuation(self.model, d)
                Mu[:, k] = d.qfrc_actuator - base
            out[i] = np.linalg.lstsq(Mu, need, rcond=None)[0]
        return out.reshape(*q.shape[:-1], self.nu)

    def gravity_compensation_jacobian(self, q, eps: float = 1e-6):
        """``∂u_grav/∂q`` by central differences.

        :param q: (..., nq) poses.
        :param eps: the difference step.
        :returns: (..., nu, nq).
        """
        q = np.asarray(q, dtype=float)
        E = np.eye(self.nq) * eps
        plus = self.gravity_compensation(q[..., None, :] + E)
        minus = self.gravity_compensation(q[..., None, :] - E)
        return np.swapaxes((plus - minus) / (2 * eps), -1, -2)

    def _check_gravity_compensated(self) -> bool:
        """Whether the gravity-compensating control is zero at the start and three random poses."""
        if self.nu == 0:
            return True
        rng = np.random.default_rng(0)
        lo, hi = self.model.jnt_range[:, 0], self.model.jnt_range[:, 1]
        limited = self.model.jnt_limited.astype(bool) & (hi > lo)
        qs = [self.start[: self.nq]]
        for _ in range(3):
            qs.append(np.where(limited, rng.uniform(lo, hi), rng.uniform(-1, 1, self.nq)))
        return bool(np.abs(self.gravity_compensation(np.array(qs))).max() < 1e-9)
