"""A person's reaching hand in hand space: a point mass driven by muscle-like actuators.

The model follows the point-mass hand of Todorov (2005), "Stochastic optimal control and
estimation methods adapted to the noise characteristics of the sensorimotor system" (Neural
Computation 17, 1084-1108), and Todorov & Jordan (2002): the hand is a mass ``m`` with viscous
damping ``b`` (the arm's tissue), pushed along each of three orthogonal axes by a force that
follows the neural command through a first-order low-pass filter of time constant ``τ`` (the
muscles' activation dynamics),

.. math::

    m \\ddot p = f - b \\dot p, \\qquad \\tau \\dot f_k = F u_k - f_k, \\quad u_k \\in [-1, 1],

with ``F`` the peak force per axis. Todorov (2005) uses ``m = 1 kg``, ``b = 10 N s/m`` and a
second-order muscle filter of two 40 ms stages; MuJoCo's activation is first order per
actuator, so the default here is one stage of 40 ms (``dyntype="filterexact"`` with
``actearly``, so a control acts within the step it is applied). The arm that carries the
hand is not modelled: its weight is the arm's to hold, so the point mass has no gravity and
its start at rest needs no force. What the model does not capture (a hand that lifts off the
table and comes down on the item, the arm's anisotropic inertia) is left to the observer's
motion noise.

MuJoCo model: one body ``hand`` with three slide joints ``x, y, z`` along the world axes
(the recording's own axes: the model is isotropic, so no axis has to be "up"), a site
``hand`` at its origin, and three ``general`` actuators. State ``[qpos (3), qvel (3), act
(3)]``: the hand's position (metres), velocity and the muscle forces (normalized).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import mujoco
import numpy as np

from ..descriptions import check_known_keys, check_positive_fields
from .world import Body

__all__ = ["PointHandDescription", "build_point_hand", "AXES", "MAX_TIMESTEP_S"]

AXES = ("x", "y", "z")
MAX_TIMESTEP_S = 0.01
"""The longest MuJoCo timestep the hand is simulated with: a frame of ``1 / rate`` seconds is
``ceil(1 / (rate * 0.01))`` steps."""


@dataclass(frozen=True)
class PointHandDescription:
    """The hand's mechanics (SI units: kg, N s/m, s, N).

    :param mass: ``m``, the moving mass (default 1 kg, Todorov 2005).
    :param damping: ``b``, viscous damping of each axis (default 10 N s/m, Todorov 2005).
    :param muscle_tau: ``τ``, the activation filter's time constant (default 0.04 s).
    :param max_force: ``F``, the peak force of each axis (default 40 N: 4 g on a 1 kg hand).
    """

    mass: float = 1.0
    damping: float = 10.0
    muscle_tau: float = 0.04
    max_force: float = 40.0

    def __post_init__(self):
        check_positive_fields(self, "PointHandDescription")
        if self.muscle_tau > 1.0:
            raise ValueError(
                f"hand: muscle_tau is a muscle's time constant in seconds (about 0.01-0.1), "
                f"got {self.muscle_tau}"
            )

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> "PointHandDescription":
        check_known_keys(cls, d, "hand")
        return cls(**d)


def frame_skip_for(rate_hz: float) -> int:
    """``mj_step`` calls per frame of a recording at ``rate_hz``: steps of at most
    :data:`MAX_TIMESTEP_S`."""
    if not (isinstance(rate_hz, (int, float)) and math.isfinite(rate_hz) and rate_hz > 0):
        raise ValueError(f"rate must be a positive number of frames per second, got {rate_hz!r}")
    return max(1, math.ceil(1.0 / (rate_hz * MAX_TIMESTEP_S) - 1e-9))


def build_point_hand(
    description: PointHandDescription, start_position, rate_hz: float, horizon: int, name: str = "point_hand"
) -> Body:
    """The hand as a :class:`~ppl_ige.physics.world.Body` that starts at rest at ``start_position``.

    :param description: the mechanics.
    :param start_position: (3,) the hand's position at frame 0, metres, in the recording's frame.
    :param rate_hz: frames per second of the recording: one control step is one frame,
        ``dt = 1 / rate_hz`` (``frame_skip`` MuJoCo steps of ``dt / frame_skip``).
    :param horizon: the default planning horizon, frames.
    :returns: the body, tracking the site ``hand``; ``nq = nv = na = nu = 3``.
    """
    start = np.asarray(start_position, dtype=np.float64).reshape(-1)
    if start.shape != (3,) or not np.isfinite(start).all():
        raise ValueError(
            f"hand: the start position must be 3 finite numbers (metres), got {start_position!r}"
        )
    skip = frame_skip_for(rate_hz)
    spec = mujoco.MjSpec()
    spec.modelname = name
    spec.option.timestep = 1.0 / (rate_hz * skip)
    spec.option.gravity = [0.0, 0.0, 0.0]
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    hand = spec.worldbody.add_body(name="hand")
    radius = 0.04
    hand.add_geom(
        type=mujoco.mjtGeom.mjGEOM_SPHERE,
        size=[radius, 0, 0],
        mass=description.mass,
        contype=0,
        conaffinity=0,
        rgba=[0.9, 0.7, 0.55, 1.0],
    )
    hand.add_site(name="hand", pos=[0.0, 0.0, 0.0], size=[0.01, 0, 0])
    for k, axis in enumerate(AXES):
        direction = np.eye(3)[k]
        hand.add_joint(
            name=axis, type=mujoco.mjtJoint.mjJNT_SLIDE, axis=direction.tolist(), damping=description.damping
        )
    for axis in AXES:
        act = spec.add_actuator(name=f"muscle_{axis}", target=axis, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.dyntype = mujoco.mjtDyn.mjDYN_FILTEREXACT
        act.dynprm[0] = description.muscle_tau
        act.gaintype = mujoco.mjtGain.mjGAIN_FIXED
        act.gainprm[0] = description.max_force
        act.biastype = mujoco.mjtBias.mjBIAS_NONE
        act.ctrllimited = True
        act.ctrlrange = [-1.0, 1.0]
        act.actearly = True
    model = spec.compile()
    state = np.concatenate([start, np.zeros(3), np.zeros(3)])
    return Body(
        model,
        ("hand",),
        start=state,
        frame_skip=skip,
        horizon=int(horizon),
        name=name,
        description={"hand": description.to_dict(), "rate_hz": float(rate_hz)},
    )
