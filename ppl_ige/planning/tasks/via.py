"""A reach that passes a via-point off the straight line: curved hand paths.

People's hand paths between two points on a table are not straight: the hand lifts off the
surface and swings out before it comes down on the target. Flash & Hogan (1985, J. Neurosci.
5:1688) model such a path as optimal through a via-point; here the via-point is given relative
to each reach's own straight line, so one offset ``L`` (a vector in the world frame, the same for
every target) curves every reach alike:

.. math::

    J_L = J + u \\,\\lVert P_g \\,(p(x_{t_v}) - p(x_0) - L) \\rVert^2,
    \\qquad P_g = I - \\hat g \\hat g^\\top,\\quad
    \\hat g = \\frac{g - p(x_0)}{\\lVert g - p(x_0) \\rVert},\\quad t_v = \\mathrm{round}(\\varphi T),

with ``J`` the cost of :class:`~ppl_ige.planning.tasks.reach.ReachTask`.

Or the offset is given in each reach's own frame, as a share of its length (``bend``
``(b_up, b_side)``, with an ``up`` direction), so that reaches of every length and direction
bend alike, the same shape scaled (hand paths keep their shape when scaled: Morasso 1981,
Exp. Brain Res. 42:223; Flash & Hogan 1985):

.. math::

    L_g = d \\,(b_{up}\\, \\hat u_g + b_{side}\\, \\hat g \\times \\hat u_g),\\qquad
    \\hat u_g = \\frac{P_g\\, up}{\\lVert P_g\\, up \\rVert},\\quad d = \\lVert g - p(x_0) \\rVert.

Only the part of the
offset across the line counts (``P_g`` projects it out of the line's direction), so the via
term says where the hand is off the line at phase ``φ`` and leaves how far along it the hand
has come to the rest of the cost (the timing). The weight is scaled as the final position's,
``u = via_weight / d²``. The derivatives stay Gauss-Newton (``l_xx += 2 u J^T P_g J``).
"""

from __future__ import annotations

import numpy as np

from .reach import ReachTask

__all__ = ["ViaOffsetReachTask"]


class ViaOffsetReachTask(ReachTask):
    """:class:`~.reach.ReachTask` through a via-point at offset ``L`` from the straight line
    (module docstring).

    :param offset: ``L``, (3,) metres in the world frame, the same for every goal.
    :param bend: ``(b_up, b_side)``, shares of each reach's length (module docstring), instead of
        ``offset``; needs ``up``.
    :param up: (3,) the up direction of ``bend`` (any length; not along a reach).
    :param phase: ``φ`` in (0, 1): the via-point's time as a share of the horizon (0.5: half way).
    :param via_weight: the via term's weight, scaled by ``1/d²`` with ``scaling="body"``.
    :param kwargs: :class:`~.reach.ReachTask`'s arguments.
    """

    def __init__(self, site="hand", targets=None, *args, offset=None, phase: float = 0.5,
                 via_weight: float = 100.0, bend=None, up=None, **kwargs):
        super().__init__(site, targets, *args, **kwargs)
        if bend is not None and offset is not None:
            raise ValueError("give the via-point as offset (world frame) or as bend (each reach's frame), "
                             "not both")
        offset = np.asarray(offset if offset is not None else (0.0, 0.0, 0.0), dtype=float)
        if offset.shape != (3,) or not np.isfinite(offset).all():
            raise ValueError(f"offset must be a finite [x, y, z] in metres, got {offset.tolist()}")
        self.bend = self.up = None
        if bend is not None:
            b = np.asarray(bend, dtype=float)
            u = np.asarray(up if up is not None else np.full(3, np.nan), dtype=float)
            if b.shape != (2,) or not np.isfinite(b).all() or np.abs(b).max() > 1:
                raise ValueError(f"bend must be finite [up, side] shares of the reach's length within 1, got "
                                 f"{b.tolist()}")
            if u.shape != (3,) or not np.isfinite(u).all() or np.linalg.norm(u) < 1e-9:
                raise ValueError("bend needs up, a non-zero finite [x, y, z], got "
                                 f"{None if up is None else u.tolist()}")
            self.bend, self.up = b, u / np.linalg.norm(u)
        if not (np.isfinite(phase) and 0 < phase < 1):
            raise ValueError(f"phase must lie strictly between 0 and 1, got {phase}")
        if not (np.isfinite(via_weight) and via_weight >= 0):
            raise ValueError(f"via_weight must be a finite non-negative number, got {via_weight}")
        self.offset = offset
        self.phase = float(phase)
        self.via_weight = float(via_weight)

    def cache_key(self):
        bend = None if self.bend is None else (tuple(self.bend), tuple(self.up))
        return super().cache_key() + ("via", self.offset, self.phase, self.via_weight, bend)

    def __repr__(self):
        return (f"ViaOffsetReachTask(site={self.site!r}, batch_shape={self.batch_shape}, "
                f"offset={self.offset.tolist() if self.bend is None else None}, "
                f"bend={None if self.bend is None else self.bend.tolist()}, phase={self.phase:g})")

    def with_targets(self, targets, arrival_frames=None) -> "ViaOffsetReachTask":
        return ViaOffsetReachTask(
            self.site, targets, self.control_weight, self.position_weight, self.velocity_weight,
            self.running_position_weight, arrival_frames, self.hold_weight, scaling=self.scaling,
            tolerance=self.tolerance, reference_skip=self.reference_skip,
            offset=self.offset if self.bend is None else None, phase=self.phase, via_weight=self.via_weight,
            bend=self.bend, up=self.up,
        )

    def via_frame(self, T: int) -> int:
        """``t_v``, the via-point's state index on a horizon of ``T`` steps (1..T-1 when T > 1)."""
        return int(min(max(round(self.phase * T), 1), max(T - 1, 1)))

    def offsets(self, start, goals) -> np.ndarray:
        """``L_g`` (N, 3) metres: the via-point's offset for reaches from ``start`` (N, 3) to
        ``goals`` (N, 3): ``offset`` for every reach, or ``bend`` in each reach's frame (module
        docstring; zero for a reach of zero length or along ``up``)."""
        start, goals = np.asarray(start, dtype=float), np.asarray(goals, dtype=float)
        return self._offsets(*_unit_lines(goals - start))

    def _offsets(self, g, d) -> np.ndarray:
        """``L_g`` (N, 3) from each reach's unit direction ``g`` (N, 3) and length ``d`` (N, 1)."""
        if self.bend is None:
            return np.broadcast_to(self.offset, g.shape)
        u = self.up - (g @ self.up)[:, None] * g
        n = np.linalg.norm(u, axis=-1, keepdims=True)
        u = np.divide(u, n, out=np.zeros_like(u), where=n > 1e-9)
        return d * (self.bend[0] * u + self.bend[1] * np.cross(g, u))

    def _via_terms(self, body, X, idx):
        """``(t_v, P_g (N, 3, 3), p(x_0) + L_g (N, 3), u (N,))``: the via frame, the projector
        across each goal's line, the via-point's place (the site's start plus the offset) and the
        weight per goal."""
        idx = np.asarray(idx)
        T = X.shape[1] - 1
        tv = self.via_frame(T)
        p0 = body.site_positions(X[:, 0], self.site)[:, 0]
        g, norm = _unit_lines(self._flat[idx] - p0)
        proj = np.eye(3)[None] - g[:, :, None] * g[:, None, :]
        if self.scaling == "none":
            u = np.full(len(idx), self.via_weight)
        else:
            floor = 0.01 if self.tolerance is None else self.tolerance
            u = self.via_weight / np.maximum(norm[:, 0], floor) ** 2
        return tv, proj, p0 + self._offsets(g, norm), u

    def cost(self, body, X, U, idx) -> np.ndarray:
        J = super().cost(body, X, U, idx)
        if self.via_weight == 0:
            return J
        tv, proj, via, u = self._via_terms(body, X, idx)
        r = body.site_positions(X[:, tv], self.site)[:, 0] - via
        return J + u * np.einsum("nk,nkl,nl->n", r, proj, r)

    def derivatives(self, body, X, U, idx):
        lx, lu, lxx, luu, lux = super().derivatives(body, X, U, idx)
        if self.via_weight == 0:
            return lx, lu, lxx, luu, lux
        nv = body.nv
        tv, proj, via, u = self._via_terms(body, X, idx)
        P, Jac = body.site_jacobians(X[:, tv : tv + 1], self.site)
        P, Jac = P[:, 0, 0], Jac[:, 0, 0]  # (N, 3), (N, 3, nv)
        e = np.einsum("nkl,nl->nk", proj, P - via)
        lx[:, tv, :nv] += 2 * u[:, None] * np.einsum("nkq,nk->nq", Jac, e)
        lxx[:, tv, :nv, :nv] += 2 * u[:, None, None] * np.einsum("nkq,nkl,nlr->nqr", Jac, proj, Jac)
        return lx, lu, lxx, luu, lux


def _unit_lines(line):
    """``(ĝ (N, 3), d (N, 1))``: each line's unit direction (zero for a zero line) and length."""
    d = np.linalg.norm(line, axis=-1, keepdims=True)
    return np.divide(line, d, out=np.zeros_like(line), where=d > 1e-12), d
