"""Descriptions as plain data: the one check every ``from_dict`` of a dataclass makes.

A body, a task's weights or a scene is a dataclass that reads and writes plain dicts (JSON);
:func:`check_known_keys` rejects a dict with a key the dataclass does not have, naming it and
the keys that are known, so a misspelt key is an error rather than silently ignored.
"""

from __future__ import annotations

import dataclasses

__all__ = ["check_known_keys"]


def check_known_keys(cls, d, what: str) -> None:
    """Raise ``ValueError`` unless every key of ``d`` is an ``init`` field of dataclass ``cls``.

    :param cls: the dataclass.
    :param d: the dict to build it from.
    :param what: how the message names the description (e.g. ``"scene"``, ``"CarDescription"``).
    """
    if not isinstance(d, dict):
        raise ValueError(f"{what}: expected a JSON object, got {type(d).__name__}")
    known = {f.name for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(set(d) - known)
    if unknown:
        raise ValueError(f"{what}: unknown keys {unknown}; known keys are {sorted(known)}")
