"""What the trajectory likelihood assumes about the motion and the observer.

:class:`MotionNoise` is the Gaussian noise of the closed-loop motion, :class:`Sensor` and
:class:`LinearSensor` are observation models ``y = h(x) + m``, and :func:`as_observations`
turns observed frames (NaN rows for lost frames) into the ``(y, seen)`` pair the filter
consumes. The equations they enter are in :mod:`ppl_ige.distributions.trajectory`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
import torch

__all__ = ["MotionNoise", "Sensor", "LinearSensor", "as_observations", "diagonal_covariance", "DTYPE"]

DTYPE = torch.float64


@dataclass(frozen=True)
class MotionNoise:
    """Gaussian noise of the closed-loop motion the filter assumes.

    :param control_std: std of the noise ``ε_t`` added to every control, in the actuators'
        ctrl units (MuJoCo's ``ctrl``), scalar or one value per actuator.
    :param state_std: std of the additive state noise ``n_t`` (per coordinate of
        ``[qpos, qvel]``), scalar or one value per coordinate.
    :param initial_std: std of the initial state around the plan's start (0: known start).
    """

    control_std: float | tuple = 0.0
    state_std: float | tuple = 0.0
    initial_std: float | tuple = 0.0

    def to_dict(self) -> dict:
        """:returns: a JSON-able dict (tuples become lists)."""
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in self.__dict__.items()}

    @classmethod
    def from_dict(cls, d: dict) -> "MotionNoise":
        """:returns: the inverse of :meth:`to_dict`."""
        return cls(**{k: (tuple(v) if isinstance(v, list) else v) for k, v in d.items()})


def diagonal_covariance(std, n: int, what: str) -> torch.Tensor:
    """The diagonal covariance ``diag(std²)``.

    :param std: a scalar or ``n`` standard deviations (finite, >= 0).
    :param n: the dimension.
    :param what: the argument's name, for error messages.
    :returns: (n, n) float64.
    """
    s = torch.as_tensor(std, dtype=DTYPE).reshape(-1)
    if s.numel() == 1:
        s = s.expand(n)
    if s.numel() != n:
        raise ValueError(f"{what}: expected a scalar or {n} values, got {s.numel()}")
    if (s < 0).any() or not torch.isfinite(s).all():
        raise ValueError(f"{what}: standard deviations must be finite and >= 0")
    return torch.diag(s**2)


class LinearSensor:
    """A linear observation ``y = C x + d + m``, ``m ~ N(0, covariance)``.

    :param C: (m, nx) observation matrix.
    :param d: (m,) offset (default 0).
    :param covariance: (m, m) observation noise covariance (positive definite; default I).
    """

    def __init__(self, C, d=None, covariance=None):
        self.C = torch.as_tensor(C, dtype=DTYPE)
        m = self.C.shape[0]
        self.d = torch.zeros(m, dtype=DTYPE) if d is None else torch.as_tensor(d, dtype=DTYPE)
        self.covariance = torch.eye(m, dtype=DTYPE) if covariance is None else torch.as_tensor(
            covariance, dtype=DTYPE)
        self.dim = m

    def observe(self, states: torch.Tensor) -> torch.Tensor:
        """``h(x)``.

        :param states: (..., nx).
        :returns: (..., m).
        """
        return states @ self.C.T + self.d

    def jacobian(self, states: torch.Tensor) -> torch.Tensor:
        """``∂h/∂x = C``.

        :param states: (..., nx).
        :returns: (..., m, nx).
        """
        return self.C.expand(*states.shape[:-1], *self.C.shape)

    def cache_key(self):
        """:returns: the sensor's content, for :func:`ppl_ige.handlers.fingerprint`."""
        return ("LinearSensor", self.C, self.d, self.covariance)


class Sensor:
    """Tracked points of a body, seen with Gaussian noise: ``y = h(x) + m``.

    ``h(x)`` stacks the world positions of ``sites`` (``body.kinematics.forward`` on the
    joint positions ``q = x[:nq]``, torch kinematics of the same MuJoCo model) into
    ``m = 3 * len(sites)`` coordinates; ``∂h/∂x = [∂p/∂q, 0]`` from its Jacobians, with
    respect to the state's tangent coordinates (``ndx = 2 nv + na``: ``∂p/∂q`` has one
    column per dof, as ``mj_jacSite``; :mod:`ppl_ige.physics.tangent`).
    ``m ~ N(0, noise_std² I)``; about 1.5 cm suits a Kinect's skeleton tracking.

    :param body: a ``ppl_ige.physics`` body with ``kinematics`` (``forward(q) -> (..., n, 3)``
        and ``jacobian(q) -> (..., n, 3, nv)`` over ``body.tracked_sites``).
    :param sites: names of the tracked sites (a subset of ``body.tracked_sites``), default
        the first tracked site (the hand).
    :param noise_std: observation noise std in metres (scalar, or one per coordinate).
    """

    def __init__(self, body, sites: Sequence[str] | None = None, noise_std: float | Sequence[float] = 0.015):
        tracked = list(body.tracked_sites)
        sites = tuple(tracked[:1] if sites is None else sites)
        unknown = [s for s in sites if s not in tracked]
        if unknown or not sites:
            raise ValueError(f"Sensor: unknown sites {unknown}; the body tracks {tracked}")
        self.body = body
        self.sites = sites
        self.kinematics = body.kinematics
        self.nq, self.nv = body.model.nq, body.model.nv
        self.nx, self.ndx = body.nx, body.ndx
        self._index = torch.tensor([tracked.index(s) for s in sites])
        self.dim = 3 * len(sites)
        self.noise_std = noise_std if np.isscalar(noise_std) else tuple(float(v) for v in noise_std)
        self.covariance = diagonal_covariance(noise_std, self.dim, "Sensor noise_std")
        if (torch.diagonal(self.covariance) <= 0).any():
            raise ValueError("Sensor: noise_std must be > 0")

    def _q(self, states) -> torch.Tensor:
        return torch.as_tensor(states, dtype=DTYPE)[..., : self.nq]

    def _positions(self, p) -> torch.Tensor:
        """All tracked sites' positions (..., S, 3) -> this sensor's sites stacked, (..., m)."""
        p = torch.as_tensor(p, dtype=DTYPE)[..., self._index, :]
        return p.reshape(*p.shape[:-2], self.dim)

    def _jacobians(self, J) -> torch.Tensor:
        """All tracked sites' ``∂p/∂q`` (..., S, 3, nv) -> this sensor's ``∂h/∂x``, (..., m, ndx)."""
        J = torch.as_tensor(J, dtype=DTYPE)[..., self._index, :, :]
        J = J.reshape(*J.shape[:-3], self.dim, self.nv)
        return torch.cat([J, J.new_zeros(*J.shape[:-1], self.ndx - self.nv)], -1)

    def observe(self, states: torch.Tensor) -> torch.Tensor:
        """``h(x)``: the sites' positions.

        :param states: (..., nx).
        :returns: (..., 3 * n_sites).
        """
        return self._positions(self.kinematics.forward(self._q(states)))

    def jacobian(self, states: torch.Tensor) -> torch.Tensor:
        """``∂h/∂x``, zero in the velocities.

        :param states: (..., nx).
        :returns: (..., 3 * n_sites, ndx).
        """
        return self._jacobians(self.kinematics.jacobian(self._q(states)))

    def observe_and_jacobian(self, states: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """:meth:`observe` and :meth:`jacobian` from one forward-kinematics pass.

        :param states: (..., nx).
        :returns: ``h(x)`` (..., m) and ``∂h/∂x`` (..., m, ndx).
        """
        p, J = self.kinematics.forward_and_jacobian(self._q(states))
        return self._positions(p), self._jacobians(J)

    def displaced(self, states: torch.Tensor, delta: torch.Tensor) -> torch.Tensor:
        """``x ⊕ δ``: states moved by tangent-space deviations (``mj_integratePos`` where the
        body has quaternions, plain addition otherwise).

        :param states: (..., nx).
        :param delta: (..., ndx).
        :returns: (..., nx).
        """
        if self.body.euclidean:
            return states + delta
        x = self.body.state_integrate(np.asarray(states.detach()), np.asarray(delta.detach()))
        return torch.as_tensor(x, dtype=DTYPE)

    def cache_key(self):
        """:returns: the sensor's content, for :func:`ppl_ige.handlers.fingerprint`."""
        return ("Sensor", self.body.cache_key(), self.sites, self.covariance)


def as_observations(observed, dim: int) -> tuple[torch.Tensor, torch.Tensor]:
    """Observed frames as the filter consumes them.

    :param observed: array-like of shape (n, dim) or (n, n_sites, 3); a row with any NaN is
        a lost frame. Infinite values are an error.
    :param dim: the sensor's dimension m.
    :returns: ``(y, seen)``: y (n, dim) float64 with lost rows set to 0, seen (n,) bool.
    """
    y = torch.as_tensor(np.asarray(observed, dtype=np.float64) if not torch.is_tensor(observed)
                        else observed, dtype=DTYPE)
    if y.dim() == 3:
        y = y.reshape(y.shape[0], -1)
    if y.dim() != 2 or y.shape[1] != dim:
        raise ValueError(f"observations: expected shape (frames, {dim}), got {tuple(y.shape)}")
    if torch.isinf(y).any():
        raise ValueError("observations: infinite values (use NaN for a lost frame)")
    seen = ~torch.isnan(y).any(-1)
    return torch.where(seen[:, None], y, torch.zeros_like(y)), seen
