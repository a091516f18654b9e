"""Old names of public attributes, kept for one release (docs/changelog.md)."""

from __future__ import annotations

import warnings

__all__ = ["renamed", "renamed_exports"]


class renamed:
    """A class attribute under an attribute's old name: reading it warns (``DeprecationWarning``,
    naming the new name) and returns the new attribute.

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
        warnings.warn(f"{self.owner}.{self.old} is now {self.owner}.{self.new}; the old name goes in the "
                      "next release", DeprecationWarning, stacklevel=2)
        return getattr(obj, self.new)


def renamed_exports(module: str, names: dict[str, str], namespace: dict, why: str = ""):
    """A module's ``__getattr__`` (PEP 562) for its public names that were renamed: reading an old
    name warns (``DeprecationWarning``, naming the new one) and returns the new object.

    :param module: the module's ``__name__``.
    :param names: old name -> new name (defined in ``namespace``).
    :param namespace: the module's ``globals()``.
    :param why: a reason for the message (e.g. "the old name shadowed the built-in").
    """

    def __getattr__(name):
        if name in names:
            reason = f" ({why})" if why else ""
            warnings.warn(f"{module}.{name} is now {module}.{names[name]}{reason}; the old name goes in the "
                          "next release", DeprecationWarning, stacklevel=2)
            return namespace[names[name]]
        raise AttributeError(f"module {module!r} has no attribute {name!r}")

    return __getattr__
