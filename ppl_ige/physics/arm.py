"""A humanoid's left arm reaching over a table, built with ``mujoco.MjSpec``.

Frame: the floor is ``z = 0``, the actor faces ``+x`` with the body's midline at
``y = 0``, so ``+y`` is the actor's left. The arm has 6 hinges driven by torque motors:
shoulder flexion (``+`` moves the hand forward), abduction (``+`` moves it outward, to the
left) and humeral rotation; elbow flexion; wrist flexion and deviation. Sites ``"elbow"``,
``"wrist"`` and ``"hand"`` (the palm centre, what a Kinect reports as the hand) are the
tracked points.

Gravity compensation is part of the actuators (``gravcomp = 1`` on the arm's bodies,
``actgravcomp`` on its joints): the motors hold the arm against gravity, and the control
``u`` is the torque *over* gravity compensation, so a control cost ``|u|^2`` is measured
from gravity compensation, as the report's model has it.

Default geometry: a seated adult (shoulder 1.05 m above the floor, 0.30 m above a
0.75 m table). A standing adult's shoulder (1.3-1.4 m) is 0.55-0.65 m above such a table,
nearly the whole 0.66 m shoulder-to-palm length, which leaves no 4x4 grid within
comfortable reach of a fixed shoulder; ``shoulder`` and ``table_height`` are parameters.
The 16 default targets lie 3 cm above the table (the palm above an object), in rows 8 cm
apart from 22 to 46 cm in front of the shoulder and columns 10 cm apart, at 53-84% of the
arm's shoulder-to-palm length. The start pose rests the hand at the table's near edge,
14 cm in front of the shoulder and 6 cm above target height, elbow bent (2.35 rad) and
drawn back beside the torso, so no joint is near a singularity; the targets are 11-41 cm
from the start.

Targets are numbered ``index = row * 4 + col`` (0-based): rows by distance from the body
(row 0 nearest), columns left to right from the actor's view (column 0 on the left
hand's side, largest ``y``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import mujoco
import numpy as np

from ..descriptions import check_known_keys
from .world import Body

__all__ = ["ArmDescription", "build_arm", "default_targets", "JOINT_NAMES", "TARGET_ROWS", "TARGET_COLS"]

JOINT_NAMES = ("shoulder_flex", "shoulder_abd", "shoulder_rot", "elbow_flex", "wrist_flex", "wrist_dev")
TARGET_ROWS = (0.20, 0.27, 0.34, 0.41)  # x of rows 0..3 (forward distance from the shoulder)
TARGET_COLS = (0.135, 0.045, -0.045, -0.135)  # y of columns 0..3 (column 0 on the left)
TARGET_HOVER = 0.03  # the palm's height above the table at a target


def default_targets(
    table_height: float = 0.75, rows=TARGET_ROWS, cols=TARGET_COLS, hover: float = TARGET_HOVER
) -> np.ndarray:
    """The 4x4 target grid, ``(16, 3)``, ``index = row * 4 + col``; ``z = table_height + hover``."""
    rows, cols = np.asarray(rows, dtype=float), np.asarray(cols, dtype=float)
    X, Y = np.meshgrid(rows, cols, indexing="ij")
    Z = np.full_like(X, float(table_height) + hover)
    return np.stack([X, Y, Z], axis=-1).reshape(-1, 3)


def _tuple(x):
    return tuple(float(v) for v in x)


@dataclass
class ArmDescription:
    """Everything that defines the arm body: geometry, inertia, joints, motors, timing.

    Lengths in metres, masses in kg, angles in radians, damping in N m s / rad.
    Per-joint tuples are in :data:`JOINT_NAMES` order. A control is a normalized motor
    command: joint ``i`` receives ``gear[i] * u_i`` N m (over gravity compensation), so a
    control cost ``|u|^2`` weighs each joint's torque relative to its strength (and keeps
    ``Q_uu`` well scaled for iLQG's regularization).

    ``frames`` is the number of observed frames of a reach (states x_0 .. x_{frames-1}), so
    the body's planning horizon is ``frames - 1`` control steps of ``timestep * frame_skip``
    seconds (docs/architecture.md, Frames and horizons).
    """

    shoulder: tuple = (0.0, 0.18, 1.05)
    upper_arm_length: float = 0.32
    forearm_length: float = 0.27
    hand_length: float = 0.18
    palm: float = 0.09  # wrist-to-palm-centre distance: the "hand" site
    upper_arm_radius: float = 0.045
    forearm_radius: float = 0.035
    hand_radius: float = 0.025
    upper_arm_mass: float = 2.0
    forearm_mass: float = 1.2
    hand_mass: float = 0.45
    joint_ranges: tuple = ((-1.0, 2.6), (-0.7, 1.6), (-1.6, 1.6), (0.0, 2.6), (-1.2, 1.2), (-0.6, 0.6))
    damping: tuple = (1.0, 1.0, 0.5, 0.5, 0.5, 0.5)
    armature: tuple = (0.01, 0.01, 0.01, 0.01, 0.005, 0.005)
    gear: tuple = (80.0, 80.0, 40.0, 40.0, 10.0, 10.0)  # N m per unit control: the motors' peak torques
    ctrl_limit: float = 1.0  # controls are normalized motor commands in [-ctrl_limit, ctrl_limit]
    start_qpos: tuple = (-0.82, 0.47, 0.31, 2.41, -0.29, -0.29)
    timestep: float = 0.01
    frame_skip: int = 1
    frames: int = 120
    gravity_compensation: bool = True

    def __post_init__(self):
        self.shoulder = _tuple(self.shoulder)
        self.joint_ranges = tuple(_tuple(r) for r in self.joint_ranges)
        for name in ("damping", "armature", "gear", "start_qpos"):
            setattr(self, name, _tuple(getattr(self, name)))
        for name in ("joint_ranges", "damping", "armature", "gear", "start_qpos"):
            if len(getattr(self, name)) != 6:
                raise ValueError(
                    f"ArmDescription.{name} needs 6 entries (one per joint), got {len(getattr(self, name))}"
                )
        if len(self.shoulder) != 3:
            raise ValueError(f"ArmDescription.shoulder must be (x, y, z), got {self.shoulder}")
        for name in (
            "upper_arm_length",
            "forearm_length",
            "hand_length",
            "upper_arm_mass",
            "forearm_mass",
            "hand_mass",
            "timestep",
        ):
            if not getattr(self, name) > 0:
                raise ValueError(f"ArmDescription.{name} must be positive, got {getattr(self, name)}")
        if not self.ctrl_limit > 0:
            raise ValueError(f"ArmDescription.ctrl_limit must be positive, got {self.ctrl_limit}")
        if not 0 < self.palm <= self.hand_length:
            raise ValueError(f"ArmDescription.palm must be in (0, hand_length], got {self.palm}")

    @property
    def reach(self) -> float:
        """Shoulder-to-palm length of the straight arm (m)."""
        return self.upper_arm_length + self.forearm_length + self.palm

    def to_dict(self) -> dict:
        """Plain JSON-able dict (tuples become lists)."""
        out = {}
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            out[f.name] = (
                [list(r) for r in v] if f.name == "joint_ranges" else (list(v) if isinstance(v, tuple) else v)
            )
        return out

    @classmethod
    def from_dict(cls, d: dict) -> "ArmDescription":
        """Inverse of :meth:`to_dict`; unknown keys raise ``ValueError``."""
        check_known_keys(cls, d, "arm description")
        return cls(**d)


_NO_CONTACT = dict(contype=0, conaffinity=0)


def _capsule(body, length, radius, mass, rgba):
    body.add_geom(
        type=mujoco.mjtGeom.mjGEOM_CAPSULE,
        fromto=[0, 0, 0, 0, 0, -length],
        size=[radius, 0, 0],
        mass=mass,
        rgba=rgba,
        **_NO_CONTACT,
    )


def build_arm(
    description: ArmDescription | None = None,
    table_height: float | None = 0.75,
    targets=None,
    name: str = "left_arm",
) -> Body:
    """Build the arm (and, for pictures, a torso, a table and target markers) as a :class:`Body`.

    :param description: the arm (default :class:`ArmDescription`).
    :param table_height: the table top's height (m); None leaves the table out.
    :param targets: ``(K, 3)`` marker sites ``target_0 .. target_{K-1}`` (default:
        :func:`default_targets` when a table is drawn). Nothing collides (contacts are
        disabled), so the markers never touch the dynamics.
    :param name: the body's label.
    :returns: the body tracking ``("hand", "wrist", "elbow")``, horizon ``frames - 1``.
    """
    desc = ArmDescription() if description is None else description
    if targets is None and table_height is not None:
        targets = default_targets(table_height)
    targets = None if targets is None else np.asarray(targets, dtype=float)
    if targets is not None and (targets.ndim != 2 or targets.shape[1] != 3):
        raise ValueError(f"targets must have shape (K, 3), got {targets.shape}")
    spec = mujoco.MjSpec()
    spec.modelname = name
    spec.compiler.degree = False
    spec.option.timestep = desc.timestep
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    _add_scenery(spec.worldbody, desc, table_height, targets)
    _add_links(spec.worldbody, desc)
    for i, j in enumerate(JOINT_NAMES):
        spec.add_actuator(
            name=j,
            target=j,
            trntype=mujoco.mjtTrn.mjTRN_JOINT,
            gear=[desc.gear[i], 0, 0, 0, 0, 0],
            ctrllimited=mujoco.mjtLimited.mjLIMITED_TRUE,
            ctrlrange=[-desc.ctrl_limit, desc.ctrl_limit],
        )
    sx, sy, sz = desc.shoulder
    for cname, pos, xyaxes in (
        ("side", [sx + 0.45, sy + 1.6, sz + 0.35], [-1, 0, 0, 0, -0.2, 1]),
        ("front", [sx + 1.7, sy - 0.1, sz + 0.6], [0, 1, 0, -0.35, 0, 1]),
    ):
        cam = spec.worldbody.add_camera(name=cname, pos=pos)
        cam.alt.type = mujoco.mjtOrientation.mjORIENTATION_XYAXES
        cam.alt.xyaxes = xyaxes
    model = spec.compile()
    start = np.concatenate([desc.start_qpos, np.zeros(6)])
    scene = {
        "arm": desc.to_dict(),
        "table_height": table_height,
        "targets": None if targets is None else targets.tolist(),
    }
    return Body(
        model,
        ("hand", "wrist", "elbow"),
        start=start,
        frame_skip=desc.frame_skip,
        horizon=desc.frames - 1,
        name=name,
        description=scene,
    )


def _add_scenery(world, desc: ArmDescription, table_height, targets) -> None:
    """The light, floor, torso, head, table (unless ``table_height`` is None) and target markers."""
    sx, sy, sz = desc.shoulder
    world.add_light(name="top", pos=[sx + 0.4, sy, sz + 1.5], dir=[0, 0, -1], diffuse=[0.8, 0.8, 0.8])
    world.add_geom(
        name="floor",
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=[2, 2, 0.05],
        rgba=[0.85, 0.85, 0.8, 1],
        **_NO_CONTACT,
    )
    world.add_geom(
        name="torso",
        type=mujoco.mjtGeom.mjGEOM_CAPSULE,
        fromto=[sx - 0.02, 0, sz - 0.45, sx - 0.02, 0, sz - 0.05],
        size=[0.14, 0, 0],
        rgba=[0.45, 0.5, 0.6, 1],
        **_NO_CONTACT,
    )
    world.add_geom(
        name="head",
        type=mujoco.mjtGeom.mjGEOM_SPHERE,
        pos=[sx - 0.02, 0, sz + 0.22],
        size=[0.1, 0, 0],
        rgba=[0.9, 0.75, 0.65, 1],
        **_NO_CONTACT,
    )
    if table_height is not None:
        th = float(table_height)
        world.add_geom(
            name="table",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            pos=[sx + 0.40, 0.1, th - 0.02],
            size=[0.28, 0.45, 0.02],
            rgba=[0.6, 0.45, 0.3, 1],
            **_NO_CONTACT,
        )
    if targets is not None:
        for k, p in enumerate(targets):
            world.add_site(name=f"target_{k}", pos=p, size=[0.015, 0, 0], rgba=[0.9, 0.2, 0.2, 0.8])


_JOINT_AXES = {
    "shoulder_flex": [0, -1, 0],
    "shoulder_abd": [1, 0, 0],
    "shoulder_rot": [0, 0, 1],
    "elbow_flex": [0, -1, 0],
    "wrist_flex": [0, -1, 0],
    "wrist_dev": [1, 0, 0],
}


def _add_joint(body, desc: ArmDescription, jname: str) -> None:
    """Hinge ``jname`` of :data:`JOINT_NAMES` on ``body``, with its range, damping and armature."""
    i = JOINT_NAMES.index(jname)
    body.add_joint(
        name=jname,
        type=mujoco.mjtJoint.mjJNT_HINGE,
        axis=_JOINT_AXES[jname],
        range=list(desc.joint_ranges[i]),
        limited=mujoco.mjtLimited.mjLIMITED_TRUE,
        damping=desc.damping[i],
        armature=desc.armature[i],
        actgravcomp=desc.gravity_compensation,
    )


def _add_links(world, desc: ArmDescription) -> None:
    """Upper arm, forearm and hand: bodies with their hinges, capsules and the tracked sites."""
    gc = 1.0 if desc.gravity_compensation else 0.0
    upper = world.add_body(name="upper_arm", pos=list(desc.shoulder), gravcomp=gc)
    for j in JOINT_NAMES[:3]:
        _add_joint(upper, desc, j)
    _capsule(upper, desc.upper_arm_length, desc.upper_arm_radius, desc.upper_arm_mass, [0.9, 0.75, 0.65, 1])
    upper.add_site(name="shoulder", pos=[0, 0, 0], size=[0.01, 0, 0])
    fore = upper.add_body(name="forearm", pos=[0, 0, -desc.upper_arm_length], gravcomp=gc)
    _add_joint(fore, desc, "elbow_flex")
    _capsule(fore, desc.forearm_length, desc.forearm_radius, desc.forearm_mass, [0.9, 0.75, 0.65, 1])
    fore.add_site(name="elbow", pos=[0, 0, 0], size=[0.012, 0, 0], rgba=[0.2, 0.6, 0.9, 1])
    hand = fore.add_body(name="hand", pos=[0, 0, -desc.forearm_length], gravcomp=gc)
    _add_joint(hand, desc, "wrist_flex")
    _add_joint(hand, desc, "wrist_dev")
    _capsule(hand, desc.hand_length, desc.hand_radius, desc.hand_mass, [0.95, 0.8, 0.7, 1])
    hand.add_site(name="wrist", pos=[0, 0, 0], size=[0.012, 0, 0], rgba=[0.2, 0.6, 0.9, 1])
    hand.add_site(name="hand", pos=[0, 0, -desc.palm], size=[0.015, 0, 0], rgba=[0.1, 0.8, 0.2, 1])
