"""Forward kinematics and Jacobians of tracked sites, in torch, over a MuJoCo body tree.

This is ``mj_kinematics`` followed by ``mj_jacSite`` (translational part), written as
batched torch operations on 4x4 homogeneous transforms, for hinge, slide, ball and free
joints (so ``nq`` may differ from ``nv``). The constants come from the compiled
``mujoco.MjModel``: ``body_parentid``, ``body_pos``, ``body_quat``, ``body_jntadr``,
``body_jntnum``, ``jnt_type``, ``jnt_pos``, ``jnt_axis``, ``jnt_qposadr``, ``qpos0``,
``dof_jntid``, ``site_bodyid`` and ``site_pos``.

Forward kinematics (``mj_kinematics``). Bodies are visited in id order (MuJoCo numbers a
parent before its children). A body without a free joint is at

    T_b = T_parent @ T(body_pos, body_quat) @ L_1 @ ... @ L_n,

its joints applied in order, each about its anchor ``p`` (``jnt_pos``, body frame):
``L = T(p) @ [[R, 0], [0, 1]] @ T(-p) = [[R, p - R p], [0, 1]]``, where

- hinge: ``R = exp(θ [a]x) = I + sin θ [a]x + (1 - cos θ) [a]x²`` (Rodrigues), the rotation
  by ``θ = q - qpos0`` about its unit axis ``a`` (``jnt_axis``, body frame);
- slide: ``L = T(a (q - qpos0))``;
- ball: ``R = R(u / |u|)``, the rotation of its quaternion ``u = (w, x, y, z)`` in qpos,
  normalized as ``mju_normalize4`` does (``(1, 0, 0, 0)`` when ``|u| < 1e-15``).

A body with a free joint (MuJoCo allows those only in children of the world, alone in
their body) takes its world pose from ``qpos = (x (3), u (4))`` directly, ignoring
``body_pos`` and ``body_quat``: ``T_b = [[R(u / |u|), x], [0, 1]]``. A site is at
``p_s = R_b site_pos + x_b`` on its body's ``T_b = [[R_b, x_b], [0, 1]]``. Mocap bodies stay
at their model pose (``body_pos``, ``body_quat``).

Jacobians (``mj_jacSite``, from ``cdof`` of ``mj_comPos``). Column d (MuJoCo's dof order)
of ``d p_s / d v`` is zero unless the dof's joint is in ``p_s``'s body or an ancestor, and
otherwise, with ``[[R, x], [0, 1]]`` the joint's frame (its body's transform up to and
including the joint):

- hinge: ``w x (p_s - o)``, with world axis ``w = R a`` and world anchor ``o = R p + x``;
- slide: ``w = R a``;
- ball (3 dofs, the angular velocity in the body's frame): ``w_k x (p_s - o)``, ``w_k`` the
  k-th column of the body's rotation ``R_b`` (MuJoCo refuses a rotation after a ball in its
  body, so this is also the frame just after the ball) and ``o`` the joint's anchor;
- free (6 dofs): the world axes ``e_k`` (the linear velocity, world frame), then
  ``w_k x (p_s - x_b)`` with ``w_k`` the columns of ``R_b`` (the angular velocity, body frame).
"""

from __future__ import annotations

import mujoco
import numpy as np
import torch

__all__ = ["Kinematics"]

_HINGE = int(mujoco.mjtJoint.mjJNT_HINGE)
_SLIDE = int(mujoco.mjtJoint.mjJNT_SLIDE)
_BALL = int(mujoco.mjtJoint.mjJNT_BALL)
_FREE = int(mujoco.mjtJoint.mjJNT_FREE)
_MINVAL = 1e-15  # mjMINVAL: mju_normalize4 sets shorter quaternions to the identity


def _skew(a: np.ndarray) -> np.ndarray:
    """``[a]x`` of shape (3, 3), with ``[a]x v = a x v``, for a vector ``a`` of shape (3,)."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def _affine(M: np.ndarray, t, corner: float = 1.0) -> np.ndarray:
    """``[[M, t], [0, corner]]`` of shape (4, 4) from M (3, 3) and t (3,)."""
    T = np.zeros((4, 4))
    T[:3, :3], T[:3, 3], T[3, 3] = M, t, corner
    return T


def _body_pose(model: mujoco.MjModel, b: int) -> np.ndarray:
    """``T(body_pos, body_quat)`` of body b, (4, 4): its pose in its parent's frame."""
    R = np.empty(9)
    mujoco.mju_quat2Mat(R, model.body_quat[b])
    return _affine(R.reshape(3, 3), model.body_pos[b])


def _normalized(u: torch.Tensor) -> torch.Tensor:
    """Quaternions ``(..., 4)`` over their norms, as ``mju_normalize4``: one shorter than 1e-15
    becomes ``(1, 0, 0, 0)``."""
    n = torch.linalg.vector_norm(u, dim=-1, keepdim=True)
    identity = torch.zeros_like(u)
    identity[..., 0] = 1.0
    return torch.where(n < _MINVAL, identity, u / n.clamp_min(_MINVAL))


def _rotation(u: torch.Tensor) -> torch.Tensor:
    """Rotation matrices ``(..., 3, 3)`` of unit quaternions ``u = (w, x, y, z)``, (..., 4):

    ``R = [[1 - 2(y² + z²), 2(xy - wz), 2(xz + wy)], [2(xy + wz), 1 - 2(x² + z²), 2(yz - wx)],
    [2(xz - wy), 2(yz + wx), 1 - 2(x² + y²)]]``.
    """
    w, x, y, z = u.unbind(-1)
    entries = (
        1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
        2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
        2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y),
    )
    return torch.stack(entries, -1).reshape(*u.shape[:-1], 3, 3)


def _homogeneous(R: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
    """``[[R, t], [0, 1]]`` of shape (..., 4, 4) from R (..., 3, 3) and t (..., 3)."""
    bottom = torch.zeros(*R.shape[:-2], 1, 4, dtype=R.dtype)
    bottom[..., 3] = 1.0
    return torch.cat([torch.cat([R, t[..., None]], -1), bottom], -2)


class _Hinges:
    """``P L`` of hinges, ``P`` fixed: ``P E + sin θ P A + (1 - cos θ) P B`` with ``E = I``,
    ``A = [[K, -K p], [0, 0]]``, ``B = [[K², -K² p], [0, 0]]``, ``K = [a]x`` (Rodrigues),
    evaluated as ``P (E + B) + sin θ P A - cos θ P B``."""

    def __init__(self, model, joints, pre, tensor):
        adr = model.jnt_qposadr[joints]
        self.q, self.q0 = torch.as_tensor(adr), tensor(model.qpos0[adr])[:, None, None, None]
        A, B = [], []
        for j in joints:
            K, p = _skew(model.jnt_axis[j]), model.jnt_pos[j]
            A.append(pre[j] @ _affine(K, -K @ p, 0))
            B.append(pre[j] @ _affine(K @ K, -K @ K @ p, 0))
        self.A, self.B = tensor(A)[:, None], tensor(B)[:, None]
        self.EB = tensor([pre[j] for j in joints])[:, None] + self.B

    def __call__(self, q: torch.Tensor) -> torch.Tensor:
        """(n, B, 4, 4) for q (B, nq)."""
        th = q.T[self.q][..., None, None] - self.q0
        return torch.addcmul(torch.addcmul(self.EB, torch.sin(th), self.A), torch.cos(th), self.B, value=-1)


class _Slides:
    """``P L`` of slides: ``P + (q - qpos0) P S`` with ``S = [[0, a], [0, 0]]``."""

    def __init__(self, model, joints, pre, tensor):
        adr = model.jnt_qposadr[joints]
        self.q, self.q0 = torch.as_tensor(adr), tensor(model.qpos0[adr])[:, None, None, None]
        self.E = tensor([pre[j] for j in joints])[:, None]
        self.S = tensor([pre[j] @ _affine(np.zeros((3, 3)), model.jnt_axis[j], 0) for j in joints])[:, None]

    def __call__(self, q: torch.Tensor) -> torch.Tensor:
        """(n, B, 4, 4) for q (B, nq)."""
        return self.E + (q.T[self.q][..., None, None] - self.q0) * self.S


class _Balls:
    """``P L`` of ball joints: ``P [[R, p - R p], [0, 1]]``, ``R`` from the normalized quaternion."""

    def __init__(self, model, joints, pre, tensor):
        self.q = torch.as_tensor(model.jnt_qposadr[joints][:, None] + np.arange(4))  # (n, 4)
        self.p = tensor(model.jnt_pos[joints])  # (n, 3)
        P = np.array([pre[j] for j in joints])
        self.P = None if np.array_equal(P, np.broadcast_to(np.eye(4), P.shape)) else tensor(P)

    def __call__(self, q: torch.Tensor) -> torch.Tensor:
        """(n, B, 4, 4) for q (B, nq)."""
        R = _rotation(_normalized(q[:, self.q].transpose(0, 1)))  # (n, B, 3, 3)
        L = _homogeneous(R, self.p[:, None] - torch.einsum("nbkl,nl->nbk", R, self.p))
        return L if self.P is None else torch.einsum("nkl,nblm->nbkm", self.P, L)


class _Frees:
    """World poses of free bodies: ``[[R(u / |u|), x], [0, 1]]`` from ``qpos = (x, u)``."""

    def __init__(self, model, joints, pre, tensor):
        self.q = torch.as_tensor(model.jnt_qposadr[joints][:, None] + np.arange(7))  # (n, 7)

    def __call__(self, q: torch.Tensor) -> torch.Tensor:
        """(n, B, 4, 4) for q (B, nq)."""
        xu = q[:, self.q].transpose(0, 1)  # (n, B, 7)
        return _homogeneous(_rotation(_normalized(xu[..., 3:])), xu[..., :3])


def _apply(T: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    """``T_i v_i``: T (n, B, 4, 4) and homogeneous vectors v (n, 4, k) give (n, B, 4, k), as one
    batched product over n (a batched product over B of tiny matrices is slower)."""
    n, B = T.shape[:2]
    return torch.bmm(T.reshape(n, B * 4, 4), v).reshape(n, B, 4, v.shape[-1])


def _cross_columns(w: torch.Tensor, p: torch.Tensor) -> torch.Tensor:
    """``w_d x p_s`` of shape (B, S, 3, nv) for w (B, 3, nv) and p (B, S, 3), written out
    (broadcasting ``torch.linalg.cross`` is slower)."""
    wx, wy, wz = w[:, None].unbind(2)  # (B, 1, nv)
    px, py, pz = p[..., None].unbind(2)  # (B, S, 1)
    return torch.stack((wy * pz - wz * py, wz * px - wx * pz, wx * py - wy * px), 2)


_GROUPS = ((_HINGE, _Hinges), (_SLIDE, _Slides), (_BALL, _Balls), (_FREE, _Frees))


class Kinematics:
    """Positions and Jacobians of a model's tracked sites as torch functions of ``qpos``.

    ``forward(q)`` maps ``q`` of shape ``(..., nq)`` (MuJoCo's qpos order; quaternions of
    ball and free joints as ``w, x, y, z``, normalized here) to site positions
    ``(..., n_sites, 3)``; ``jacobian(q)`` gives ``d p / d v`` of shape
    ``(..., n_sites, 3, nv)``, columns in MuJoCo's dof order: ``mj_jacSite``'s
    translational part (equations in the module docstring). With only hinges and slides
    ``nv == nq`` and this is ``d p / d q``.

    :param model: a compiled model (hinge, slide, ball and free joints; names not needed).
    :param sites: the tracked sites' names, in the order ``forward`` returns them.
    :param dtype: float64 by default, so positions agree with MuJoCo to ~1e-12 m.
    """

    def __init__(self, model: mujoco.MjModel, sites, dtype=torch.float64):
        sites = tuple(sites)
        if not sites:
            raise ValueError("Kinematics needs at least one tracked site")
        for s in sites:
            if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, s) < 0:
                known = [model.site(i).name for i in range(model.nsite)]
                raise ValueError(f"unknown site {s!r}; the model's sites are {known}")
        self.sites = sites
        self.dtype = dtype
        self.nq = model.nq
        self.nv = model.nv
        self.nbody = model.nbody
        self._init_joints(model)
        self._init_tree(model)
        self._init_sites(model)
        self._init_dofs(model)

    def _tensor(self, a) -> torch.Tensor:
        return torch.as_tensor(np.asarray(a, dtype=float), dtype=self.dtype)

    def _init_joints(self, model) -> None:
        """The joints' transforms by type; a body's first joint absorbs ``P = T(body_pos,
        body_quat)`` (free joints excepted), the others have ``P = I``."""
        self._types = model.jnt_type.astype(int)
        first = {int(model.body_jntadr[b]) for b in range(model.nbody) if model.body_jntnum[b]}
        pre = [_body_pose(model, model.jnt_bodyid[j]) if j in first else np.eye(4) for j in range(model.njnt)]
        self._groups, self._joint_rows = [], [None] * model.njnt
        for t, group in _GROUPS:
            joints = np.flatnonzero(self._types == t)
            if len(joints):
                for row, j in enumerate(joints):
                    self._joint_rows[j] = (len(self._groups), row)  # joint j: row of group's output
                self._groups.append(group(model, joints, pre, self._tensor))

    def _init_tree(self, model) -> None:
        """Per body: its parent, its fixed pose ``T(body_pos, body_quat)`` (used when it has no
        joint), its joints and its ancestors (itself included)."""
        self._parent = model.body_parentid.astype(int).tolist()
        self._body_pose = [self._tensor(_body_pose(model, b)) for b in range(model.nbody)]
        self._body_joints = [
            tuple(range(model.body_jntadr[b], model.body_jntadr[b] + model.body_jntnum[b]))
            for b in range(model.nbody)
        ]
        self._ancestors = [{0}]
        for b in range(1, model.nbody):
            self._ancestors.append(self._ancestors[self._parent[b]] | {b})

    def _init_sites(self, model) -> None:
        ids = [model.site(s).id for s in self.sites]
        self._site_body = [int(model.site_bodyid[i]) for i in ids]
        self._site_pos = self._tensor(np.c_[model.site_pos[ids], np.ones(len(ids))])[..., None]  # (S, 4, 1)

    def _init_dofs(self, model) -> None:
        """Per dof: its joint's frame (index into :meth:`_frames`), the body-frame axis and
        anchor that frame maps to the dof's world axis ``w`` and anchor ``o``, a constant
        world axis (free joints' translations), whether it rotates, and which sites it moves
        (module docstring). A ball's axes are its frame's (the body's final rotation, as
        MuJoCo refuses a rotation after a ball in its body)."""
        axis, anchor, world_axis, rotational = [], [], [], []
        for j, t in enumerate(self._types):
            if t in (_HINGE, _SLIDE):
                axis.append(model.jnt_axis[j])
                anchor.append(model.jnt_pos[j])
                world_axis.append(np.zeros(3))
                rotational.append(t == _HINGE)
                continue
            if t == _FREE:
                axis += [np.zeros(3)] * 3
                anchor += [np.zeros(3)] * 3
                world_axis += list(np.eye(3))
                rotational += [False] * 3
            axis += list(np.eye(3))
            anchor += [np.zeros(3) if t == _FREE else model.jnt_pos[j]] * 3
            world_axis += [np.zeros(3)] * 3
            rotational += [True] * 3
        self._dof_frames = (model.nbody + model.dof_jntid).tolist()
        h = np.stack([np.c_[axis, np.zeros(len(axis))], np.c_[anchor, np.ones(len(anchor))]], -1)
        self._dof_vectors = self._tensor(h.reshape(model.nv, 4, 2))  # columns: axis, anchor
        self._world_axis = self._tensor(np.reshape(world_axis, (-1, 3)).T) if np.any(world_axis) else None
        self._rotational = self._tensor(rotational)  # (nv,)
        dof_body = model.jnt_bodyid[model.dof_jntid]
        moves = np.array([[b in self._ancestors[s] for b in dof_body.tolist()] for s in self._site_body])
        self._moves = None if moves.all() else self._tensor(moves.reshape(len(self.sites), 1, model.nv))

    def _flat(self, q) -> tuple[torch.Tensor, tuple[int, ...]]:
        """``q`` (..., nq) as a tensor (B, nq), and its batch shape ``...``."""
        q = torch.as_tensor(q, dtype=self.dtype)
        if q.dim() == 0 or q.shape[-1] != self.nq:
            raise ValueError(f"q must have last dimension nq={self.nq}, got shape {tuple(q.shape)}")
        return q.reshape(-1, self.nq), q.shape[:-1]

    def _local(self, q: torch.Tensor) -> list[torch.Tensor]:
        """The joints' transforms ``P L`` (see :meth:`_init_joints`), (B, 4, 4) each, for q (B, nq)."""
        parts = [group(q) for group in self._groups]
        return [parts[g][row] for g, row in self._joint_rows]

    def _frames(self, q: torch.Tensor) -> list[torch.Tensor]:
        """World transforms (B, 4, 4) for q (B, nq): each body's ``T_b`` (index b), then each
        joint's frame, its body's transform up to and including the joint (index nbody + j)."""
        L = self._local(q)
        world = torch.eye(4, dtype=self.dtype).expand(q.shape[0], 4, 4)
        bodies, joints = [world], [None] * len(self._types)
        for b in range(1, self.nbody):
            parent = bodies[self._parent[b]] if self._parent[b] else None
            if not self._body_joints[b]:
                T = self._body_pose[b].expand_as(world) if parent is None else parent @ self._body_pose[b]
            for k, j in enumerate(self._body_joints[b]):
                if k:
                    T = T @ L[j]
                else:
                    T = L[j] if parent is None or self._types[j] == _FREE else parent @ L[j]
                joints[j] = T
            bodies.append(T)
        return bodies + joints

    def _site_positions(self, frames: list[torch.Tensor]) -> torch.Tensor:
        """``p_s = R_b site_pos + x_b`` of the tracked sites, (B, n_sites, 3)."""
        T = torch.stack([frames[b] for b in self._site_body])  # (S, B, 4, 4)
        return _apply(T, self._site_pos)[:, :, :3, 0].transpose(0, 1)

    def transforms(self, q) -> torch.Tensor:
        """World transforms of the bodies, ``[[xmat, xpos], [0, 1]]``, ``(..., nbody, 4, 4)``
        for ``q`` of shape ``(..., nq)``; body 0 is the world."""
        q, batch = self._flat(q)
        T = torch.stack(self._frames(q)[: self.nbody], 1)
        return T.reshape(*batch, self.nbody, 4, 4)

    def forward(self, q) -> torch.Tensor:
        """Tracked site positions, ``(..., n_sites, 3)``, for ``q`` of shape ``(..., nq)``."""
        q, batch = self._flat(q)
        return self._site_positions(self._frames(q)).reshape(*batch, len(self.sites), 3)

    __call__ = forward

    def jacobian(self, q) -> torch.Tensor:
        """``d site / d v``, ``(..., n_sites, 3, nv)``, columns in MuJoCo's dof order."""
        return self.forward_and_jacobian(q)[1]

    def forward_and_jacobian(self, q) -> tuple[torch.Tensor, torch.Tensor]:
        """:meth:`forward` and :meth:`jacobian` from one pass of forward kinematics:
        positions ``(..., n_sites, 3)`` and ``d site / d v`` ``(..., n_sites, 3, nv)``.

        Column d is ``w_d x (p - o_d)`` for a rotational dof of world axis ``w_d`` through
        ``o_d``, ``w_d`` for a translational one, zero where the dof does not move the site.
        """
        q, batch = self._flat(q)
        frames = self._frames(q)
        p = self._site_positions(frames)  # (B, S, 3)
        S = len(self.sites)
        if not self.nv:
            return p.reshape(*batch, S, 3), p.new_zeros(*batch, S, 3, 0)
        wo = _apply(torch.stack([frames[f] for f in self._dof_frames]), self._dof_vectors)  # (nv, B, 4, 2)
        w, o = wo[:, :, :3].permute(3, 1, 2, 0)  # world axes and anchors, (B, 3, nv) each
        if self._world_axis is not None:
            w = w + self._world_axis
        w_rot, w_trans = w * self._rotational, w * (1 - self._rotational)
        # w x (p - o) = w x p + o x w
        J = _cross_columns(w_rot, p) + (torch.linalg.cross(o, w_rot, dim=1) + w_trans)[:, None]
        if self._moves is not None:
            J = J * self._moves
        return p.reshape(*batch, S, 3), J.reshape(*batch, S, 3, self.nv)
