"""A three-fingered MuJoCo hand around a cylinder on a vertical hinge, and its body.

The scene of the dexterous-manipulation skills of Kumar, Todorov & Levine (2016, "Optimal
control with learned local models: application to dexterous manipulation"), hand skills
learned from tens of trials, built with ``mujoco.MjSpec``:

* a cylinder standing on a vertical hinge (its only degree of freedom is its angle about
  its own axis), with a little damping;
* ``n_fingers`` planar two-link fingers (proximal and distal hinges, both about the
  vertical axis), their bases spread evenly on a ring around the cylinder, each driven by
  two position servos (``kp``), their sphere tips touching the cylinder's side at rest.

All joints are hinges, so the state is ``x = [qpos, qvel]`` (``nx = 2 * (1 + 2 n)``), with
the cylinder's angle first, and the control is the fingers' servo targets (``nu = 2 n``).
Rolling a fingertip along the cylinder turns it by (tip travel) / (radius).

:func:`build_hand` compiles a :class:`HandDescription` into a :class:`ManipulationBody` (a
:class:`ppl_ige.physics.Body` that starts with the fingers settled on the cylinder); the
manipulation model (its skills' tasks, sensor and observer) is ``ppl_ige.models.manipulation``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import mujoco
import numpy as np

from ..deprecation import renamed_exports, warn
from .world import Body

__all__ = ["HandDescription", "build_hand", "hand_model", "ManipulationBody"]


@dataclass(frozen=True)
class HandDescription:
    """The hand-and-cylinder scene: sizes in metres, masses in kg, gains in N m / rad.

    :param n_fingers: fingers around the cylinder (>= 2).
    :param cylinder_radius: and ``cylinder_half_height``, ``cylinder_mass``: the object.
    :param cylinder_damping: and ``cylinder_armature``: of the cylinder's hinge.
    :param proximal_length: and ``distal_length``: the phalanges' lengths.
    :param tip_radius: the fingertip spheres' radius.
    :param link_radius: and ``link_mass``: each phalanx's capsule.
    :param kp: the position servos' gain.
    :param joint_damping: and ``joint_armature``: of the finger hinges.
    :param friction: the sliding friction of the tips and the cylinder.
    :param rest: the fingers' rest posture (proximal, distal angle, rad), the same for every
        finger; the finger bases sit at the radius that puts the tip on the cylinder's side
        in that posture, ``press`` metres further in (so the servos hold a light grip).
    :param press: see ``rest``.
    :param joint_range: ((lo, hi) proximal, (lo, hi) distal) joint and servo-target limits (rad).
    :param timestep: seconds per ``mj_step`` (one control step).
    """

    n_fingers: int = 3
    cylinder_radius: float = 0.03
    cylinder_half_height: float = 0.04
    cylinder_mass: float = 0.2
    cylinder_damping: float = 0.004
    cylinder_armature: float = 2e-4
    proximal_length: float = 0.05
    distal_length: float = 0.04
    tip_radius: float = 0.01
    link_radius: float = 0.007
    link_mass: float = 0.02
    kp: float = 0.5
    joint_damping: float = 0.02
    joint_armature: float = 1e-4
    friction: float = 1.2
    rest: tuple = (0.4, -0.8)
    press: float = 0.002
    joint_range: tuple = ((-0.4, 1.2), (-1.8, 0.3))
    timestep: float = 0.01

    def __post_init__(self):
        if int(self.n_fingers) != self.n_fingers or self.n_fingers < 2:
            raise ValueError(f"HandDescription: n_fingers must be an integer >= 2, got {self.n_fingers}")
        for name in ("cylinder_radius", "proximal_length", "distal_length", "tip_radius", "kp", "timestep"):
            if not np.isfinite(getattr(self, name)) or getattr(self, name) <= 0:
                raise ValueError(f"HandDescription: {name} must be positive, got {getattr(self, name)}")

    def tip_in_finger_frame(self, q1: float, q2: float) -> np.ndarray:
        """The fingertip's (x, y) (2,) in its finger's base frame (x points at the cylinder).

        :param q1: and ``q2``: the proximal and distal angles (rad).
        """
        l1, l2 = self.proximal_length, self.distal_length
        return np.array([l1 * np.cos(q1) + l2 * np.cos(q1 + q2), l1 * np.sin(q1) + l2 * np.sin(q1 + q2)])

    def base_radius(self) -> float:
        """Distance of each finger's base from the cylinder's axis."""
        tx, ty = self.tip_in_finger_frame(*self.rest)
        reach = self.cylinder_radius + self.tip_radius - self.press
        return float(tx + np.sqrt(max(reach**2 - ty**2, 0.0)))


def _add_finger_link(body, joint: str, length: float, joint_range, scene) -> None:
    """Add a finger phalanx to ``body``: a hinge about z and a capsule of ``length`` along x.

    :param body: the ``mujoco.MjsBody`` to add to.
    :param joint: the hinge's name.
    :param length: the capsule's length (m).
    :param joint_range: (lo, hi) the hinge's range (rad).
    :param scene: the :class:`HandDescription` (radii, masses, damping).
    """
    body.add_joint(
        name=joint,
        type=mujoco.mjtJoint.mjJNT_HINGE,
        axis=[0, 0, 1],
        range=list(joint_range),
        damping=scene.joint_damping,
        armature=scene.joint_armature,
    )
    body.add_geom(
        type=mujoco.mjtGeom.mjGEOM_CAPSULE,
        fromto=[0, 0, 0, length, 0, 0],
        size=[scene.link_radius, 0, 0],
        mass=scene.link_mass,
        contype=0,
        conaffinity=0,
        rgba=[0.9, 0.7, 0.55, 1],
    )


def hand_model(description: HandDescription | None = None) -> mujoco.MjModel:
    """Compile the hand-and-cylinder model of ``description`` with ``mujoco.MjSpec``.

    :param description: the scene (default :class:`HandDescription`).
    :returns: the compiled ``mujoco.MjModel`` (model name ``"twirl_hand"``); :func:`build_hand`
        makes it a body.
    """
    scene = HandDescription() if description is None else description
    spec = mujoco.MjSpec()
    spec.modelname = "twirl_hand"
    spec.compiler.degree = False
    spec.option.timestep = scene.timestep
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.worldbody.add_light(pos=[0, 0, 0.6], dir=[0, 0, -1])
    spec.worldbody.add_geom(
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=[0.3, 0.3, 0.01],
        pos=[0, 0, -scene.cylinder_half_height - 0.01],
        rgba=[0.85, 0.85, 0.85, 1],
        contype=0,
        conaffinity=0,
    )
    _add_cylinder(spec, scene)
    for i in range(scene.n_fingers):
        _add_finger(spec, scene, i)
    for i in range(scene.n_fingers):
        for k in range(i + 1, scene.n_fingers):
            spec.add_exclude(bodyname1=f"finger{i}_distal", bodyname2=f"finger{k}_distal")
    spec.worldbody.add_camera(name="top", pos=[0, 0, 0.45], quat=[1, 0, 0, 0])
    return spec.compile()


def _add_cylinder(spec: mujoco.MjSpec, scene: HandDescription) -> None:
    """The cylinder on its vertical hinge, with a mark (geom and site) on its rim."""
    obj = spec.worldbody.add_body(name="cylinder", pos=[0, 0, 0])
    obj.add_joint(
        name="cylinder_angle",
        type=mujoco.mjtJoint.mjJNT_HINGE,
        axis=[0, 0, 1],
        damping=scene.cylinder_damping,
        armature=scene.cylinder_armature,
    )
    obj.add_geom(
        name="cylinder",
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        size=[scene.cylinder_radius, scene.cylinder_half_height, 0],
        mass=scene.cylinder_mass,
        friction=[scene.friction, 0.005, 0.0001],
        rgba=[0.2, 0.45, 0.8, 1],
    )
    obj.add_geom(
        name="cylinder_mark",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        pos=[scene.cylinder_radius * 0.6, 0, scene.cylinder_half_height],
        size=[scene.cylinder_radius * 0.4, 0.004, 0.002],
        mass=1e-4,
        contype=0,
        conaffinity=0,
        rgba=[0.9, 0.2, 0.2, 1],
    )
    obj.add_site(name="cylinder_mark", pos=[scene.cylinder_radius, 0, scene.cylinder_half_height])


def _add_finger(spec: mujoco.MjSpec, scene: HandDescription, i: int) -> None:
    """Finger ``i``: its base on the ring, two phalanges, the tip (geom and site) and two servos."""
    rb = scene.base_radius()
    l1, l2 = scene.proximal_length, scene.distal_length
    phi = 2 * np.pi * i / scene.n_fingers + np.pi / 2
    yaw = phi + np.pi
    quat = [np.cos(yaw / 2), 0, 0, np.sin(yaw / 2)]
    base = spec.worldbody.add_body(name=f"finger{i}_proximal", pos=[rb * np.cos(phi), rb * np.sin(phi), 0],
                                   quat=quat)
    _add_finger_link(base, f"finger{i}_j1", l1, scene.joint_range[0], scene)
    distal = base.add_body(name=f"finger{i}_distal", pos=[l1, 0, 0])
    _add_finger_link(distal, f"finger{i}_j2", l2, scene.joint_range[1], scene)
    distal.add_geom(
        name=f"finger{i}_tip",
        type=mujoco.mjtGeom.mjGEOM_SPHERE,
        pos=[l2, 0, 0],
        size=[scene.tip_radius, 0, 0],
        mass=scene.link_mass / 2,
        friction=[scene.friction, 0.005, 0.0001],
        rgba=[0.8, 0.5, 0.4, 1],
    )
    distal.add_site(name=f"finger{i}_tip", pos=[l2, 0, 0])
    for j in (1, 2):
        act = spec.add_actuator(name=f"finger{i}_a{j}", target=f"finger{i}_j{j}",
                                trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.set_to_position(kp=scene.kp)
        act.ctrllimited = True
        act.ctrlrange = list(scene.joint_range[j - 1])


def _settled_start(model: mujoco.MjModel, scene: HandDescription, settle_steps: int) -> np.ndarray:
    """(nx,) the rest state: the fingers settled on the cylinder in ``settle_steps`` steps, at rest,
    the cylinder's angle reset to 0."""
    u_rest = np.tile(np.asarray(scene.rest, float), scene.n_fingers)
    d = mujoco.MjData(model)
    d.qpos[1:] = u_rest
    d.ctrl[:] = u_rest
    for _ in range(int(settle_steps)):
        mujoco.mj_step(model, d)
    return np.concatenate([[0.0], d.qpos[1:], np.zeros(model.nv)])


def build_hand(
    description: HandDescription | None = None, *, horizon: int = 60, settle_steps: int = 100, planner=None
) -> "ManipulationBody":
    """The hand and its cylinder as a :class:`ManipulationBody`, started at rest.

    :param description: the scene (default :class:`HandDescription`).
    :param horizon: the default planning horizon T in control steps (plans span T+1 frames).
    :param settle_steps: ``mj_step`` calls that settle the fingers on the cylinder for ``start``.
    :param planner: the planner the body names (default None: iLQG).
    """
    scene = HandDescription() if description is None else description
    model = hand_model(scene)
    return ManipulationBody(model, scene, _settled_start(model, scene, settle_steps), horizon=horizon,
                            planner=planner)


class ManipulationBody(Body):
    """The hand as a :class:`ppl_ige.physics.Body`: the compiled model, its state layout,
    rollouts (``mujoco.rollout``), closed-loop batches (``mujoco.batch``), linearizations
    (``mjd_transitionFD``) and the tracked sites' kinematics. Built by :func:`build_hand`.

    State ``x = [qpos, qvel]`` (shape ``(nx,)``), cylinder angle first; control ``u`` the
    servo targets (shape ``(nu,)``, rad), clamped by MuJoCo to each joint's range. One
    control step is one ``mj_step`` of ``dt = model.opt.timestep``. ``start`` is the rest
    state (:func:`build_hand` settles the fingers on the cylinder). Tracked sites: the fingertips
    ``finger{i}_tip`` and ``cylinder_mark`` on the cylinder's rim (its angle made visible).

    ``ManipulationBody(model, description, start, horizon=60, planner=None)``:

    :param model: the compiled model of ``description`` (:func:`hand_model`).
    :param description: the :class:`HandDescription` (kept as ``.scene``).
    :param start: (nx,) the start state.
    :param horizon: the default planning horizon T in control steps.
    :param planner: the planner the body names (see :class:`ppl_ige.physics.Body`).

    The old call ``ManipulationBody(scene=None, horizon=60, settle_steps=100, planner=None)`` (no
    model first) still builds the body, with a ``DeprecationWarning``: use :func:`build_hand`.
    """

    def __init__(self, *args, **kwargs):
        if not (args and isinstance(args[0], mujoco.MjModel)):
            warn("ManipulationBody(scene, horizon=...)",
                 "ppl_ige.physics.build_hand(HandDescription(...), horizon=...)")
            args, kwargs = _old_arguments(*args, **kwargs)
        self._setup(*args, **kwargs)

    def _setup(self, model, description: HandDescription, start, *, horizon: int = 60, planner=None):
        sites = tuple(f"finger{i}_tip" for i in range(description.n_fingers)) + ("cylinder_mark",)
        super().__init__(
            model,
            sites,
            start=start,
            horizon=horizon,
            name="twirl_hand",
            description=dataclasses.asdict(description),
            planner=planner,
            threads=1,
        )
        self.scene = description
        self.u_rest = np.tile(np.asarray(description.rest, float), description.n_fingers)

    def cache_key(self):
        """The body's key for ``ige.handlers.cache``: the scene and the base body's key."""
        return ("ManipulationBody", dataclasses.astuple(self.scene), super().cache_key())

    @property
    def ctrl_range(self) -> np.ndarray:
        """(nu, 2) the servo targets' limits (rad)."""
        return self.model.actuator_ctrlrange.copy()

    def rollout_policy(self, x0, policy, T: int):
        """One closed-loop rollout, stepping ``mj_step`` with clamped controls.

        :param x0: (nx,) the start state.
        :param policy: ``policy(t, x) -> u`` (nu,).
        :param T: the number of control steps.
        :returns: states (T+1, nx) and the applied controls (T, nu).
        """
        d = mujoco.MjData(self.model)
        self._set(d, np.asarray(x0, float))
        xs = np.empty((T + 1, self.nx))
        us = np.empty((T, self.nu))
        xs[0] = x0
        for t in range(T):
            us[t] = self.clip_controls(policy(t, xs[t]))
            d.ctrl[:] = us[t]
            mujoco.mj_step(self.model, d)
            self._get(d, xs[t + 1])
        return xs, us

    def cylinder_angle(self, X) -> np.ndarray:
        """The cylinder's angle (rad) of states (..., nx)."""
        return np.asarray(X)[..., 0]


def _old_arguments(scene=None, horizon: int = 60, settle_steps: int = 100, planner=None):
    """The deprecated ``ManipulationBody(scene, horizon, settle_steps, planner)`` as the new
    constructor's arguments."""
    description = HandDescription() if scene is None else scene
    model = hand_model(description)
    start = _settled_start(model, description, settle_steps)
    return (model, description, start), {"horizon": horizon, "planner": planner}


__getattr__ = renamed_exports(__name__, {"HandScene": "HandDescription"}, globals())
