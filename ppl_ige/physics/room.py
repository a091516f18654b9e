"""A room seen from above with a puck pushed by two force motors: the smallest body to plan for."""

from __future__ import annotations

import mujoco

from .world import Body

__all__ = ["room_body"]


def room_body(horizon: int = 40, dt: float = 0.05, damping: float = 2.0) -> Body:
    """The room and a 1 kg puck at its near wall's centre, on slide joints x and y, pushed by motors.

    :param horizon: the body's planning horizon T, in control steps of ``dt`` seconds (a plan
        has T + 1 states).
    :param dt: the time step (s), one control step.
    :param damping: the slide joints' damping (N s / m).
    :returns: the :class:`~ppl_ige.physics.world.Body`, tracking the site ``"puck"``.
    """
    spec = mujoco.MjSpec()
    spec.option.gravity = [0.0, 0.0, 0.0]
    spec.option.timestep = dt
    puck = spec.worldbody.add_body(name="puck")
    puck.add_geom(type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[0.1, 0.02, 0], mass=1.0, rgba=[0.2, 0.4, 0.9, 1])
    puck.add_site(name="puck")
    for name, axis in (("x", [1, 0, 0]), ("y", [0, 1, 0])):
        puck.add_joint(name=name, type=mujoco.mjtJoint.mjJNT_SLIDE, axis=axis, damping=damping)
        spec.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT, gear=[1, 0, 0, 0, 0, 0])
    for x, half in ((-1.625, 0.375), (0.0, 0.75), (1.625, 0.375)):    # the far wall, gaps at the doors
        spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, pos=[x, 2.05, 0], size=[half, 0.05, 0.05],
                                contype=0, conaffinity=0, rgba=[0.5, 0.5, 0.5, 1])
    return Body(spec.compile(), ("puck",), horizon=horizon, name="door_room")
