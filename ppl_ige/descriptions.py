"""Descriptions as plain data: the one check every ``from_dict`` of a dataclass makes.

A body, a task's weights or a scene is a dataclass that reads and writes plain dicts (JSON);
:func:`check_known_keys` rejects a dict with a key the dataclass does not have, naming it and
the keys that are known, so a misspelt key is an error rather than silently ignored;
:func:`check_positive_fields` is the check of a description whose every field is a physical
quantity (a mass, a length, a time step) that must be a finite number above zero.
"""

from __future__ import annotations

import dataclasses
import math

__all__ = ["check_known_keys", "check_positive_fields"]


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


def check_positive_fields(description, what: str) -> None:
    """Raise ``ValueError`` unless every field of dataclass instance ``description`` is a finite
    number > 0 (a bool is not a number here).

    :param description: the dataclass instance (e.g. a :class:`~ppl_ige.physics.CarDescription`).
    :param what: how the message names it (``"CarDescription"``): ``"<what>.<field> must be a finite
        number > 0, got <value>"``.
    """
    for f in dataclasses.fields(description):
        v = getattr(description, f.name)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
            raise ValueError(f"{what}.{f.name} must be a finite number > 0, got {v!r}")
