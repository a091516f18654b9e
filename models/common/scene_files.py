"""Scenes as JSON files: reading with one-line errors, writing in a stable format.

A scene (a reaching table, a parking lot) is data, so a measured scene defines a model; the
scene classes convert to and from plain dicts and use these two functions for the file.
"""

from __future__ import annotations

import json
import sys
from importlib import resources
from pathlib import Path
from typing import ClassVar

from ppl_ige.descriptions import check_known_keys

MAX_SCENE_FRAMES = 1000
"""The most frames a scene may plan: the timed model keeps about 0.4 MB a frame for the
reaching scene's plans and filter tables (16 targets x 6 durations), so 1,000 frames are about
0.4 GB; a scene of a million frames asked for 931 GiB."""


def checked_frames(value, maximum: int = MAX_SCENE_FRAMES) -> int:
    """A scene's ``frames`` as an int in 2..``maximum``, or a ValueError that says what it got.

    :raises ValueError: text (``"120"``), a bool, a fraction, a non-finite number, or out of range.
    """
    import math

    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"scene: frames must be a whole number (2..{maximum}), got {type(value).__name__} "
                         f"{value!r}")
    if not math.isfinite(value) or value != int(value):
        raise ValueError(f"scene: frames must be a whole number (2..{maximum}), got {value!r}")
    if not 2 <= value <= maximum:
        raise ValueError(f"scene: frames must be 2..{maximum} (the timed model keeps about 0.4 MB of plans "
                         f"and filter tables a frame), got {int(value)}")
    return int(value)


def read_scene_json(path, schema: dict | None = None) -> dict:
    """The JSON object in ``path`` (a path or a package resource), read strictly and checked whole
    against ``schema`` (:func:`ppl_ige.validation.read_json_file`).

    :raises ValueError: (an :class:`~ppl_ige.validation.InputFileError`) one line naming the file,
        the field and what was expected.
    """
    from ppl_ige.validation import InputFileError, read_json_file

    d = read_json_file(path, schema, "scene file")
    if not isinstance(d, dict):
        raise InputFileError(f"scene file {path} must hold a JSON object, not {type(d).__name__}")
    return d


def write_scene_json(path, d: dict) -> None:
    """Write ``d`` to ``path`` as indented JSON."""
    Path(path).write_text(json.dumps(d, indent=2) + "\n")


class JsonScene:
    """A scene dataclass's files: ``default()`` (the built-in scene), ``load(path)``, ``save(path)``.

    The class provides ``from_dict``/``to_dict`` and names its built-in file, shipped in
    the ``scenes/`` folder of its family's package, in the class variable ``builtin``.
    """

    builtin: ClassVar[str]
    schema: ClassVar[dict]

    @classmethod
    def default(cls):
        """The built-in scene (``scenes/<builtin>`` beside the class's module)."""
        path = resources.files(sys.modules[cls.__module__].__package__).joinpath("scenes", cls.builtin)
        return cls.from_dict(read_scene_json(path, cls.schema))

    @classmethod
    def checked_fields(cls, d, required: tuple) -> dict:
        """A copy of the scene dict ``d`` after checking it whole against the class's ``schema``
        (the format's JSON Schema: keys, types, shapes and ranges) and its keys against the
        dataclass's fields.

        :param required: the keys a scene must give (the others have defaults).
        :raises ValueError: the first problem, naming the field and what was expected.
        """
        from ppl_ige.validation import check_document

        check_document(d, cls.schema, "scene")
        check_known_keys(cls, d, "scene")
        missing = sorted(k for k in required if k not in d)
        if missing:
            raise ValueError(f"scene: missing keys {missing}")
        return dict(d)

    @classmethod
    def load(cls, path):
        """Read a scene from a JSON file (the format of ``to_dict``), checked whole first."""
        d = read_scene_json(path, cls.schema)
        try:
            return cls.from_dict(d)
        except ValueError as e:
            message = str(e).removeprefix("scene: ")
            raise type(e)(f"scene file {path}: {message}") from None

    def cache_key(self):
        """The scene's JSON, keys sorted: two scenes with the same data are the same scene."""
        return json.dumps(self.to_dict(), sort_keys=True)

    def save(self, path) -> None:
        """Write the scene as JSON."""
        write_scene_json(path, self.to_dict())
