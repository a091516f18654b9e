"""Parking a car: drive down an aisle, turn in, stop in a spot facing its heading (report Fig. 1c).

The task protocol of :mod:`ppl_ige.planning.tasks` for the car of :mod:`ppl_ige.physics.car`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ...descriptions import check_known_keys

__all__ = ["ParkingCosts", "ParkTask"]


def _sigmoid(z):
    return 0.5 * (1.0 + np.tanh(0.5 * z))


@dataclass(frozen=True)
class ParkingCosts:
    """Weights of the parking cost (:class:`ParkTask`), SI units.

    The driver keeps to the aisle's centre line at the aisle's speed until it reaches its
    spot's turning point, ``turn_distance`` before the spot (along the aisle), then turns in
    and stops at the spot's centre facing its heading.

    :param aisle_speed: ``v_a``, the speed (m/s) drivers keep in the aisle.
    :param speed_tracking: ``w_s`` on ``((u_speed - v_a) g)²`` per control step, (m/s)⁻²: keep the
        aisle's speed while in the aisle.
    :param speed_control: ``w_u`` on ``u_speed²`` (and the inert tyre controls²) per control step.
    :param steer_control: ``w_δ`` on the commanded steering angle² per control step, rad⁻².
    :param lane: ``w_c`` on ``((p_y - aisle_y) g)²`` per control step, m⁻².
    :param turn_distance: ``d``: the aisle terms switch off ``d`` metres before the spot's x.
    :param turn_softness: ``σ``: width (m) of that switch, ``g(p_x) = 1 - sigmoid((p_x - s_x + d) / σ)``.
    :param approach: ``w_r`` on ``|(p - s)(1 - g)|²`` per control step, m⁻²: once past the turning
        point, get into the spot (no waiting in the aisle).
    :param position: ``w_p`` on the final squared distance to the spot centre, m⁻².
    :param heading: ``w_h`` on the final heading error ``|(cos, sin)(yaw) - (cos, sin)(θ)|²``.
    :param velocity: ``w_v`` on the final squared velocity and yaw rate.
    """

    aisle_speed: float = 3.0
    speed_tracking: float = 0.5
    speed_control: float = 0.02
    steer_control: float = 1.0
    lane: float = 2.0
    turn_distance: float = 5.0
    turn_softness: float = 0.5
    approach: float = 0.02
    position: float = 200.0
    heading: float = 200.0
    velocity: float = 50.0

    def __post_init__(self):
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if not (isinstance(v, (int, float)) and np.isfinite(v) and v >= 0):
                raise ValueError(f"ParkingCosts.{f.name} must be a finite number >= 0, got {v!r}")
        for name in ("speed_control", "steer_control", "turn_softness"):
            if getattr(self, name) <= 0:
                raise ValueError(f"ParkingCosts.{name} must be > 0")

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> "ParkingCosts":
        check_known_keys(cls, d, "ParkingCosts")
        return cls(**{k: float(v) for k, v in d.items()})


class ParkTask:
    """Park the car in ``spots``: drive down the aisle, turn in, stop at the spot facing its heading.

    State ``x = [p_x, p_y, yaw, δ, ṗ_x, ṗ_y, ω, δ̇]`` (the car's centre is its ``x``/``y``
    joints, :mod:`ppl_ige.physics.car`); controls ``u = [speed, steer, ·, ·]`` (the tyres'
    controls are inert). The aisle runs along +x. With ``s = (s_x, s_y)`` and ``θ`` a spot's
    centre and heading, ``c(yaw) = (cos yaw, sin yaw)`` and the aisle gate
    ``g(p_x) = 1 - sigmoid((p_x - s_x + d) / σ)`` (1 in the aisle before the spot's turning
    point, 0 after it):

    The weights are explicit, in the car's units (metres, radians, m/s), set by the scene's
    ``ParkingCosts`` and tuned with the car's geometry (the aisle gate, the turning point);
    unlike ``ReachTask`` they are not scaled from the body, which for one built car would only
    rename them.

    .. math::

        J = \\sum_{t<T} \\big[w_s ((u_{s,t} - v_a) g_t)^2 + w_u (u_{s,t}^2 + \\lVert u_{tyres,t}\\rVert^2)
              + w_δ u_{δ,t}^2
              + w_c ((p_{y,t} - y_a) g_t)^2 + w_r \\lVert (p_t - s)(1 - g_t) \\rVert^2\\big]
            + w_p \\lVert p_T - s \\rVert^2 + w_h \\lVert c(yaw_T) - c(θ) \\rVert^2
            + w_v (\\lVert \\dot p_T \\rVert^2 + ω_T^2)

    Until its turning point every spot asks for the same motion (the aisle's line and
    speed), so a drive fits every spot further down the aisle until it turns in. Every term
    is a squared residual with a Gauss-Newton Hessian (``2 Jᵀ J``, positive semi-definite),
    the task protocol of :mod:`ppl_ige.planning.tasks`.

    :param spots: ``(*batch, 3)`` spot centres and headings ``[x, y, θ]``.
    :param aisle_y: ``y_a``, the y of the aisle's centre line.
    :param costs: :class:`ParkingCosts`.
    """

    gauss_newton = True
    """Every Hessian is Gauss-Newton (positive semi-definite, ``l_uu > 0``): iLQG may skip its PD check."""

    def __init__(self, spots, aisle_y: float = 0.0, costs: ParkingCosts = ParkingCosts()):
        spots = np.asarray(spots, dtype=float)
        if spots.ndim == 0 or spots.shape[-1] != 3 or not np.isfinite(spots).all():
            raise ValueError(f"ParkTask: spots must be finite, shape (*batch, 3) [x, y, heading], "
                             f"got {spots.shape}")
        self.spots = spots
        self.aisle_y = float(aisle_y)
        self.costs = costs
        self._flat = spots.reshape(-1, 3)

    @property
    def batch_shape(self) -> tuple:
        return self.spots.shape[:-1]

    def cache_key(self):
        return ("ParkTask", self.spots, self.aisle_y, self.costs)

    def __repr__(self):
        return f"ParkTask(batch_shape={self.batch_shape})"

    def __getitem__(self, index) -> "ParkTask":
        s = self.spots[index]
        if s.ndim == 0 or s.shape[-1] != 3:
            raise IndexError("index must select spots, not coordinates")
        return ParkTask(s, self.aisle_y, self.costs)

    def validate(self, body) -> None:
        names = [body.model.joint(j).name for j in range(body.model.njnt)]
        if names[:4] != ["x", "y", "yaw", "steer"] or body.nq != 4 or body.nu != 4:
            raise ValueError(f"ParkTask needs the car of ppl_ige.physics.car (joints x, y, yaw, steer), "
                             f"got {body!r}")

    def goal_points(self, idx) -> np.ndarray:
        return self._flat[np.asarray(idx), :2]

    # ------------------------------------------------------------------ residuals
    def _gate(self, px, spot):
        """The aisle gate ``g`` (N, t) and ``dg/dp_x``."""
        c = self.costs
        z = (px - spot[:, None, 0] + c.turn_distance) / c.turn_softness
        s = _sigmoid(z)
        return 1.0 - s, -s * (1.0 - s) / c.turn_softness

    def cost(self, body, X, U, idx) -> np.ndarray:
        c = self.costs
        spot = self._flat[np.asarray(idx)]
        g, _ = self._gate(X[:, :-1, 0], spot)
        J = c.speed_tracking * np.sum(((U[..., 0] - c.aisle_speed) * g) ** 2, -1)
        J += c.speed_control * (np.sum(U[..., 0] ** 2, -1) + np.sum(U[..., 2:] ** 2, (-1, -2)))
        J += c.steer_control * np.sum(U[..., 1] ** 2, -1)
        J += c.lane * np.sum(((X[:, :-1, 1] - self.aisle_y) * g) ** 2, -1)
        e = (X[:, :-1, :2] - spot[:, None, :2]) * (1.0 - g)[..., None]
        J += c.approach * np.einsum("ntk,ntk->n", e, e)
        xT = X[:, -1]
        eT = xT[:, :2] - spot[:, :2]
        h = np.stack([np.cos(xT[:, 2]) - np.cos(spot[:, 2]), np.sin(xT[:, 2]) - np.sin(spot[:, 2])], -1)
        v = xT[:, [4, 5, 6]]
        J += c.position * np.sum(eT**2, -1) + c.heading * np.sum(h**2, -1) + c.velocity * np.sum(v**2, -1)
        return J

    def error(self, body, xT, idx) -> np.ndarray:
        """Distance (m) of the car's centre from the spot's centre at the final state."""
        spot = self._flat[np.asarray(idx)]
        return np.linalg.norm(np.asarray(xT)[..., :2] - spot[:, :2], axis=-1)

    def heading_error(self, xT, idx) -> np.ndarray:
        """Absolute heading error (rad, in [0, π]) at the final state."""
        spot = self._flat[np.asarray(idx)]
        d = np.asarray(xT)[..., 2] - spot[:, 2]
        return np.abs(np.arctan2(np.sin(d), np.cos(d)))

    def derivatives(self, body, X, U, idx):
        c = self.costs
        N, T, nu = U.shape
        nx = X.shape[-1]
        spot = self._flat[np.asarray(idx)]
        g, dg = self._gate(X[:, :-1, 0], spot)
        wu = np.array([c.speed_control, c.steer_control] + [c.speed_control] * (nu - 2))
        lu = 2 * wu * U
        luu = np.broadcast_to(np.diag(2 * wu), (N, T, nu, nu)).copy()
        rs = (U[..., 0] - c.aisle_speed) * g          # speed residual: d/du_s = g, d/dp_x = (u_s - v_a) g'
        drs_u, drs_x = g, (U[..., 0] - c.aisle_speed) * dg
        lu[..., 0] += 2 * c.speed_tracking * rs * drs_u
        luu[..., 0, 0] += 2 * c.speed_tracking * drs_u**2
        lux = np.zeros((N, T, nu, nx))
        lux[..., 0, 0] = 2 * c.speed_tracking * drs_u * drs_x
        lx = np.zeros((N, T + 1, nx))
        lxx = np.zeros((N, T + 1, nx, nx))
        lx[:, :T, 0] = 2 * c.speed_tracking * rs * drs_x
        lxx[:, :T, 0, 0] = 2 * c.speed_tracking * drs_x**2
        dy = X[:, :-1, 1] - self.aisle_y                       # lane residual (p_y - y_a) g
        rc = dy * g
        grad = np.stack([dy * dg, g], -1)                       # d rc / d(p_x, p_y)
        lx[:, :T, :2] += 2 * c.lane * rc[..., None] * grad
        lxx[:, :T, :2, :2] += 2 * c.lane * grad[..., :, None] * grad[..., None, :]
        d = X[:, :-1, :2] - spot[:, None, :2]                   # approach residual d (1 - g)
        ra = d * (1.0 - g)[..., None]
        Ja = np.zeros(d.shape + (2,))                           # d ra_k / d p_q
        Ja[..., [0, 1], [0, 1]] = (1.0 - g)[..., None]
        Ja[..., :, 0] -= d * dg[..., None]
        lx[:, :T, :2] += 2 * c.approach * np.einsum("ntk,ntkq->ntq", ra, Ja)
        lxx[:, :T, :2, :2] += 2 * c.approach * np.einsum("ntkq,ntkr->ntqr", Ja, Ja)
        xT = X[:, -1]
        lx[:, T, :2] += 2 * c.position * (xT[:, :2] - spot[:, :2])
        lxx[:, T, [0, 1], [0, 1]] += 2 * c.position
        yaw = xT[:, 2]
        h = np.stack([np.cos(yaw) - np.cos(spot[:, 2]), np.sin(yaw) - np.sin(spot[:, 2])], -1)
        dh = np.stack([-np.sin(yaw), np.cos(yaw)], -1)
        lx[:, T, 2] += 2 * c.heading * np.sum(h * dh, -1)
        lxx[:, T, 2, 2] += 2 * c.heading * np.sum(dh * dh, -1)
        for i in (4, 5, 6):
            lx[:, T, i] += 2 * c.velocity * xT[:, i]
            lxx[:, T, i, i] += 2 * c.velocity
        return lx, lu, lxx, luu, lux
