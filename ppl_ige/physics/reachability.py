"""Whether targets are within reach of a site of a MuJoCo model: bounded inverse kinematics.

For each target ``t`` (world frame, metres) this solves the bounded nonlinear least-squares
problem

::

    min_dq  1/2 |p_site(q(dq)) - t|^2   subject to   lb <= dq <= ub,
    q(dq) = mj_integratePos(qpos0, dq),

where ``dq`` is a tangent-space displacement over the dofs the model's actuators move (all
other dofs stay at ``qpos0``: a free root held by a weld, a reacher's target slides, a
pusher's object), and the bounds are the limited hinge and slide joints' ranges. The
distance from the target to the nearest point IK reached says whether the target is within
reach: beyond the arm's span or past its joint limits, the distance is the gap the arm cannot
close, so a planner can say "target out of reach" instead of silently planning a miss.

Each solve takes damped Gauss-Newton steps projected onto the bounds first (cheap: no
solver overhead, and enough for targets well inside the workspace), then, unless those came
within ``tolerance / 10`` of the target, ``scipy.optimize.least_squares`` (``"trf"``, bounded)
from where they stopped. IK is local: it starts from ``qpos0`` and, when that does not reach
the target, from random poses within the limits, keeping the best. A distance is an upper
bound on the true distance from the target to the reachable set, and equals it when one of
the starts finds the global optimum.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from scipy.optimize import least_squares

__all__ = ["Reachability", "reachability", "actuated_dofs"]

_JOINT_NDOF = {
    int(mujoco.mjtJoint.mjJNT_FREE): 6,
    int(mujoco.mjtJoint.mjJNT_BALL): 3,
    int(mujoco.mjtJoint.mjJNT_SLIDE): 1,
    int(mujoco.mjtJoint.mjJNT_HINGE): 1,
}
_HINGE = int(mujoco.mjtJoint.mjJNT_HINGE)
_SLIDE = int(mujoco.mjtJoint.mjJNT_SLIDE)
_BALL = int(mujoco.mjtJoint.mjJNT_BALL)
_FREE = int(mujoco.mjtJoint.mjJNT_FREE)
_JOINT_TRN = (int(mujoco.mjtTrn.mjTRN_JOINT), int(mujoco.mjtTrn.mjTRN_JOINTINPARENT))
_TENDON_TRN = int(mujoco.mjtTrn.mjTRN_TENDON)
_WRAP_JOINT = int(mujoco.mjtWrap.mjWRAP_JOINT)


@dataclass(frozen=True)
class Reachability:
    """The outcome of :func:`reachability` for ``N`` targets of a model with ``nq`` coordinates.

    :ivar distance: ``(N,)`` metres from each target to the nearest point the site reached
        by IK (``>= 0``).
    :ivar qpos: ``(N, nq)`` the IK pose that got nearest to each target (unactuated
        coordinates are ``qpos0``'s).
    :ivar tolerance: metres: a target is reachable when its distance is at most this.
    """

    distance: np.ndarray
    qpos: np.ndarray
    tolerance: float

    @property
    def reachable(self) -> np.ndarray:
        """``(N,)`` bool: ``distance <= tolerance``."""
        return self.distance <= self.tolerance


def _check_qpos0(model: mujoco.MjModel, qpos0) -> np.ndarray:
    if qpos0 is None:
        return np.array(model.qpos0, dtype=np.float64)
    qpos0 = np.asarray(qpos0, dtype=np.float64)
    if qpos0.shape != (model.nq,) or not np.isfinite(qpos0).all():
        raise ValueError(f"qpos0 must be {model.nq} finite numbers (the model's nq), got shape {qpos0.shape}")
    return qpos0.copy()


def _joint_dofs(model: mujoco.MjModel, joint: int) -> range:
    adr = int(model.jnt_dofadr[joint])
    return range(adr, adr + _JOINT_NDOF[int(model.jnt_type[joint])])


def actuated_dofs(model: mujoco.MjModel, qpos0=None) -> np.ndarray:
    """The dofs (indices into ``qvel``, sorted) that the model's actuators move.

    Joint transmissions move their joint's dofs; a fixed tendon moves the joints it couples
    (with a nonzero coefficient); any other transmission (spatial tendon, site, slider-crank,
    body) moves the dofs where its row of the actuator moment matrix at ``qpos0`` (``(nq,)``,
    default ``model.qpos0``) is nonzero. A joint with any moved dof contributes all its dofs,
    so a ball or free joint is always whole.

    :raises ValueError: the model has no actuators, or they move no dof.
    """
    if model.nu == 0:
        raise ValueError("the model has no actuators: reachability needs actuated dofs to move the site")
    qpos0 = _check_qpos0(model, qpos0)
    joints: set[int] = set()
    by_moment: list[int] = []
    for a in range(model.nu):
        trn, target = int(model.actuator_trntype[a]), int(model.actuator_trnid[a, 0])
        if trn in _JOINT_TRN:
            joints.add(target)
            continue
        if trn == _TENDON_TRN:
            adr, num = int(model.tendon_adr[target]), int(model.tendon_num[target])
            wraps = range(adr, adr + num)
            if num > 0 and all(int(model.wrap_type[w]) == _WRAP_JOINT for w in wraps):
                joints.update(int(model.wrap_objid[w]) for w in wraps if model.wrap_prm[w] != 0)
                continue
        by_moment.append(a)
    if by_moment:
        data = mujoco.MjData(model)
        data.qpos[:] = qpos0
        mujoco.mj_forward(model, data)
        moment = np.zeros((model.nu, model.nv))
        mujoco.mju_sparse2dense(
            moment, data.actuator_moment, data.moment_rownnz, data.moment_rowadr, data.moment_colind
        )
        for d in np.flatnonzero(np.any(moment[by_moment] != 0, axis=0)):
            joints.add(int(model.dof_jntid[d]))
    dofs = sorted(d for j in joints for d in _joint_dofs(model, j))
    if not dofs:
        raise ValueError(
            "the model's actuators move no dof (zero moment at qpos0): nothing can move the site"
        )
    return np.asarray(dofs, dtype=np.intp)


def _right_jacobian(phi: np.ndarray) -> np.ndarray:
    """``(3, 3)`` right Jacobian of SO(3)'s exponential map: the local angular velocity of
    ``q0 * exp(phi)`` per unit rate of the rotation vector ``phi``."""
    theta2 = float(phi @ phi)
    K = np.array([[0.0, -phi[2], phi[1]], [phi[2], 0.0, -phi[0]], [-phi[1], phi[0], 0.0]])
    if theta2 < 1e-12:
        a, b = 0.5, 1.0 / 6.0
    else:
        theta = np.sqrt(theta2)
        a, b = (1.0 - np.cos(theta)) / theta2, (theta - np.sin(theta)) / (theta2 * theta)
    return np.eye(3) - a * K + b * (K @ K)


class _Converged(Exception):
    """Raised from a residual evaluation that is close enough to stop the solver early."""


class _SiteIK:
    """The IK problem over a fixed set of dofs: residual ``p_site(q) - target`` ``(3,)`` and its
    Jacobian ``(3, n)`` for a tangent-space displacement ``x`` ``(n,)`` over ``dofs``."""

    def __init__(self, model: mujoco.MjModel, site: int, dofs: np.ndarray, qpos0: np.ndarray):
        self.model, self.site, self.dofs, self.qpos0 = model, site, dofs, qpos0
        self.data = mujoco.MjData(model)
        self.dq = np.zeros(model.nv)
        self.jacp = np.zeros((3, model.nv))
        self.x = None
        self.jac_valid = False
        # Rotation-vector triples (positions in x) of ball joints and free joints' rotations.
        self.rotations = []
        position = {int(d): i for i, d in enumerate(dofs)}
        for j in sorted({int(model.dof_jntid[d]) for d in dofs}):
            kind, adr = int(model.jnt_type[j]), int(model.jnt_dofadr[j])
            first = adr if kind == _BALL else adr + 3 if kind == _FREE else None
            if first is not None:
                self.rotations.append(slice(position[first], position[first] + 3))
        self.target = np.zeros(3)
        self.stop = 0.0
        self.best_x, self.best_d = None, np.inf

    def reset(self, target: np.ndarray, stop: float):
        self.target, self.stop = target, stop
        self.best_x, self.best_d = None, np.inf

    def qpos(self, x: np.ndarray) -> np.ndarray:
        """``(nq,)`` the pose ``mj_integratePos(qpos0, x)`` (a copy)."""
        self._pose(x)
        return self.data.qpos.copy()

    def _pose(self, x: np.ndarray):
        if self.x is not None and np.array_equal(x, self.x):
            return
        self.x = x.copy()
        self.dq[self.dofs] = x
        self.data.qpos[:] = self.qpos0
        mujoco.mj_integratePos(self.model, self.data.qpos, self.dq, 1.0)
        mujoco.mj_kinematics(self.model, self.data)
        self.jac_valid = False

    def residual(self, x: np.ndarray) -> np.ndarray:
        self._pose(x)
        r = self.data.site_xpos[self.site] - self.target
        d = float(np.sqrt(r @ r))
        if d < self.best_d:
            self.best_x, self.best_d = self.x, d
            if d <= self.stop:
                raise _Converged
        return r

    def descend(self, x: np.ndarray, lb: np.ndarray, ub: np.ndarray, iterations: int = 40) -> np.ndarray:
        """A fast bounded start for the least-squares solver: damped Gauss-Newton
        (Levenberg-Marquardt) steps ``(n,)`` on the dofs that no bound holds against the
        gradient, projected onto the bounds ``lb``, ``ub`` ``(n,)``. Returns the last accepted
        ``x`` ``(n,)``; raises :class:`_Converged` once within the stopping distance."""
        r = self.residual(x)
        cost = float(r @ r)
        damping = 1e-3
        moved = True
        for _ in range(iterations):
            if moved:
                J = self.jacobian(x)
                g = J.T @ r
                free = ~(((x <= lb) & (g > 0)) | ((x >= ub) & (g < 0)))
                if not free.any():
                    break
                Jf = J[:, free]
                JJ = Jf @ Jf.T
                scale = np.trace(JJ) / 3 + 1e-12
            A = JJ + damping * scale * np.eye(3)
            step = np.zeros_like(x)
            step[free] = -Jf.T @ np.linalg.solve(A, r)
            r_new = self.residual(np.clip(x + step, lb, ub))
            cost_new = float(r_new @ r_new)
            moved = cost_new < cost
            if moved:
                settled = np.sqrt(cost) - np.sqrt(cost_new) <= 1e-8  # metres
                x, r, cost = self.x, r_new, cost_new
                damping = max(damping / 4, 1e-9)
                if settled:
                    break
            else:
                damping *= 8
                if damping > 1e4:
                    break
        return x

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        self._pose(x)
        if not self.jac_valid:
            mujoco.mj_comPos(self.model, self.data)
            mujoco.mj_jacSite(self.model, self.data, self.jacp, None, self.site)
            self.jac_valid = True
        J = self.jacp[:, self.dofs]
        for s in self.rotations:
            J[:, s] = J[:, s] @ _right_jacobian(x[s])
        return J


def _bounds(model: mujoco.MjModel, dofs: np.ndarray, qpos0: np.ndarray):
    """Lower and upper bounds ``(n,)`` on ``x`` (relative to ``qpos0``) and a mask of
    unlimited hinges ``(n,)``."""
    lb, ub = np.full(len(dofs), -np.inf), np.full(len(dofs), np.inf)
    free_hinge = np.zeros(len(dofs), dtype=bool)
    for i, d in enumerate(dofs):
        j = int(model.dof_jntid[d])
        kind = int(model.jnt_type[j])
        if kind not in (_HINGE, _SLIDE):
            continue
        if model.jnt_limited[j]:
            q = qpos0[model.jnt_qposadr[j]]
            lb[i], ub[i] = model.jnt_range[j, 0] - q, model.jnt_range[j, 1] - q
        elif kind == _HINGE:
            free_hinge[i] = True
    return lb, ub, free_hinge


def _random_start(rng, lb, ub, free_hinge, rotations) -> np.ndarray:
    """A random ``x``: uniform within finite bounds, ``[-pi, pi]`` for unlimited hinges, a
    uniformly random axis turned by an angle uniform in ``[0, pi]`` for rotations, and no
    displacement of unlimited slides and free joints' positions."""
    bounded = np.isfinite(lb) & np.isfinite(ub)
    x = np.zeros(len(lb))
    x[bounded] = rng.uniform(lb[bounded], ub[bounded])
    x[free_hinge] = rng.uniform(-np.pi, np.pi, size=int(free_hinge.sum()))
    for s in rotations:
        axis = rng.normal(size=3)
        x[s] = axis / np.linalg.norm(axis) * rng.uniform(0.0, np.pi)
    return x


def _check_targets(targets) -> np.ndarray:
    try:
        targets = np.asarray(targets, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise ValueError(f"targets must be an (N, 3) array of numbers (metres): {e}") from None
    if targets.shape == (3,):
        targets = targets[None]
    if targets.ndim != 2 or targets.shape[1] != 3:
        raise ValueError(f"targets must have shape (N, 3) or (3,) (metres, world frame), got {targets.shape}")
    if not np.isfinite(targets).all():
        raise ValueError("targets must be finite")
    return targets


def reachability(
    model: mujoco.MjModel,
    site: str,
    targets,
    qpos0=None,
    *,
    tolerance: float = 0.01,
    restarts: int = 8,
    seed: int = 0,
) -> Reachability:
    """Whether the site ``site`` of ``model`` can reach each target, by bounded inverse kinematics.

    Solves, per target, the bounded nonlinear least-squares problem of the module docstring:
    projected damped Gauss-Newton steps, then (unless they got within ``tolerance / 10``)
    ``scipy.optimize.least_squares`` (method ``"trf"``), both with the analytic Jacobian of
    ``mj_jacSite`` (after ``mj_kinematics`` and ``mj_comPos``). The variables are the dofs
    :func:`actuated_dofs` finds, as a tangent-space displacement from ``qpos0`` (so ball and
    free joints work); every other dof stays at ``qpos0``. Limited hinges and slides are
    bounded by their ``jnt_range`` (a ``qpos0`` outside its range starts at the nearest
    bound; a zero-width range holds its joint still); limits of ball joints are ignored
    (their rotation is unbounded); unlimited joints are unbounded.

    IK starts from ``qpos0``; when that leaves the site farther than ``tolerance``, it
    restarts ``restarts`` times from random poses, drawn from a generator seeded by
    ``(seed, target index)`` (so a target's answer does not depend on the others): limited
    hinges and slides uniform within their range, unlimited hinges uniform in ``[-pi, pi]``
    about ``qpos0``, ball rotations by an angle uniform in ``[0, pi]`` about a random axis,
    unlimited slides and free joints' positions at ``qpos0``. It keeps the nearest pose. A
    solve stops once within ``tolerance / 10`` of its target; an unreachable target's
    distance is that of a local optimum to ~1e-6 m.

    :param model: the MuJoCo model.
    :param site: the name of the site that must reach the targets (e.g. ``"hand"``).
    :param targets: ``(N, 3)`` (or ``(3,)``, one target) metres, world frame.
    :param qpos0: ``(nq,)`` the start pose and the pose of the unactuated dofs (default
        ``model.qpos0``).
    :param tolerance: metres: reachable means within this distance.
    :param restarts: random restarts per target that the first start leaves out of reach.
    :param seed: seeds the restarts' generator.
    :returns: a :class:`Reachability` with ``distance`` ``(N,)`` and ``qpos`` ``(N, nq)``.
    :raises ValueError: unknown site (the message lists the model's sites), targets not
        ``(N, 3)`` or not finite, a model without actuators, ``qpos0`` not ``(nq,)``, a
        non-positive tolerance or a negative number of restarts.
    """
    site_id, targets, qpos0, tolerance = _check_arguments(model, site, targets, qpos0, tolerance, restarts)
    dofs = actuated_dofs(model, qpos0)
    lb, ub, free_hinge = _bounds(model, dofs, qpos0)
    keep = ~(ub <= lb)  # a zero-width range holds its joint still
    dofs, lb, ub, free_hinge = dofs[keep], lb[keep], ub[keep], free_hinge[keep]
    problem = _SiteIK(model, site_id, dofs, qpos0)
    x_first = np.clip(np.zeros(len(dofs)), lb, ub)
    distance = np.empty(len(targets))
    qpos = np.empty((len(targets), model.nq))
    for i, target in enumerate(targets):
        problem.reset(target, tolerance / 10)
        rng = None
        for start in range(int(restarts) + 1):
            if start == 0:
                x0 = x_first
            else:
                rng = np.random.default_rng([int(seed), i]) if rng is None else rng
                x0 = _random_start(rng, lb, ub, free_hinge, problem.rotations)
            try:
                x0 = problem.descend(x0, lb, ub)
                least_squares(
                    problem.residual, x0, jac=problem.jacobian, bounds=(lb, ub), method="trf",
                    ftol=1e-10, xtol=1e-10, gtol=1e-10, x_scale=1.0, max_nfev=100,
                )
            except _Converged:
                break
            if problem.best_d <= tolerance:
                break
        distance[i] = problem.best_d
        qpos[i] = problem.qpos(problem.best_x)
    return Reachability(distance=distance, qpos=qpos, tolerance=tolerance)


def _check_arguments(model, site, targets, qpos0, tolerance, restarts):
    """:func:`reachability`'s arguments checked: the site's id, targets (N, 3), qpos0 (nq,) and the
    tolerance as a float; ``ValueError`` with a one-line message otherwise."""
    if model.nu == 0:
        raise ValueError("the model has no actuators: reachability needs actuated dofs to move the site")
    site_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, site) if isinstance(site, str) else -1
    if site_id < 0:
        names = [model.site(i).name for i in range(model.nsite)]
        raise ValueError(f"unknown site {site!r}; the model's sites are {names}")
    targets = _check_targets(targets)
    qpos0 = _check_qpos0(model, qpos0)
    tolerance = float(tolerance)
    if not (np.isfinite(tolerance) and tolerance > 0):
        raise ValueError(f"tolerance must be a positive number of metres, got {tolerance}")
    if int(restarts) != restarts or restarts < 0:
        raise ValueError(f"restarts must be a non-negative integer, got {restarts}")
    return site_id, targets, qpos0, tolerance
