"""The JSON Schema of a person's scene file (:class:`~.person_scene.PersonScene`'s ``to_dict``),
checked whole by the validation layer before the scene is built."""

from __future__ import annotations

from ppl_ige.validation.schema_parts import (
    array,
    integer,
    nullable,
    number,
    obj,
    one_of_values,
    text,
    vector,
)

__all__ = ["PERSON_SCENE_SCHEMA"]

_coordinate = number(minimum=-100, maximum=100, unit="m", what="a coordinate")
_positive = number(above=0, maximum=1e4)

PERSON_SCENE_SCHEMA = obj(
    {
        "person": obj(
            {
                "hand": obj(
                    {
                        "mass": _positive,
                        "damping": _positive,
                        "muscle_tau": _positive,
                        "max_force": _positive,
                    },
                    what="the hand's mechanics",
                )
            },
            what='{"hand": {...}}',
        ),
        "targets": array(
            vector(3, _coordinate, "an item's [x, y, z] in metres"),
            1,
            64,
            "1..64 items, each [x, y, z] in metres",
        ),
        "rate_hz": number(minimum=10, maximum=60, unit="Hz", what="a frame rate"),
        "units": one_of_values(("m", "cm", "mm")),
        "up": vector(3, number(minimum=-1, maximum=1), "a unit vector [x, y, z]"),
        "up_source": one_of_values(("items", "given")),
        "target_names": nullable(array(text(200, "a name"), 1, 64, "the items' names")),
        "start": nullable(vector(3, _coordinate, "[x, y, z] in metres")),
        "observation_noise": number(above=0, maximum=1, unit="m", what="a noise std"),
        "control_noise": number(minimum=0, maximum=10, what="a noise std"),
        "effort": number(above=0, maximum=1e4, what="an effort weight"),
        "fitts": obj(
            {
                "a": number(minimum=-10, maximum=10, unit="s", what="Fitts' a"),
                "b": number(minimum=0, maximum=10, unit="s/bit", what="Fitts' b"),
                "width": number(above=0, maximum=1, unit="m", what="a target width"),
                "log_std": number(above=0, maximum=5, what="a log-normal's std"),
            },
            required=("a", "b", "width", "log_std"),
            what="Fitts' law and its spread",
        ),
        "durations_s": vector(2, number(above=0, maximum=10, unit="s"), "[shortest, longest] seconds"),
        "n_durations": integer(2, 20, "a number of durations"),
        "max_onset_s": number(minimum=0, maximum=5, unit="s", what="an onset"),
        "horizon_s": number(above=0, maximum=10, unit="s", what="a duration"),
        "path_offset": nullable(vector(3, number(minimum=-1, maximum=1, unit="m"), "[x, y, z] metres")),
        "path_bend": nullable(vector(2, number(minimum=-1, maximum=1, what="a share of the reach's length"),
                                           "[up, side] shares of the reach's length")),
        "path_offset_weight": number(minimum=0, maximum=1e6, what="a via-point weight"),
        "fit": nullable({"type": "object", "description": "the fit's record"}),
        "name": text(),
    },
    required=("person", "targets", "rate_hz"),
    what="a person's reaching scene",
)
