"""Forward kinematics of tracked sites, in torch, through pytorch-kinematics.

The chain is built from the compiled ``mujoco.MjModel`` with pytorch-kinematics' own
``Chain``, ``Frame``, ``Joint`` and ``Link`` classes, not through its MJCF loader (which
on mujoco 4 fails on the model's joint ids, rejects bodies with several joints, ignores
a joint's ``pos`` and knows only hinges and slides).

MuJoCo places a body at ``T_parent @ T(body.pos, body.quat)`` and then applies its joints
in order, each about its anchor: joint ``i`` with position ``p_i`` (body frame) multiplies
``T(p_i) @ J_i(q_i - qpos0_i) @ T(-p_i)`` on the right (``mj_kinematics``). Here every
joint becomes one frame, whose link offset carries ``T(-p_{i-1})`` (or the body's pose
for the first joint) and whose joint offset carries ``T(p_i)``; a fixed frame with link
offset ``T(-p_n)`` then stands for the body, and sites hang off it.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytorch_kinematics as pk
import pytorch_kinematics.transforms as tf
import torch
from pytorch_kinematics.frame import Frame, Joint, Link

__all__ = ["Kinematics"]

_JOINT_TYPES = {int(mujoco.mjtJoint.mjJNT_HINGE): "revolute", int(mujoco.mjtJoint.mjJNT_SLIDE): "prismatic"}


def _transform(pos, quat=(1.0, 0.0, 0.0, 0.0), dtype=torch.float64) -> tf.Transform3d:
    return tf.Transform3d(
        pos=torch.as_tensor(np.asarray(pos, dtype=float), dtype=dtype),
        rot=torch.as_tensor(np.asarray(quat, dtype=float), dtype=dtype),
        dtype=dtype,
    )


class Kinematics:
    """Positions and Jacobians of a model's tracked sites as torch functions of ``qpos``.

    ``forward(q)`` maps ``q`` of shape ``(..., nq)`` (MuJoCo's qpos order) to site
    positions ``(..., n_sites, 3)``; ``jacobian(q)`` gives ``d p / d q`` of shape
    ``(..., n_sites, 3, nq)``, the geometric Jacobian (``mj_jacSite``'s translational
    part): ``axis x (p_site - anchor)`` for a hinge that is an ancestor of the site,
    ``axis`` for a slide, zero otherwise.

    :param model: a model whose joints are hinges or slides (so ``nq == nv``), each with a name.
    :param sites: the tracked sites, in the order ``forward`` returns them.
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
        for j in range(model.njnt):
            if int(model.jnt_type[j]) not in _JOINT_TYPES:
                raise ValueError(
                    f"joint {model.joint(j).name!r} is not a hinge or slide: Kinematics (and Body) "
                    "need nq == nv"
                )
            if not model.joint(j).name:
                raise ValueError(f"joint {j} has no name: Kinematics needs named joints")
        self.sites = sites
        self.dtype = dtype
        self.nq = model.nq
        root = Frame(
            "world",
            link=Link("world", offset=_transform([0, 0, 0], dtype=dtype)),
            joint=Joint("world_fixed", dtype=dtype),
        )
        self._add_children(model, root, 0)
        self.chain = pk.Chain(root, dtype=dtype)
        names = self.chain.get_joint_parameter_names()
        # chain parameter i is MuJoCo qpos index perm[i]
        self._perm = torch.tensor([int(model.jnt_qposadr[model.joint(n).id]) for n in names])
        self._qpos0 = torch.as_tensor(model.qpos0[self._perm.numpy()], dtype=dtype)
        self._site_frames = torch.as_tensor(
            self.chain.get_frame_indices(*[f"site:{s}" for s in sites])
        ).clone()
        self._dof_frames = self.chain._dof_frame_indices
        self._revolute = self.chain._dof_is_revolute
        self._axes = self.chain.axes
        self._ancestor = self.chain._dof_ancestor_mask[:, self._site_frames].T  # (n_sites, n_joints)

    def _add_children(self, model, parent: Frame, body_id: int) -> None:
        dtype = self.dtype
        for site in range(model.nsite):
            if model.site_bodyid[site] == body_id and model.site(site).name in self.sites:
                name = f"site:{model.site(site).name}"
                parent.add_child(
                    Frame(
                        name,
                        link=Link(
                            name, offset=_transform(model.site_pos[site], model.site_quat[site], dtype)
                        ),
                        joint=Joint(name, dtype=dtype),
                    )
                )
        for child in range(1, model.nbody):
            if model.body_parentid[child] != body_id:
                continue
            bname = model.body(child).name or f"body{child}"
            frame_parent = parent
            offset = _transform(model.body_pos[child], model.body_quat[child], dtype)
            adr, num = int(model.body_jntadr[child]), int(model.body_jntnum[child])
            for j in range(adr, adr + num):
                jname = model.joint(j).name
                anchor = model.jnt_pos[j]
                joint = Joint(
                    jname,
                    offset=_transform(anchor, dtype=dtype),
                    joint_type=_JOINT_TYPES[int(model.jnt_type[j])],
                    axis=tuple(model.jnt_axis[j]),
                    dtype=dtype,
                )
                frame = Frame(f"joint:{jname}", link=Link(f"joint:{jname}", offset=offset), joint=joint)
                frame_parent.add_child(frame)
                frame_parent = frame
                offset = _transform(-anchor, dtype=dtype)
            body_frame = Frame(
                f"body:{bname}",
                link=Link(f"body:{bname}", offset=offset),
                joint=Joint(f"body:{bname}_fixed", dtype=dtype),
            )
            frame_parent.add_child(body_frame)
            self._add_children(model, body_frame, child)

    def _chain_input(self, q):
        q = torch.as_tensor(q, dtype=self.dtype)
        if q.shape[-1] != self.nq:
            raise ValueError(f"q must have last dimension nq={self.nq}, got shape {tuple(q.shape)}")
        batch = q.shape[:-1]
        th = q.reshape(-1, self.nq)[:, self._perm] - self._qpos0
        return th, batch

    def transforms(self, q) -> torch.Tensor:
        """World transforms of every chain frame, ``(n_frames, B, 4, 4)`` for flattened ``q``."""
        th, _ = self._chain_input(q)
        return self.chain.forward_kinematics_tensor(th)

    def forward(self, q) -> torch.Tensor:
        """Tracked site positions, ``(..., n_sites, 3)``, for ``q`` of shape ``(..., nq)``."""
        th, batch = self._chain_input(q)
        T = self.chain.forward_kinematics_tensor(th)
        p = T[self._site_frames, :, :3, 3]  # (n_sites, B, 3)
        return p.permute(1, 0, 2).reshape(*batch, len(self.sites), 3)

    __call__ = forward

    def jacobian(self, q) -> torch.Tensor:
        """``d site / d qpos``, ``(..., n_sites, 3, nq)``, columns in MuJoCo's qpos order."""
        return self.forward_and_jacobian(q)[1]

    def forward_and_jacobian(self, q) -> tuple[torch.Tensor, torch.Tensor]:
        """:meth:`forward` and :meth:`jacobian` from one pass of forward kinematics:
        positions ``(..., n_sites, 3)`` and ``d site / d qpos`` ``(..., n_sites, 3, nq)``.

        Column j of the Jacobian is ``a_j x (p - o_j)`` for a hinge with world axis ``a_j``
        through ``o_j`` (``a_j`` for a slide), zero where joint j is not an ancestor of the site.
        """
        th, batch = self._chain_input(q)
        T = self.chain.forward_kinematics_tensor(th)
        p = T[self._site_frames, :, :3, 3].permute(1, 0, 2)  # (B, S, 3)
        Tj = T[self._dof_frames]  # (J, B, 4, 4)
        axis = torch.einsum("jbkl,jl->bjk", Tj[..., :3, :3], self._axes)  # (B, J, 3)
        anchor = Tj[..., :3, 3].permute(1, 0, 2)  # (B, J, 3)
        lever = p[:, :, None, :] - anchor[:, None, :, :]  # (B, S, J, 3)
        rot = torch.linalg.cross(axis[:, None].expand_as(lever), lever, dim=-1)
        cols = torch.where(self._revolute[None, None, :, None], rot, axis[:, None].expand_as(lever))
        cols = cols * self._ancestor[None, :, :, None]
        J = torch.zeros(p.shape[0], len(self.sites), 3, self.nq, dtype=self.dtype)
        J[..., self._perm] = cols.permute(0, 1, 3, 2)
        return (p.reshape(*batch, len(self.sites), 3),
                J.reshape(*batch, len(self.sites), 3, self.nq))
