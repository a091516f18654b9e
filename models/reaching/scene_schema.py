"""The JSON Schema of a reaching scene file (:class:`~ppl_ige.models.reaching.scene.ReachingScene`'s
``to_dict``): checked whole by the validation layer before a scene is built.

What a schema cannot say (a start pose inside the table, targets under it, a prior that does
not sum to 1) the scene checks itself, with its reason (``ReachingScene.__post_init__`` and
``physical_problems``).
"""

from __future__ import annotations

from ppl_ige.models.common.scene_files import MAX_SCENE_FRAMES
from ppl_ige.physics.arm_schema import ARM_DESCRIPTION_SCHEMA
from ppl_ige.validation.schema_parts import array, integer, nullable, number, obj, one_of_values, text, vector

__all__ = ["REACHING_SCENE_SCHEMA", "MJCF_SCENE_SCHEMA", "ARM_SITES", "MAX_TARGETS", "MAX_TARGET_M"]

MAX_TARGETS = 256
"""The most targets a user's model may have: each is planned by iLQG (about 0.1-1 s a target)."""
MAX_TARGET_M = 100.0
"""The farthest a target of a user's model may lie from the world's origin, in any coordinate
(metres): farther is not a reach, but a file in other units."""

ARM_SITES = ("hand", "wrist", "elbow")
"""The points of the built-in arm a sensor can track."""

_position = number(minimum=-10, maximum=10, unit="m", what="a coordinate")

REACHING_SCENE_SCHEMA = obj(
    {
        "name": text(),
        "table_height": number(above=0, maximum=3, unit="m", what="the table top's height above the floor"),
        "targets": vector(
            16, vector(3, _position, "a target's [x, y, z] in metres"), "16 targets, each [x, y, z] in metres"
        ),
        "arm": ARM_DESCRIPTION_SCHEMA,
        "start_pose": vector(6, number(minimum=-6.3, maximum=6.3), "6 joint angles in radians"),
        "frames": integer(
            2, MAX_SCENE_FRAMES, "a whole number of frames", "the timed model keeps about 0.4 MB a frame"
        ),
        "observation_noise": number(above=0, maximum=1, unit="m", what="a noise std"),
        "control_noise": number(minimum=0, maximum=10, what="a noise std (control units)"),
        "state_noise": number(minimum=0, maximum=1, what="a noise std"),
        "filter_control_noise": nullable(number(minimum=0, maximum=10, what="a noise std (control units)")),
        "goal_prior": nullable(vector(16, number(minimum=0, maximum=1), "16 probabilities")),
        "sites": array(one_of_values(ARM_SITES), 1, 3, f"a list of tracked sites among {list(ARM_SITES)}"),
        "movement_time": nullable(
            obj(
                {
                    "a": number(minimum=-10, maximum=10, unit="s", what="Fitts' a"),
                    "b": number(minimum=0, maximum=10, unit="s/bit", what="Fitts' b"),
                    "width": number(above=0, maximum=1, unit="m", what="a target width"),
                },
                required=("a", "b", "width"),
                what='{"a": s, "b": s/bit, "width": m}',
            )
        ),
    },
    required=("table_height", "targets", "arm", "start_pose"),
    what="a reaching scene",
)

MJCF_SCENE_SCHEMA = obj(
    {
        "mjcf": text(4096, "the path of an MJCF file"),
        "site": text(200, "a site's (or body's) name"),
        "targets": array(
            vector(3, _position, "a target's [x, y, z] in metres"),
            1,
            MAX_TARGETS,
            f"1..{MAX_TARGETS} targets, each [x, y, z] in metres",
        ),
        "start": nullable(
            {
                "type": "object",
                "additionalProperties": number(minimum=-1e3, maximum=1e3),
                "maxProperties": 1000,
                "description": "an object {joint name: position}",
            }
        ),
        "frame_skip": nullable(integer(1, 1000, "mj_step calls a control step")),
        "horizon": nullable(integer(1, MAX_SCENE_FRAMES - 1, "control steps of a plan")),
        "observation_noise": number(above=0, maximum=1, unit="m", what="a noise std"),
        "control_noise": number(minimum=0, maximum=10, what="a noise std"),
        "name": nullable(text()),
    },
    required=("mjcf", "site", "targets"),
    what="a scene of a user's MuJoCo model",
)
