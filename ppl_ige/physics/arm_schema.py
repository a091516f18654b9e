"""The JSON Schema of an arm description (:class:`ppl_ige.physics.arm.ArmDescription`'s
``to_dict``), as it appears in a reaching scene's ``"arm"``.

Sizes are bounded by what a human-like arm can be (a segment up to 2 m, a mass up to 50 kg), so
a typing slip in a file is refused rather than simulated.
"""

from __future__ import annotations

from ppl_ige.validation.schema_parts import boolean, integer, number, obj, vector

__all__ = ["ARM_DESCRIPTION_SCHEMA"]

_JOINTS = 6
_length = number(above=0, maximum=2.0, unit="m", what="a length")
_radius = number(above=0, maximum=0.5, unit="m", what="a radius")
_mass = number(above=0, maximum=50.0, unit="kg", what="a mass")
_angle = number(minimum=-6.3, maximum=6.3, unit="rad", what="an angle")

ARM_DESCRIPTION_SCHEMA = obj(
    {
        "shoulder": vector(3, number(minimum=-10, maximum=10), "the shoulder's [x, y, z], metres"),
        "upper_arm_length": _length,
        "forearm_length": _length,
        "hand_length": _length,
        "palm": _length,
        "upper_arm_radius": _radius,
        "forearm_radius": _radius,
        "hand_radius": _radius,
        "upper_arm_mass": _mass,
        "forearm_mass": _mass,
        "hand_mass": _mass,
        "joint_ranges": vector(
            _JOINTS,
            vector(2, _angle, "a [low, high] range in radians"),
            "6 [low, high] joint ranges in radians",
        ),
        "damping": vector(_JOINTS, number(minimum=0, maximum=1e3), "6 damping values >= 0"),
        "armature": vector(_JOINTS, number(minimum=0, maximum=10), "6 armature values >= 0"),
        "gear": vector(_JOINTS, number(above=0, maximum=1e4), "6 motor gears > 0 (N m per unit control)"),
        "ctrl_limit": number(above=0, maximum=100, what="the control limit"),
        "start_qpos": vector(_JOINTS, _angle, "6 joint angles in radians"),
        "timestep": number(above=0, maximum=0.1, unit="s", what="a timestep"),
        "frame_skip": integer(1, 100, "mj_step calls a frame"),
        "frames": integer(2, 1000, "a whole number of frames"),
        "gravity_compensation": boolean(),
    },
    what="an arm description",
)
