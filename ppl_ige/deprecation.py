"""Old names and old call forms, kept for one release (docs/changelog.md): the one way the
library deprecates anything.

Every deprecation goes through :func:`warn`, so every old name says the same thing: a
``DeprecationWarning`` ``"<old> is deprecated: use <new>; the old name goes in the next
release"``, pointed at the caller's line. Three shapes of old name use it:

* a renamed **class attribute**: ``n_states = renamed("num_states")`` (:class:`renamed`);
* a renamed or moved **module name**: ``__getattr__ = renamed_exports(__name__, {"enumerate":
  "enumerate_posterior"}, globals())`` (PEP 562), the new name in the same module or, dotted, in
  another (``"ppl_ige.models.common.cli_support.CliError"``), imported when first read;
* an old **function or call form** (``car_body(...)``, ``replace(type, fn)``): the function calls
  ``warn("car_body", "ppl_ige.physics.build_car")`` and then the new code.
"""

from __future__ import annotations

import importlib
import warnings

__all__ = ["warn", "renamed", "renamed_exports", "NEXT_RELEASE"]

NEXT_RELEASE = "the old name goes in the next release"
"""The end of every deprecation message."""


def warn(old: str, new: str, *, why: str = "", stacklevel: int = 2) -> None:
    """The deprecation warning: ``"<old> is deprecated: use <new>[ (<why>)]; the old name goes in
    the next release"``.

    :param old: the old name or call form, as a user wrote it (``"ppl_ige.inference.enumerate"``).
    :param new: what to write instead, in full.
    :param why: an optional reason (``"the old name shadowed the built-in"``).
    :param stacklevel: as :func:`warnings.warn`'s, counted from the caller of this function
        (2: the line that called the caller).
    """
    reason = f" ({why})" if why else ""
    warnings.warn(f"{old} is deprecated: use {new}{reason}; {NEXT_RELEASE}", DeprecationWarning,
                  stacklevel=stacklevel + 1)


class renamed:
    """A class attribute under an attribute's old name: reading it warns (:func:`warn`, naming
    ``Class.new``) and returns the new attribute.

    ::

        class BeliefTransitions:
            n_states = renamed("num_states")
    """

    def __init__(self, new: str):
        self.new = new

    def __set_name__(self, owner, name):
        self.old, self.owner = name, owner.__name__

    def __get__(self, obj, objtype=None):
        if obj is None:
            return self
        warn(f"{self.owner}.{self.old}", f"{self.owner}.{self.new}")
        return getattr(obj, self.new)


def renamed_exports(module: str, names: dict[str, str], namespace: dict, why: str = ""):
    """A module's ``__getattr__`` (PEP 562) for its public names that were renamed or moved:
    reading an old name warns (:func:`warn`, naming the new one in full) and returns the new
    object.

    :param module: the module's ``__name__``.
    :param names: old name -> new name: a name defined in ``namespace``, or a dotted
        ``"package.module.name"`` elsewhere (imported on first read, so no import circle).
    :param namespace: the module's ``globals()``.
    :param why: a reason for the message (e.g. "the old name shadowed the built-in").
    :returns: the ``__getattr__`` function; other names raise ``AttributeError`` as usual.
    """

    def __getattr__(name):
        if name not in names:
            raise AttributeError(f"module {module!r} has no attribute {name!r}")
        new = names[name]
        where, _, attr = new.rpartition(".")
        warn(f"{module}.{name}", new if where else f"{module}.{new}", why=why)
        return getattr(importlib.import_module(where), attr) if where else namespace[new]

    return __getattr__
