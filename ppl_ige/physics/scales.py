"""What one unit of control means for a body: each actuator's control scale.

A task that weighs effort against accuracy needs controls in comparable units: a robot
arm driven in N m through 10:1 gears, a normalized motor command in ``[-1, 1]`` and a
position servo commanding radians are all "controls". The scale ``s_k`` of actuator
``k`` is the control that counts as "a lot" for it, read from the model in this order:

1. a control range (``ctrllimited``): half its width, ``(hi - lo) / 2``;
2. else a force range (``forcelimited``): half its width over the actuator's gain,
   ``(hi - lo) / (2 |gainprm_0|)`` (a force of that size needs that control);
3. else the control that moves the actuator's joints one unit (1 rad, or 1 m for a
   slide) in half the horizon ``τ`` from rest, a bang-bang move with acceleration
   ``a = 4 / τ²``: a control ``u`` applies the generalized force ``m_k g_k u`` (``m_k``
   (nv,) the moment arm at the start pose, ``g_k = |gainprm_0|``), whose acceleration
   along the unit direction ``n_k = m_k / |m_k|`` is ``(m_kᵀ M⁻¹ m_k / |m_k|) g_k u``
   (``M`` the joint-space inertia, armature included), so
   ``s_k = a |m_k| / (m_kᵀ M⁻¹ m_k) / g_k``; for one joint of inertia ``I`` driven through
   gear ``G``, ``s = a I / G``.

Costs divided by ``s_k²`` then do not change when an actuator's gear or units change
(:class:`~ppl_ige.planning.tasks.reach.ReachTask`, docs/architecture.md, Cost scales).
"""

from __future__ import annotations

import mujoco
import numpy as np

__all__ = ["control_scales", "actuator_moments"]


def actuator_moments(model, qpos) -> np.ndarray:
    """The actuators' moment arms ``∂(actuator length)/∂q`` at a pose: ``(nu, nv)``.

    :param model: a compiled ``MjModel``.
    :param qpos: (nq,) the pose.
    """
    d = mujoco.MjData(model)
    d.qpos[:] = qpos
    mujoco.mj_forward(model, d)
    moment = np.zeros((model.nu, model.nv))
    mujoco.mju_sparse2dense(moment, d.actuator_moment, d.moment_rownnz, d.moment_rowadr, d.moment_colind)
    return moment


def control_scales(model, qpos, horizon_s: float) -> np.ndarray:
    """Each actuator's control scale ``s_k`` (the module's three rules, in that order).

    :param model: a compiled ``MjModel``.
    :param qpos: (nq,) the start pose (for rule 3's inertia and moment arms).
    :param horizon_s: the planning horizon ``τ`` in seconds (rule 3).
    :returns: (nu,) positive scales, in each actuator's control units.
    """
    if not horizon_s > 0:
        raise ValueError(f"horizon_s must be positive, got {horizon_s}")
    nu = model.nu
    s = np.full(nu, np.nan)
    ctrl = model.actuator_ctrllimited.astype(bool)
    s[ctrl] = 0.5 * (model.actuator_ctrlrange[ctrl, 1] - model.actuator_ctrlrange[ctrl, 0])
    gain = np.abs(model.actuator_gainprm[:, 0])
    force = ~ctrl & model.actuator_forcelimited.astype(bool) & (gain > 0)
    s[force] = 0.5 * (model.actuator_forcerange[force, 1] - model.actuator_forcerange[force, 0]) / gain[force]
    rest = np.isnan(s) | ~(s > 0)
    if rest.any():
        d = mujoco.MjData(model)
        d.qpos[:] = qpos
        mujoco.mj_forward(model, d)
        M = np.zeros((model.nv, model.nv))
        mujoco.mj_fullM(model, d, M)
        moment = actuator_moments(model, qpos)
        accel = 4.0 / horizon_s**2
        inv_mass = np.einsum("kv,kv->k", moment, np.linalg.solve(M, moment.T).T)
        with np.errstate(divide="ignore", invalid="ignore"):
            fallback = accel * np.linalg.norm(moment, axis=1) / inv_mass / np.where(gain > 0, gain, 1.0)
        s[rest] = fallback[rest]
    bad = ~np.isfinite(s) | (s <= 0)
    if bad.any():
        names = [model.actuator(k).name or f"actuator {k}" for k in np.flatnonzero(bad)]
        raise ValueError(
            f"cannot scale the controls of {names}: no control or force range and no moment arm at "
            "the start pose (set a ctrlrange, or give the task explicit weights with scaling='none')"
        )
    return s
