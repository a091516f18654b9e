"""A MuJoCo body drawn with matplotlib from its kinematics: the picture where no OpenGL is.

MuJoCo's offscreen renderer needs an OpenGL context (OSMesa, EGL or a display); a machine
without one still has the model and ``mj_kinematics``. :func:`body_geometry` places every geom
and site of a model at a pose in the world frame (``mj_kinematics``: ``geom_xpos``,
``geom_xmat``, ``site_xpos``, ``xpos``), and :func:`draw_body` projects them orthographically onto
a plane and draws them back to front (painter's algorithm on the depth along the view):

* a capsule or cylinder of radius ``r`` and half-length ``h`` (``geom_size``) is the segment
  ``c ± h z`` (``z`` the geom's third axis, which is how MuJoCo stores a ``fromto``), drawn as
  the projected segment widened by ``r`` (the convex hull of two discs: the outline of a capsule
  seen from any direction);
* a sphere or ellipsoid is a disc (radius ``geom_size[0]``, the ellipsoid's largest semi-axis);
* a box is the convex hull of its eight projected corners ``c + R (±a, ±b, ±c)``;
* a mesh, its bounding sphere (``geom_rbound``); planes (the floor) are left out;
* sites are points, tracked ones marked; the chain through named sites (shoulder, elbow,
  wrist, hand) a line, so a reader sees the links.
"""

from __future__ import annotations

import mujoco
import numpy as np

__all__ = ["VIEWS", "BodyGeometry", "body_geometry", "project", "draw_body", "GL_HINT"]

VIEWS = {
    "behind": np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0]]),
    "top": np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]),
    "side": np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]),
}
"""Projections (2, 3), rows the picture's horizontal and vertical axes in the world frame.
``"behind"``: from above, as the actor sees the table (``+x`` forward is up, ``+y`` the actor's
left is left), the layout of the reaching figures' 4x4 grids; ``"top"``: ``x`` right, ``y`` up;
``"side"``: ``x`` right, ``z`` up."""

GL_HINT = ("for MuJoCo's rendered view: apt-get install libosmesa6 and set MUJOCO_GL=osmesa "
           "(or MUJOCO_GL=egl with a GPU)")
"""The one line a drawn figure carries, saying how to get the rendered one."""

_SEGMENTS = (int(mujoco.mjtGeom.mjGEOM_CAPSULE), int(mujoco.mjtGeom.mjGEOM_CYLINDER))
_DISCS = (int(mujoco.mjtGeom.mjGEOM_SPHERE), int(mujoco.mjtGeom.mjGEOM_ELLIPSOID))
_BOX = int(mujoco.mjtGeom.mjGEOM_BOX)
_PLANE = int(mujoco.mjtGeom.mjGEOM_PLANE)
_MESH = int(mujoco.mjtGeom.mjGEOM_MESH)
_CORNERS = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], dtype=float)


class BodyGeometry:
    """The world-frame shapes of a model at one pose (:func:`body_geometry`).

    ``shapes``: one dict per drawn geom: ``kind`` ("segment", "disc" or "box"), ``name``,
    ``rgba`` (4,), ``points`` (the segment's two ends (2, 3), the disc's centre (1, 3) or the
    box's corners (8, 3), metres) and ``radius`` (0 for a box). ``sites``: name -> (3,) position.
    ``bodies``: name -> (3,) the body frame's origin (``xpos``).
    """

    def __init__(self, shapes: list, sites: dict, bodies: dict):
        self.shapes, self.sites, self.bodies = shapes, sites, bodies


def body_geometry(model: mujoco.MjModel, qpos) -> BodyGeometry:
    """Every geom (planes left out), site and body of ``model`` placed at ``qpos`` by ``mj_kinematics``.

    :param model: the compiled model.
    :param qpos: (nq,) the pose.
    :returns: the :class:`BodyGeometry`.
    :raises ValueError: ``qpos`` not (nq,) finite numbers.
    """
    qpos = np.asarray(qpos, dtype=np.float64).reshape(-1)
    if qpos.shape != (model.nq,) or not np.isfinite(qpos).all():
        raise ValueError(f"body_geometry: qpos must be {model.nq} finite numbers, got shape {qpos.shape}")
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)
    shapes = []
    for g in range(model.ngeom):
        kind = int(model.geom_type[g])
        if kind == _PLANE:
            continue
        centre, rot, size = data.geom_xpos[g].copy(), data.geom_xmat[g].reshape(3, 3), model.geom_size[g]
        shape = {"name": model.geom(g).name, "rgba": model.geom_rgba[g].copy()}
        if kind in _SEGMENTS:
            axis = rot[:, 2] * size[1]
            ends = np.stack([centre - axis, centre + axis])
            shape.update(kind="segment", points=ends, radius=float(size[0]))
        elif kind == _BOX:
            shape.update(kind="box", points=centre + (_CORNERS * size) @ rot.T, radius=0.0)
        else:
            radius = float(size.max() if kind in _DISCS else model.geom_rbound[g])
            shape.update(kind="disc", points=centre[None], radius=radius)
        shapes.append(shape)
    sites = {model.site(s).name: data.site_xpos[s].copy() for s in range(model.nsite)}
    bodies = {model.body(b).name: data.xpos[b].copy() for b in range(1, model.nbody)}
    return BodyGeometry(shapes, sites, bodies)


def project(points, view="behind") -> np.ndarray:
    """World points (..., 3) on the picture's plane (..., 2).

    :param view: a name of :data:`VIEWS` or a (2, 3) matrix with orthonormal rows.
    """
    P = VIEWS[view] if isinstance(view, str) else np.asarray(view, dtype=np.float64)
    return np.asarray(points, dtype=np.float64) @ P.T


def _depth(points, view) -> float:
    """How near the viewer a shape is: its mean along the view's normal (towards the viewer)."""
    P = VIEWS[view] if isinstance(view, str) else np.asarray(view, dtype=np.float64)
    normal = np.cross(P[0], P[1])
    return float(np.mean(np.asarray(points) @ normal))


def _hull(points: np.ndarray) -> np.ndarray:
    """The convex hull (m, 2) of 2-D points (n, 2), counter-clockwise (Andrew's monotone chain)."""
    pts = sorted(set(map(tuple, np.round(points, 12))))
    if len(pts) <= 2:
        return np.array(pts)

    def half(seq):
        out = []
        for p in seq:
            while len(out) >= 2 and ((out[-1][0] - out[-2][0]) * (p[1] - out[-2][1])
                                     - (out[-1][1] - out[-2][1]) * (p[0] - out[-2][0])) <= 0:
                out.pop()
            out.append(p)
        return out

    lower, upper = half(pts), half(reversed(pts))
    return np.array(lower[:-1] + upper[:-1])


def _outline(shape: dict, view) -> np.ndarray:
    """The projected outline (m, 2) of one shape of :func:`body_geometry`."""
    pts = project(shape["points"], view)
    if shape["radius"] > 0:
        angle = np.linspace(0.0, 2 * np.pi, 24, endpoint=False)
        disc = shape["radius"] * np.stack([np.cos(angle), np.sin(angle)], -1)
        pts = (pts[:, None, :] + disc[None]).reshape(-1, 2)
    return _hull(pts)


def draw_body(ax, model: mujoco.MjModel, qpos, view="behind", chain=("shoulder", "elbow", "wrist", "hand"),
              tracked=(), skip_sites=lambda name: False):
    """Draw ``model`` at ``qpos`` on the matplotlib axes ``ax`` (module docstring).

    :param view: a name of :data:`VIEWS` or a (2, 3) projection.
    :param chain: sites joined by a line (those the model has; the links of an arm).
    :param tracked: sites marked as what an observer sees.
    :param skip_sites: ``name -> bool``: sites drawn elsewhere (e.g. targets).
    :returns: the :class:`BodyGeometry` drawn.
    """
    from matplotlib.patches import Polygon

    geometry = body_geometry(model, qpos)
    for shape in sorted(geometry.shapes, key=lambda s: _depth(s["points"], view)):
        rgba = shape["rgba"]
        if rgba[3] <= 0:
            continue
        depth = _depth(shape["points"], view)
        face = 0.6 * rgba[:3] + 0.4               # lighter than the render: no shading, labels on top
        ax.add_patch(Polygon(_outline(shape, view), closed=True, facecolor=face, alpha=float(rgba[3]),
                             edgecolor=0.6 * rgba[:3], lw=0.6, zorder=1 + 0.001 * depth))
    links = [geometry.sites[s] for s in chain if s in geometry.sites]
    if len(links) >= 2:
        uv = project(np.stack(links), view)
        ax.plot(uv[:, 0], uv[:, 1], "-o", color="0.15", lw=1.4, ms=3, zorder=5, label="links (mj_kinematics)")
    for name in tracked:
        if name in geometry.sites:
            u, v = project(geometry.sites[name], view)
            ax.plot([u], [v], "o", mfc="none", mec="tab:green", ms=8, mew=1.6, zorder=6)
    others = [p for n, p in geometry.sites.items()
              if n not in chain and n not in tracked and not skip_sites(n)]
    if others:
        uv = project(np.stack(others), view)
        ax.plot(uv[:, 0], uv[:, 1], ".", color="0.4", ms=3, zorder=5)
    ax.set_aspect("equal")
    return geometry
