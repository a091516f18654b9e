"""A room seen from above with a puck pushed by two force motors: the smallest body to plan for.

The puck (1 kg) slides on two joints ``x`` and ``y`` in a plane without gravity, with viscous
damping ``b`` on each, pushed by a force motor per axis (``u`` newtons): ``m p̈ = u - b ṗ``. It
starts at rest at the near wall's centre; the far wall at ``y = 2.05`` m has two doors
(tutorial 00's scene, :mod:`ppl_ige.models.door_room`).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import mujoco

from ..deprecation import warn
from ..descriptions import check_known_keys, check_positive_fields
from .world import Body

__all__ = ["RoomDescription", "build_room", "room_body"]


@dataclass(frozen=True)
class RoomDescription:
    """The puck's timing and damping (SI units).

    :param dt: the time step (s), one control step.
    :param damping: ``b``, the slide joints' damping (N s / m).
    """

    dt: float = 0.05
    damping: float = 2.0

    def __post_init__(self):
        check_positive_fields(self, "RoomDescription")

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> "RoomDescription":
        check_known_keys(cls, d, "RoomDescription")
        return cls(**d)


def build_room(description: RoomDescription | None = None, *, horizon: int = 40, planner=None) -> Body:
    """The room and its puck as a :class:`~ppl_ige.physics.world.Body`.

    :param description: the puck's timing and damping (default :class:`RoomDescription`).
    :param horizon: the body's planning horizon T, in control steps of ``description.dt``
        seconds (a plan has T + 1 states).
    :param planner: the planner the body names (default None: iLQG).
    :returns: the body ``"door_room"``, tracking the site ``"puck"``; ``nq = nv = nu = 2``.
    """
    room = RoomDescription() if description is None else description
    spec = mujoco.MjSpec()
    spec.option.gravity = [0.0, 0.0, 0.0]
    spec.option.timestep = room.dt
    puck = spec.worldbody.add_body(name="puck")
    puck.add_geom(type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[0.1, 0.02, 0], mass=1.0, rgba=[0.2, 0.4, 0.9, 1])
    puck.add_site(name="puck")
    for name, axis in (("x", [1, 0, 0]), ("y", [0, 1, 0])):
        puck.add_joint(name=name, type=mujoco.mjtJoint.mjJNT_SLIDE, axis=axis, damping=room.damping)
        spec.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT, gear=[1, 0, 0, 0, 0, 0])
    for x, half in ((-1.625, 0.375), (0.0, 0.75), (1.625, 0.375)):    # the far wall, gaps at the doors
        spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, pos=[x, 2.05, 0], size=[half, 0.05, 0.05],
                                contype=0, conaffinity=0, rgba=[0.5, 0.5, 0.5, 1])
    return Body(spec.compile(), ("puck",), horizon=horizon, name="door_room",
                description={"room": room.to_dict()}, planner=planner)


def room_body(horizon: int = 40, dt: float = 0.05, damping: float = 2.0) -> Body:
    """Deprecated: ``build_room(RoomDescription(dt, damping), horizon=horizon)``."""
    warn("ppl_ige.physics.room.room_body",
         "ppl_ige.physics.build_room(RoomDescription(dt, damping), horizon=...)")
    return build_room(RoomDescription(dt=dt, damping=damping), horizon=horizon)
