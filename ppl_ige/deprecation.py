"""Old names of public attributes, kept for one release (docs/changelog.md)."""

from __future__ import annotations

import warnings

__all__ = ["renamed"]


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
