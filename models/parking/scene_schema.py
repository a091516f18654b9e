"""The JSON Schema of a parking-lot scene file (:class:`~ppl_ige.models.parking.scene.ParkingScene`'s
``to_dict``), with the car's description and the parking costs: checked whole before a lot is built.

What the schema cannot say (spots outside the drawn lot, a prior that does not sum to 1, a
wheelbase longer than the car) the scene and the car check themselves, with their reasons.
"""

from __future__ import annotations

from ppl_ige.models.common.scene_files import MAX_SCENE_FRAMES
from ppl_ige.physics.car import CAR_SITES
from ppl_ige.validation.schema_parts import array, integer, nullable, number, obj, one_of_values, text, vector

__all__ = ["PARKING_SCENE_SCHEMA", "MAX_SPOTS"]

MAX_SPOTS = 200
"""The most spots a lot may have: every spot is planned at every duration of the timed model."""

_coordinate = number(minimum=-1000, maximum=1000, unit="m", what="a coordinate")
_heading = number(minimum=-7, maximum=7, unit="rad", what="a heading")
_positive = number(above=0, maximum=1e6, what="a positive number")
_weight = number(minimum=0, maximum=1e6, what="a cost weight")

CAR_DESCRIPTION_SCHEMA = obj(
    {
        k: _positive
        for k in (
            "length",
            "width",
            "wheelbase",
            "mass",
            "max_steer",
            "max_speed",
            "drive_gain",
            "steer_gain",
            "steer_damping",
            "steer_armature",
            "tire_damping",
        )
    }
    | {"timestep": number(above=0, maximum=1, unit="s", what="a timestep")},
    what="a car description",
)

PARKING_COSTS_SCHEMA = obj(
    {
        k: _weight
        for k in (
            "aisle_speed",
            "speed_tracking",
            "speed_control",
            "steer_control",
            "lane",
            "turn_distance",
            "turn_softness",
            "approach",
            "position",
            "heading",
            "velocity",
        )
    },
    what="parking cost weights",
)

PARKING_SCENE_SCHEMA = obj(
    {
        "name": text(),
        "spots": array(
            vector(3, number(minimum=-1000, maximum=1000), "a spot's [x, y, heading]"),
            2,
            MAX_SPOTS,
            f"2..{MAX_SPOTS} spots, each [x, y, heading]",
        ),
        "car_start": vector(4, number(minimum=-1000, maximum=1000), "[x, y, heading, speed]"),
        "aisle_y": _coordinate,
        "aisle_half_width": number(above=0, maximum=100, unit="m", what="a half width"),
        "aisle_x": vector(2, _coordinate, "[x_min, x_max] in metres"),
        "spot_size": vector(2, number(above=0, maximum=100), "[width, depth] in metres, > 0"),
        "car": CAR_DESCRIPTION_SCHEMA,
        "costs": PARKING_COSTS_SCHEMA,
        "frames": integer(2, MAX_SCENE_FRAMES, "a whole number of frames"),
        "observation_noise": number(above=0, maximum=100, unit="m", what="a noise std"),
        "control_noise": vector(2, number(minimum=0, maximum=100), "[speed std, steer std], >= 0"),
        "state_noise": number(minimum=0, maximum=100, what="a noise std"),
        "filter_control_noise": nullable(vector(2, number(minimum=0, maximum=100), "[speed std, steer std]")),
        "spot_prior": nullable(array(number(minimum=0, maximum=1), 2, MAX_SPOTS, "one probability per spot")),
        "sites": array(
            one_of_values(CAR_SITES), 1, len(CAR_SITES), f"a list of sites among {list(CAR_SITES)}"
        ),
    },
    required=("spots", "car_start"),
    what="a parking-lot scene",
)
